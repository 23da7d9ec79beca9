"""Bad input through the real app: exit code 1, one error line naming the thing, the job's run FAILED.

(Unknown options and unreachable tracking URIs: tests/tracking/test_tracking_cli.py.)
"""

from __future__ import annotations

import pytest

from tests.helpers.app import run_app, search
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import small_conf


def one_error_line(out, *needles: str) -> str:
    assert out.returncode == 1, out.stderr[-2000:]
    assert "Traceback" not in out.stderr, out.stderr[-3000:]
    lines = [
        line
        for line in out.stderr.splitlines()
        if all(n in line for n in needles) and not line.startswith("Error executing job with overrides")
    ]
    assert len(lines) == 1, out.stderr[-3000:]
    return lines[0]


def failed_runs(store, task: str) -> list[str]:
    runs = search(store.uri)
    return list(runs[runs["tags.task"] == task].status)


@pytest.mark.slow
def test_missing_dataset_folder(store, tmp_path):
    missing = tmp_path / "no_such_dataset"
    out = run_app(["task=train", f"++dataset.root={missing}", "++pretrained=false"], store.env, store.root)
    line = one_error_line(out, str(missing))
    assert line.startswith("LayoutError: ") and "does not exist" in line
    assert failed_runs(store, "train") == ["FAILED"]


@pytest.mark.slow
def test_corrupt_json_floor_plan(store, tmp_path):
    plans = tmp_path / "houseexpo" / "json"
    plans.mkdir(parents=True)
    bad = plans / "0a1b2c.json"
    bad.write_text('{"id": "0a1b2c", "verts": [[0, 0], [1')
    out = run_app(
        [
            "task=world_stats",
            "~task.sources.kth",
            "~task.sources.procedural",
            f"task.sources.houseexpo.root={plans.parent}",
            "task.sources.houseexpo.split=null",
        ],
        store.env,
        store.root,
    )
    line = one_error_line(out, str(bad))
    assert "not valid JSON" in line
    assert failed_runs(store, "world_stats") == ["FAILED"]


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_corrupt_png_in_the_dataset(store, tmp_path):
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=6, n_test=2)
    bad = dataset / "train" / "obs" / "train0001.png"  # met in the first epoch (training or validation)
    bad.write_bytes(bad.read_bytes()[:40])  # a torn copy
    conf = small_conf(tmp_path / "conf")
    out = run_app(
        [
            "-cp",
            str(conf),
            "task=train",
            "model=unet",
            f"++dataset.root={dataset}",
            "++pretrained=false",
            "trainer.max_epochs=1",
            "datamodule.batch_size=2",
            "evaluation.test.fid=false",
            "evaluation.test.lpips=false",
        ],
        {**store.env, "OMP_NUM_THREADS": "1"},
        store.root,
        timeout=200,
    )
    line = one_error_line(out, str(bad))
    assert "truncated PNG" in line
    assert failed_runs(store, "train") == ["FAILED"]
