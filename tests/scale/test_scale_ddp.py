"""``trainer=ddp`` for real on CPU: 2 processes over gloo, one MLflow run written by rank 0 only."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from tests.helpers.app import search

SCRIPT = Path(__file__).resolve().parent / "ddp" / "ddp_fit.py"


@pytest.mark.slow
@pytest.mark.timeout(240)
def test_ddp_two_cpu_processes_over_gloo(store, tmp_path):
    out = tmp_path / "ddp"
    out.mkdir()
    proc = subprocess.run(
        [sys.executable, str(SCRIPT), str(out), store.uri],
        env=store.env,
        cwd=store.root,
        capture_output=True,
        text=True,
        timeout=200,
        check=False,
    )
    assert proc.returncode == 0, proc.stderr[-3000:]
    ranks = [json.loads((out / f"rank{r}.json").read_text()) for r in (0, 1)]
    for r, info in enumerate(ranks):
        assert info["rank"] == r and info["world_size"] == 2 and info["backend"] == "gloo"
        # the task's own builder passed trainer.strategy / num_nodes / sync_batchnorm through
        assert info["strategy"] == "DDPStrategy" and not info["sync_batchnorm"] and info["num_nodes"] == 1
        assert info["best_checkpoint"]  # and its checkpoint callback ran
        assert info["steps"] == 2 * 32 // (4 * 2)  # the sampler splits the 32 samples between the ranks
    # the all-reduce kept the replicas identical
    assert ranks[0]["weights"] == ranks[1]["weights"]
    # one job, one run: rank 1 reported rank 0's run id and logged nothing of its own
    runs = search(store.uri)
    assert list(runs.run_id) == [ranks[0]["run_id"]] == [ranks[1]["run_id"]]
    assert runs.status.iloc[0] == "FINISHED"
    from mlflow.tracking import MlflowClient

    assert len(MlflowClient(store.uri).get_metric_history(ranks[0]["run_id"], "loss")) == 8
