"""One MLflow run per job, ended FINISHED, FAILED (traceback attached) or KILLED; never left RUNNING.

Uses ``MlflowClient`` with an explicit URI rather than the fluent API's process-global state, so
Lightning's logger, parallel jobs and tests cannot pick up a stale default store. Which signal ended
a job (KILLED, not FAILED) is ``tracking.signals``' business.
"""

from __future__ import annotations

import hashlib
import logging
import os
import signal
import sys
import tempfile
import traceback
from collections.abc import Iterator, Mapping
from contextlib import ExitStack, contextmanager
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from omegaconf import DictConfig, OmegaConf

from sensemap_bench.config import project_root
from sensemap_bench.tracking import owner as owners
from sensemap_bench.tracking import provenance
from sensemap_bench.tracking.job_errors import JobFailed, compact_errors, error_line
from sensemap_bench.tracking.signals import (
    clear_received,
    install_sigint,
    install_sigterm,
    interrupt_signal,
    restore_sigint,
    restore_sigterm,
)
from sensemap_bench.tracking.store import (
    TrackingUnavailable,
    check_reachable,
    check_sqlite_path,
    ensure_experiment,
    first_line,
    redact,
    resolve_tracking_uri,
    with_retry,
)

log = logging.getLogger(__name__)

PARENT_ENV = "SENSEMAP_PARENT_RUN_ID"
RUN_ENV = "SENSEMAP_RUN_ID"
RESUMED_ENV = "SENSEMAP_RUN_RESUMED"
SWEEP_ENV = "SENSEMAP_SWEEP_ID"
TAG_PREFIX = "sensemap."
NAME_GROUPS = ("model", "loss", "explorer", "dataset")


@dataclass
class TrackedRun:
    """A thin handle on one MLflow run: everything a task needs to log, with sqlite-lock retries."""

    client: Any
    run_id: str
    experiment_id: str
    uri: str
    resumed: bool = False
    tags: dict[str, str] = field(default_factory=dict)

    def log_metrics(self, metrics: Mapping[str, float], step: int | None = None) -> None:
        """Log ``metrics`` at ``step`` (0 if None) in batches, retrying on a busy store."""
        import time

        from mlflow.entities import Metric

        ts = int(time.time() * 1000)
        batch = [Metric(k, float(v), ts, step or 0) for k, v in metrics.items()]
        for i in range(0, len(batch), 500):
            with_retry(self.client.log_batch)(self.run_id, metrics=batch[i : i + 500])

    def log_params(self, params: Mapping[str, Any]) -> None:
        """Log the ``params`` the run does not have yet (MLflow params are write-once), values cut to 6000
        characters."""
        from mlflow.entities import Param

        existing = with_retry(self.client.get_run)(self.run_id).data.params
        fresh = [Param(k, str(v)[:6000]) for k, v in params.items() if k not in existing]
        for i in range(0, len(fresh), 100):
            with_retry(self.client.log_batch)(self.run_id, params=fresh[i : i + 100])

    def set_tags(self, tags: Mapping[str, Any]) -> None:
        """Set ``tags`` on the run and in ``self.tags``, values as text."""
        from mlflow.entities import RunTag

        self.tags.update({k: str(v) for k, v in tags.items()})
        batch = [RunTag(k, str(v)) for k, v in tags.items()]
        if batch:
            with_retry(self.client.log_batch)(self.run_id, tags=batch)

    def log_artifact(self, path: str | Path, artifact_path: str | None = None) -> None:
        """Upload the file at ``path`` under ``artifact_path`` of the run's artifacts."""
        with_retry(self.client.log_artifact)(self.run_id, str(path), artifact_path)

    def log_artifacts(self, directory: str | Path, artifact_path: str | None = None) -> None:
        """Upload every file in ``directory`` under ``artifact_path``."""
        with_retry(self.client.log_artifacts)(self.run_id, str(directory), artifact_path)

    def log_text(self, text: str, artifact_file: str) -> None:
        """Store ``text`` as the artifact file ``artifact_file`` (a relative path)."""
        with tempfile.TemporaryDirectory() as tmp:
            path = Path(tmp) / Path(artifact_file).name
            path.write_text(text)
            parent = str(Path(artifact_file).parent)
            self.log_artifact(path, None if parent == "." else parent)

    def log_dict(self, data: Mapping[str, Any], artifact_file: str) -> None:
        """Store ``data`` as sorted, indented JSON in ``artifact_file``."""
        import json

        self.log_text(json.dumps(data, indent=2, sort_keys=True, default=str), artifact_file)

    def artifact_uri(self) -> str:
        """Where the run's artifacts live."""
        return with_retry(self.client.get_run)(self.run_id).info.artifact_uri


class SecondaryRankRun(TrackedRun):
    """What a non-zero rank of a distributed job gets: the rank-0 run's id, and logging that does nothing.

    Every rank runs the task (Lightning re-launches the app, SLURM starts one task per GPU), but a
    job is one MLflow run, written by rank 0 only.
    """

    def log_metrics(self, metrics, step=None) -> None:
        """No-op: only rank 0 logs to the store."""

    def log_params(self, params) -> None:
        """No-op: only rank 0 logs to the store."""

    def set_tags(self, tags) -> None:
        """Keep ``tags`` locally (code reads ``self.tags``); only rank 0 writes them to the store."""
        self.tags.update({k: str(v) for k, v in tags.items()})

    def log_artifact(self, path, artifact_path=None) -> None:
        """No-op: only rank 0 logs to the store."""

    def log_artifacts(self, directory, artifact_path=None) -> None:
        """No-op: only rank 0 logs to the store."""

    def log_text(self, text, artifact_file) -> None:
        """No-op: only rank 0 logs to the store."""

    def artifact_uri(self) -> str:
        """Empty: a secondary rank has no artifact store."""
        return ""


def make_client(uri: str, create_dirs: bool = False):
    """An ``MlflowClient`` on ``uri``; a store that cannot be reached or used: ``TrackingUnavailable``."""
    from mlflow.tracking import MlflowClient

    check_reachable(uri)  # before MLflow's own minutes-long connection retries
    check_sqlite_path(uri, create_dirs)  # before MLflow creates folders or a fresh store somewhere
    try:
        return MlflowClient(tracking_uri=uri)
    except Exception as exc:  # noqa: BLE001 - e.g. an sqlite file that cannot be opened
        raise TrackingUnavailable(
            f"MLflow tracking URI {redact(uri)!r} cannot be used: {first_line(exc)}"
        ) from None


def tracking_settings(cfg: DictConfig) -> tuple[str, str, str | None]:
    """(tracking URI resolved against the project root, experiment name, artifact root or None) from
    ``cfg.tracking``."""
    tracking = cfg.get("tracking") or {}
    uri = resolve_tracking_uri(tracking.get("uri"), project_root())
    return uri, tracking.get("experiment", "sensemap-bench"), tracking.get("artifact_root")


def run_key(cfg: DictConfig) -> str:
    """Identity of a job's configuration: the same command (same resolved config) gives the same key."""
    data = OmegaConf.to_container(cfg, resolve=True)
    data.pop("hydra", None)
    data.pop("tracking", None)
    text = OmegaConf.to_yaml(OmegaConf.create(data))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def run_name(task: str, choices: Mapping[str, str], job_num: int | None, scale: str = "custom") -> str:
    """What the run is, as the runs table shows it: ``train unet+mix demo``, ``explore sensemap demo #2``
    (task, its choices, the scale unless custom, the job number in a sweep)."""
    parts = [task, "+".join(choices[g] for g in NAME_GROUPS if g in choices and relevant(task, g))]
    if scale and scale != "custom":
        parts.append(scale)
    if job_num is not None:
        parts.append(f"#{job_num}")
    return " ".join(p for p in parts if p)


def relevant(task: str, group: str) -> bool:
    """Whether config group ``group`` says what a run of ``task`` is about, so its choice becomes a run tag."""
    if task in ("explore",):
        return group in ("explorer", "dataset")
    if task in ("build_dataset", "stats", "fetch_data"):
        return group == "dataset"
    if task in ("report", "world_stats"):
        return False
    return group in ("model", "loss")  # the dataset is the run's dataset input (Dataset column)


def hydra_runtime() -> tuple[list[str], int | None, Path | None, str | None]:
    """(task overrides, job number in a multirun, job log file, sweep id)."""
    try:
        from hydra.core.hydra_config import HydraConfig
        from hydra.types import RunMode

        if not HydraConfig.initialized():
            return [], None, None, None
        hc = HydraConfig.get()
        overrides = list(hc.overrides.task)
        multirun = hc.mode == RunMode.MULTIRUN
        logfile = Path(hc.runtime.output_dir) / f"{hc.job.name}.log"
        sweep_id = os.environ.get(SWEEP_ENV) if multirun else None
        return overrides, (hc.job.num if multirun else None), logfile, sweep_id
    except Exception:  # noqa: BLE001
        return [], None, None, None


def find_resumable(client, experiment_id: str, key: str) -> str | None:
    """The latest unfinished run of ``key`` that no live process may own: ended FAILED/KILLED, or a
    RUNNING run from before owners were recorded (a RUNNING one of a dead owner on this host was marked
    KILLED by ``owners.reconcile``; one of another host may still be running there)."""
    runs = with_retry(client.search_runs)(
        [experiment_id],
        filter_string=f"tags.`{TAG_PREFIX}run_key` = '{key}' and attributes.status != 'FINISHED'",
        order_by=["attributes.start_time DESC"],
        max_results=20,
    )
    for r in runs:
        if r.info.status != "RUNNING" or owners.TAG_HOST not in r.data.tags:
            return r.info.run_id
    return None


def lock_folder(cfg: DictConfig) -> Path:
    """Folder of the run-key lock files, under ``paths.root`` (or the project root)."""
    return Path(str(OmegaConf.select(cfg, "paths.root", default=None) or project_root())) / "outputs" / "locks"


@contextmanager
def tracked_run(cfg: DictConfig, task: str | None = None, resume: bool = False) -> Iterator[TrackedRun]:
    """Open the job's MLflow run, log config/overrides/provenance, and always close it with a status.

    ``resume=True`` reopens the latest unfinished run with the same config key (a job that was killed,
    even by SIGKILL, continues into the same run).
    """
    task = task or cfg.task.name
    uri, experiment, artifact_root = tracking_settings(cfg)
    rank = provenance.global_rank()
    if rank > 0:
        log.info("rank %d: logging is left to rank 0 (run %s)", rank, os.environ.get(RUN_ENV, "?"))
        # same run id and resume state as rank 0: a resumed fit must not clear rank 0's checkpoints
        yield SecondaryRankRun(
            None, os.environ.get(RUN_ENV, ""), "", uri, resumed=os.environ.get(RESUMED_ENV) == "1"
        )
        return
    client = make_client(uri, create_dirs=bool(OmegaConf.select(cfg, "tracking.create_dirs", default=False)))
    experiment_id = ensure_experiment(client, experiment, artifact_root, uri)
    overrides, job_num, logfile, sweep_id = hydra_runtime()
    choices = provenance.hydra_choices()
    key = run_key(cfg)
    parent = os.environ.get(PARENT_ENV) if job_num is not None else None

    from mlflow.entities import RunTag

    held = ExitStack()
    if resume:  # one job per config at a time: no two adopt the same run or share a checkpoint folder
        held.enter_context(owners.job_lock(lock_folder(cfg), key, task))
    try:
        owner = owners.this_process()
        writable(uri, lambda: owners.reconcile(
            client, [e.experiment_id for e in with_retry(client.search_experiments)()], f"process {owner.pid}"
        ))
        run_id = find_resumable(client, experiment_id, key) if resume else None
        resumed = run_id is not None
        if resumed:
            with_retry(client.log_batch)(run_id, tags=[RunTag(k, v) for k, v in owner.tags().items()])
            with_retry(client.update_run)(run_id, status="RUNNING")
            log.info("resuming MLflow run %s", run_id)
        else:
            tags = {"mlflow.runName": run_name(task, choices, job_num, str(cfg.get("scale", "custom"))), **owner.tags()}
            if parent:
                tags["mlflow.parentRunId"] = parent
            run_id = writable(uri, lambda: with_retry(client.create_run)(
                experiment_id, tags=tags, run_name=tags["mlflow.runName"]
            ).info.run_id)
    except BaseException:
        held.close()
        raise
    run = TrackedRun(client, run_id, experiment_id, uri, resumed=resumed)
    os.environ[RUN_ENV] = run_id  # inherited by ranks Lightning launches for this job
    os.environ[RESUMED_ENV] = "1" if resumed else "0"

    clear_received()
    previous = install_sigterm()
    previous_int = install_sigint()
    status = "FINISHED"
    try:
        log_provenance(run, cfg, task, choices, key, sweep_id, overrides)
        yield run
    except BaseException as exc:
        signum = interrupt_signal(exc)
        if signum is not None:
            status = "KILLED"
            name = signal.Signals(signum).name
            again = "; the same command resumes it" if resume else ""
            message = f"Interrupted by {name}: MLflow run {run_id} ended KILLED{again}"
            log.warning(message)
            if compact_errors():
                print(message, file=sys.stderr)
                raise SystemExit(128 + signum) from None
            raise
        status = "FAILED"
        try:
            run.log_text(traceback.format_exc(), "error/traceback.txt")
        except Exception:  # noqa: BLE001 - keep the task's error, still end the run
            log.warning("could not attach the traceback to run %s", run_id)
        if isinstance(exc, Exception) and compact_errors():
            line = error_line(exc)
            log.error("%s", line)
            raise JobFailed(f"{line} (traceback: artifact error/traceback.txt of MLflow run {run_id})") from exc
        raise
    finally:
        restore_sigterm(previous)
        os.environ.pop(RUN_ENV, None)
        os.environ.pop(RESUMED_ENV, None)
        if logfile is not None and logfile.is_file():
            try:
                run.log_artifact(logfile, "logs")
            except Exception:  # noqa: BLE001 - the status below matters more than the log copy
                log.warning("could not attach log file %s", logfile)
        with_retry(client.set_terminated)(run_id, status=status)
        restore_sigint(previous_int)  # only now: a second Ctrl-C while winding down is ignored
        held.close()


def log_provenance(
    run: TrackedRun,
    cfg: DictConfig,
    task: str,
    choices: Mapping[str, str],
    key: str,
    sweep_id: str | None,
    overrides: list[str],
) -> None:
    """Tags (task, choices, git, version, sweep), the flattened config as params, config YAML artifacts."""
    git = provenance.git_state(provenance.code_root() or project_root())
    # the user's own tags (``+tags.<key>=<value>``) first: the harness's own ones always win
    tags = {
        **{str(k): str(v) for k, v in (cfg.get("tags") or {}).items()},
        "task": task,
        **{
            g: choices.get(g, "")
            for g in ("model", "loss", "dataset", "explorer", "experiment")
            if g in choices
        },
        **git,
        "package_version": provenance.package_version(),
        **provenance.mlflow_source_tags(git["git_commit"]),
        "scale": str(cfg.get("scale", "custom")),
        f"{TAG_PREFIX}run_key": key,
    }
    if sweep_id:
        tags["sweep_id"] = sweep_id
    run.set_tags(tags)
    run.log_params(provenance.flatten(OmegaConf.masked_copy(cfg, [k for k in cfg if k != "hydra"])))
    run.log_text(OmegaConf.to_yaml(cfg, resolve=True), "config/config.yaml")
    run.log_text(OmegaConf.to_yaml(OmegaConf.create(overrides)), "config/overrides.yaml")


def writable(uri: str, fn):
    """``fn()``, with a write refused by a read-only sqlite store as one ``TrackingUnavailable`` line."""
    try:
        return fn()
    except Exception as exc:
        if "readonly database" in str(exc).lower() or "read-only" in str(exc).lower():
            raise TrackingUnavailable(
                f"MLflow tracking URI {redact(uri)!r} is read-only ({first_line(exc)}); "
                "point tracking.uri at a store you can write"
            ) from None
        raise
