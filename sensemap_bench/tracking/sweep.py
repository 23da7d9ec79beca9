"""Hydra callback that makes a multirun one MLflow parent run with the jobs as its children.

The parent is created in the launching process before any job starts (so parallel jobs never race to
create it) and handed to jobs through the environment, which Hydra's local, joblib and submitit
launchers pass on. It ends FINISHED when every child finished, else FAILED; an ``atexit`` hook closes
it when Hydra re-raises a job's exception and ``on_multirun_end`` is never reached.
"""

from __future__ import annotations

import atexit
import logging
import os
import uuid

from hydra.experimental.callback import Callback
from omegaconf import DictConfig

from sensemap_bench.config import project_root
from sensemap_bench.tracking import owner as owners
from sensemap_bench.tracking import provenance
from sensemap_bench.tracking.run import PARENT_ENV, SWEEP_ENV, make_client, tracking_settings
from sensemap_bench.tracking.signals import install_sigterm, restore_sigterm
from sensemap_bench.tracking.store import (
    TrackingUnavailable,
    ensure_experiment,
    first_line,
    redact,
    with_retry,
)

log = logging.getLogger(__name__)


class SweepParentRun(Callback):
    """Hydra callback: a parent MLflow run for a multirun sweep, closed with the status its children imply."""
    def __init__(self) -> None:
        self.client = None
        self.parent_id: str | None = None
        self.previous_sigterm = None

    def on_multirun_start(self, config: DictConfig, **kwargs) -> None:
        """Create the parent run, or stop the sweep before any job starts.

        Hydra only warns about exceptions raised in callbacks and would launch every job without a
        parent, so an unusable store ends the process here (``SystemExit``: one line, exit code 1).
        """
        try:
            self.start(config)
        except TrackingUnavailable as exc:
            raise SystemExit(f"Error: {exc}") from None
        except Exception as exc:  # noqa: BLE001 - never launch a sweep whose runs would be orphans
            uri = redact(tracking_settings(config)[0])
            raise SystemExit(
                f"Error: cannot create the sweep's parent run at {uri!r}: {first_line(exc)}"
            ) from None

    def start(self, config: DictConfig) -> None:
        """Create the sweep's parent run in the configured store."""
        uri, experiment, artifact_root = tracking_settings(config)
        self.client = make_client(uri)
        experiment_id = ensure_experiment(self.client, experiment, artifact_root, uri)
        sweep_id = uuid.uuid4().hex[:12]
        task = config.task.name
        scale = str(config.get("scale", "custom"))
        commit = provenance.git_state(provenance.code_root() or project_root())["git_commit"]
        tags = {
            "mlflow.runName": " ".join(["sweep", task, *([scale] if scale != "custom" else []), sweep_id]),
            "task": task,
            "sweep_id": sweep_id,
            "sensemap.role": "sweep",
            "sweep_overrides": " ".join(config.hydra.overrides.task),
            **provenance.mlflow_source_tags(commit),
            **owners.this_process().tags(),  # a SIGKILLed sweep's parent is reconciled like any run
        }
        run = with_retry(self.client.create_run)(experiment_id, tags=tags, run_name=tags["mlflow.runName"])
        self.parent_id = run.info.run_id
        os.environ[PARENT_ENV] = self.parent_id
        os.environ[SWEEP_ENV] = sweep_id
        atexit.register(self.close, None)
        # SIGTERM between jobs (or to a launcher waiting on workers) must still close the parent
        self.previous_sigterm = install_sigterm()
        log.info("MLflow sweep parent run %s (sweep %s)", self.parent_id, sweep_id)

    def on_multirun_end(self, config: DictConfig, **kwargs) -> None:
        """Close the parent run and restore the SIGTERM handler."""
        self.close(None)
        restore_sigterm(self.previous_sigterm)

    def close(self, status: str | None) -> None:
        """End the parent run with ``status`` (None: derived from its children's statuses)."""
        if self.parent_id is None or self.client is None:
            return
        parent, self.parent_id = self.parent_id, None
        if status is None:
            children = child_runs(self.client, parent)
            status = parent_status([c.info.status for c in children])
            for child in children:
                # a job killed outright (SIGKILL, OOM) cannot close its own run; the sweep is over now
                if child.info.status == "RUNNING":
                    with_retry(self.client.set_terminated)(child.info.run_id, status="KILLED")
        with_retry(self.client.set_terminated)(parent, status=status)
        os.environ.pop(PARENT_ENV, None)
        os.environ.pop(SWEEP_ENV, None)


def child_runs(client, parent_id: str) -> list:
    """Every child of ``parent_id`` (paged: a sweep may have more runs than one search page)."""
    experiment_id = with_retry(client.get_run)(parent_id).info.experiment_id
    runs, token = [], None
    while True:
        page = with_retry(client.search_runs)(
            [experiment_id],
            filter_string=f"tags.`mlflow.parentRunId` = '{parent_id}'",
            max_results=1000,
            page_token=token,
        )
        runs.extend(page)
        token = page.token
        if not token:
            return runs


def parent_status(children: list[str]) -> str:
    """FINISHED when every child finished; KILLED when the sweep was interrupted (a child KILLED or
    left unfinished, none FAILED); FAILED when a child failed or there were no children."""
    if not children or "FAILED" in children:
        return "FAILED"
    if all(c == "FINISHED" for c in children):
        return "FINISHED"
    return "KILLED"
