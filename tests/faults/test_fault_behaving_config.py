"""Overrides a user mistypes, met by the app's real ``main`` (in-process): exit 1 and one line naming
the key. Hydra's own refusals (a key that is not in the config, ``+`` on a key that exists) and an
interpolation that does not resolve end before any run opens: the store stays empty; a value the task
needs but the command left out (``???``) ends the task's run FAILED.

Behaving cases tested elsewhere: an unknown group option (tests/tracking/test_tracking_cli.py), values
out of range (tests/faults/test_fault_config.py).
"""

from __future__ import annotations

import pytest

from sensemap_bench.config_checks import ConfigError, check_resolvable, faults
from tests.faults.faults_helpers import app_in_process, job_failed, one_line, run_status, statuses
from tests.helpers.config import compose_config

#: (overrides, the line naming the key); the run never opens
REFUSED = {
    "unknown-key": (["trainer.nope=1"], "Could not override 'trainer.nope'."),
    "append-to-existing-key": (["+seed=3"], "Could not append to config. An item is already at 'seed'."),
    "interpolation-unresolvable": (
        ["seed=${nope}", "++pretrained=false"],
        (
            "ConfigError: seed='${nope}': cannot be resolved (Interpolation key 'nope' not found) "
            "(no MLflow run was opened)"
        ),
    ),
}


@pytest.mark.slow
@pytest.mark.parametrize("case", list(REFUSED))
def test_refused_before_any_run(case, store, monkeypatch, capsys):
    overrides, expected = REFUSED[case]
    res = app_in_process(overrides, store, monkeypatch, capsys)
    assert res.code == 1, res.stderr
    assert one_line(res.stderr, expected) == expected
    assert statuses(store.uri) == []


@pytest.mark.slow
def test_evaluate_without_run_id(store, monkeypatch, capsys):
    res = app_in_process(["task=evaluate", "++pretrained=false"], store, monkeypatch, capsys)
    run_id = job_failed(res, "ConfigError", "run_id=??? (not given): expected the id of a task=train run (run_id=<id>)")
    assert run_status(store.uri, run_id) == "FAILED" and statuses(store.uri) == ["FAILED"]


def composed(overrides):
    return compose_config(*overrides)


def test_unresolvable_list_item_is_named_as_written():
    cfg = composed(["dataset.source.kinds=[office,'${oops}']"])
    with pytest.raises(ConfigError) as err:
        check_resolvable(cfg)
    assert str(err.value) == (
        "dataset.source.kinds[1]='${oops}': cannot be resolved (Interpolation key 'oops' not found)"
    )
    check_resolvable(composed([]))  # the defaults resolve


def test_run_id_rule_only_for_evaluate():
    assert faults(composed(["task=evaluate", "run_id=abc"])) == []
    assert faults(composed(["task=evaluate", "run_id=''"])) == [
        "run_id='': expected the id of a task=train run (run_id=<id>)"
    ]
    assert faults(composed(["task=train"])) == []
