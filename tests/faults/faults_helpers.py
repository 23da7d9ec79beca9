"""What every fault test asserts: the exit code, exactly one error line naming the key or file, and
the status of the job's MLflow run (imported as ``tests.faults.faults_helpers``)."""

from __future__ import annotations

import logging
import re
import subprocess
import sys
import time
from dataclasses import dataclass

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

    return ["-cp", str(conf), "model=unet", *base_overrides(root, dataset, epochs), "datamodule.batch_size=2",
            "evaluation.test.fid=false", "evaluation.test.lpips=false", "callbacks.tracking.grid_every=100"]


@dataclass(frozen=True)
class AppResult:
    code: int
    stderr: str


def app_in_process(args: list[str], store, monkeypatch, capsys) -> AppResult:
    """``python -m sensemap_bench *args`` run in this process: Hydra's real ``main`` with its exit code
    and its stderr, on the test's own store, in about a second (a subprocess spends 5-10 s importing)."""
    import hydra._internal.utils as hydra_utils

    from sensemap_bench.app import main

    monkeypatch.setenv("SENSEMAP_ROOT", str(store.root))
    monkeypatch.setenv("MLFLOW_TRACKING_URI", store.uri)
    monkeypatch.delenv("HYDRA_FULL_ERROR", raising=False)
    # Hydra re-raises instead of printing its one-line report when a trace function is set (coverage)
    monkeypatch.setattr(hydra_utils, "is_under_debugger", lambda: False)
    monkeypatch.setattr(sys, "argv", ["sensemap_bench", *args])
    root = logging.getLogger()
    handlers, level = root.handlers[:], root.level
    capsys.readouterr()
    try:
        main()
        code = 0
    except SystemExit as exc:
        code = exc.code if isinstance(exc.code, int) else 1
    finally:  # Hydra's job logging replaced the root handlers (a console one on the captured stdout)
        for handler in root.handlers:
            if handler not in handlers:
                handler.close()
        root.handlers[:] = handlers
        root.setLevel(level)
    return AppResult(code, capsys.readouterr().err)


def job_failed(res: AppResult, kind: str, message: str) -> str:
    """Exit 1 and the job's whole error on one line, ``<kind>: <message...> (traceback: ... of MLflow
    run <id>)``; returns that run's id."""
    assert res.code == 1, (res.code, res.stderr[-3000:])
    line = one_line(res.stderr, message)
    found = re.fullmatch(rf"{kind}: (.*) \(traceback: artifact error/traceback\.txt of MLflow run (\w+)\)", line)
    assert found and message in found.group(1), line
    return found.group(2)


def run_status(uri: str, run_id: str) -> str:
    from mlflow.tracking import MlflowClient

    return MlflowClient(uri).get_run(run_id).info.status
