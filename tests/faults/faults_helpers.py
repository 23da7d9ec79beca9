"""What every fault test asserts: the exit code, exactly one error line naming the key or file, and
the status of the job's MLflow run (imported as ``tests.faults.faults_helpers``)."""

from __future__ import annotations

import subprocess
import time

from tests.helpers.app import TEST_SEARCHPATH, search


def one_line(out: str, *needles: str) -> str:
    """The single line of ``out`` holding every needle; no traceback anywhere."""
    assert "Traceback" not in out, out[-3000:]
    lines = [
        ln
        for ln in out.splitlines()
        if all(n in ln for n in needles)
        and not ln.startswith("Error executing job with overrides")
        and "][" not in ln[:40]
    ]
    assert len(lines) == 1, f"{len(lines)} lines with {needles}:\n{out[-3000:]}"
    return lines[0]


def failed_with(proc: subprocess.CompletedProcess, *needles: str, code: int = 1) -> str:
    assert proc.returncode == code, (proc.returncode, proc.stderr[-3000:])
    return one_line(proc.stderr, *needles)


def statuses(uri: str, task: str | None = None, experiment: str = "sensemap-bench") -> list[str]:
    try:
        runs = search(uri, experiment)
    except Exception:  # noqa: BLE001 - no such experiment: no runs
        return []
    if task is not None and len(runs):
        runs = runs[runs["tags.task"] == task]
    return sorted(runs.status) if len(runs) else []


def runs_of(uri: str, task: str, experiment: str = "sensemap-bench"):
    runs = search(uri, experiment)
    return runs[runs["tags.task"] == task]


def wait_until(predicate, timeout: float, proc: subprocess.Popen | None = None, what: str = "") -> None:
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if predicate():
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"app exited ({proc.returncode}) before {what}")
        time.sleep(0.05)
    raise AssertionError(f"timed out waiting for {what}")


WAIT = [TEST_SEARCHPATH, "task=sbtest_wait"]
METRICS = [TEST_SEARCHPATH, "task=sbtest_metrics"]

#: generous: on two shared cores an app start (torch, MLflow, Hydra imports) can take minutes
APP_TIMEOUT = 600


def unet_train_args(conf, root, dataset, epochs: int) -> list[str]:
    """A small UNet fit through the app (no FID/LPIPS, no grids): what the interrupt and lock tests run."""
    from tests.helpers.models import base_overrides

    return ["-cp", str(conf), "model=unet", *base_overrides(root, dataset, epochs), "trainer.batch_size=2",
            "trainer.test.fid=false", "trainer.test.lpips=false", "trainer.grid_every=100"]
