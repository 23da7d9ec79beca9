"""Bad config values: one line naming the key, the value and what was expected, exit 1, run FAILED.

The fast tests check the rules on composed configs; the slow ones run the app as a user would.
"""

from __future__ import annotations

import pytest

from sensemap_bench.config_checks import ConfigError, check_config, faults
from tests.faults.faults_helpers import APP_TIMEOUT, failed_with, statuses
from tests.helpers.app import run_app

#: (overrides, the line's start: key=value, what it must say it expected)
CASES = [
    (["trainer.max_epochs=abc"], "trainer.max_epochs='abc'", "expected an integer >= 1"),
    (["datamodule.batch_size=0"], "datamodule.batch_size=0", "expected an integer >= 1"),
    (["world.meters_per_pixel=0"], "world.meters_per_pixel=0", "expected a number > 0"),
    (["dataset.samples=0"], "dataset.samples=0", "expected an integer >= 1"),
    (["world.lidar.range_px=-5"], "world.lidar.range_px=-5", "expected a number > 0"),
    (["task=explore", "task.maps=0"], "task.maps=0", "expected an integer >= 1"),
    (["task=explore", "task.starts=0"], "task.starts=0", "expected an integer >= 1"),
    (["dataset.train_ratio=1.5"], "dataset.train_ratio=1.5", "expected a number in (0, 1]"),
    (["dataset.crop_size=33"], "dataset.crop_size=33", "expected null or a positive even integer"),
]
IDS = [c[1].split("=")[0] for c in CASES]


@pytest.mark.parametrize(("overrides", "head", "expected"), CASES, ids=IDS)
def test_rule(compose, overrides, head, expected):
    with pytest.raises(ConfigError) as err:
        check_config(compose(*overrides))
    assert str(err.value).startswith(f"{head}: {expected}")
    assert "\n" not in str(err.value)


def test_defaults_and_presets_pass(compose):
    for extra in (
        [],
        ["experiment=demo"],
        ["experiment=paper"],
        ["task=explore", "explorer=sensemap"],
        ["task=build_dataset"],
        ["task=stats"],
        ["task=report"],
    ):
        assert faults(compose(*extra)) == [], extra


def test_a_derived_key_is_named_after_the_typed_one(compose):
    """world.crop_half_px follows world.lidar.range_px: the message leads with the value typed."""
    msg = str(pytest.raises(ConfigError, check_config, compose("world.lidar.range_px=-5")).value)
    assert msg.startswith("world.lidar.range_px=-5") and "world.crop_half_px=-5" in msg


def test_rules_of_other_tasks_do_not_apply(compose):
    assert faults(compose("task=report", "datamodule.batch_size=0")) == []


#: test_rule checks every rule on composed configs; through the app each failure takes the same path
#: (one line, exit 1, run FAILED): a training key, the derived LiDAR key, an explore key
APP_CASES = [0, 4, 5]


@pytest.mark.slow
@pytest.mark.parametrize(("overrides", "head", "expected"), [CASES[i] for i in APP_CASES],
                         ids=[IDS[i] for i in APP_CASES])
def test_through_the_app(store, overrides, head, expected):
    out = run_app([*overrides, "++pretrained=false"], store.env, store.root, timeout=APP_TIMEOUT)
    line = failed_with(out, head, expected)
    assert line.startswith(f"ConfigError: {head}: {expected}")
    task = next((o.split("=", 1)[1] for o in overrides if o.startswith("task=")), "train")
    assert statuses(store.uri, task) == ["FAILED"]
