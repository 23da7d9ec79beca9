"""Read the MLflow store: runs of a study as a pandas frame, the latest usable run per table row.

The frame has the layout of ``mlflow.search_runs(output_format="pandas")`` (``run_id``,
``experiment_id``, ``status``, ``start_time``, ``end_time``, ``metrics.<key>``, ``tags.<key>``) but is
built from an ``MlflowClient`` bound to an explicit URI: the fluent ``mlflow.search_runs`` reads the
process-global tracking URI, which the report (running inside its own tracked run) must not touch.
"""

from __future__ import annotations

import logging
import math
import numbers
from dataclasses import dataclass
from pathlib import Path

import pandas as pd

from sensemap_bench.report import schema
from sensemap_bench.tracking.store import with_retry

log = logging.getLogger(__name__)

FINISHED = "FINISHED"
BASE_COLUMNS = ("run_id", "experiment_id", "status", "start_time", "end_time", "artifact_uri")


def client_for(uri: str):
    """An MLflow client for the tracking store at ``uri``."""
    from mlflow.tracking import MlflowClient

    return MlflowClient(tracking_uri=uri)


def experiment_id(client, experiment: str) -> str | None:
    """Id of experiment ``experiment``, or None if the store has none by that name."""
    exp = with_retry(client.get_experiment_by_name)(experiment)
    return None if exp is None else exp.experiment_id


def runs_frame(runs) -> pd.DataFrame:
    """``mlflow.entities.Run`` objects → one row per run, ``metrics.*``/``tags.*`` columns."""
    records = []
    for r in runs:
        rec = {
            "run_id": r.info.run_id,
            "experiment_id": r.info.experiment_id,
            "status": r.info.status,
            "start_time": r.info.start_time,
            "end_time": r.info.end_time,
            "artifact_uri": r.info.artifact_uri,
        }
        rec.update({f"metrics.{k}": v for k, v in r.data.metrics.items()})
        rec.update({f"tags.{k}": v for k, v in r.data.tags.items()})
        records.append(rec)
    frame = pd.DataFrame.from_records(records, columns=None if records else list(BASE_COLUMNS))
    if not frame.empty:
        frame = frame.sort_values("start_time", ascending=False, kind="stable").reset_index(drop=True)
    return frame


def study_column(frame: pd.DataFrame) -> pd.Series:
    """The study of each run: its ``scale`` tag, or the ``experiment`` preset it ran under when the
    scale tag is missing or ``custom`` (a preset like ``experiment=demo`` is meant to set
    ``scale: demo``; this keeps such runs in their study even if the scale did not reach the tag)."""
    if frame.empty:
        return pd.Series([], dtype=object, index=frame.index)
    scale = frame.get(f"tags.{schema.TAG_SCALE}", pd.Series(None, index=frame.index, dtype=object))
    preset = frame.get(f"tags.{schema.TAG_EXPERIMENT}", pd.Series(None, index=frame.index, dtype=object))
    unset = scale.isna() | scale.isin(["", "custom"])
    usable_preset = preset.notna() & ~preset.isin(["", "null", "None"])
    return scale.where(~unset, preset.where(usable_preset, "custom")).fillna("custom")


def load_runs(uri: str, experiment: str, study: str | None = None, page_size: int = 1000) -> pd.DataFrame:
    """Every active run of ``experiment`` (of ``study`` when given, see ``study_column``), newest first;
    the frame has an extra ``study`` column."""
    client = client_for(uri)
    exp_id = experiment_id(client, experiment)
    if exp_id is None:
        log.warning("MLflow experiment %r not found at %s: the report will be empty", experiment, uri)
        frame = runs_frame([])
        frame["study"] = pd.Series(dtype=object)
        return frame
    runs, token = [], None
    while True:
        page = with_retry(client.search_runs)(
            [exp_id], max_results=page_size, page_token=token, order_by=["attributes.start_time DESC"],
        )
        runs.extend(page)
        token = page.token
        if not token:
            break
    frame = runs_frame(runs)
    frame["study"] = study_column(frame)
    if study is not None:
        frame = frame[frame["study"] == study].reset_index(drop=True)
    return frame


def studies(frame: pd.DataFrame, tasks: tuple[str, ...] = ("train", "explore", "stats")) -> list[str]:
    """The studies of the runs of ``tasks`` in a frame (what ``make report`` reports on)."""
    task_col = f"tags.{schema.TAG_TASK}"
    if frame.empty or task_col not in frame:
        return []
    found = set(study_column(frame)[frame[task_col].isin(tasks)].dropna())
    return sorted(found - {"custom"}) or sorted(found)


@dataclass(frozen=True)
class Skip:
    """A candidate run that was passed over, and why (shown in the report and logged as a warning)."""

    table: str
    row: str
    run_id: str
    status: str
    reason: str

    def message(self) -> str:
        """One line saying which run a row skipped and why."""
        return f"{self.table}/{self.row}: skipped run {self.run_id} ({self.status}): {self.reason}"


@dataclass(frozen=True)
class Selection:
    """The run chosen for a row (None if no usable run) and the runs passed over, with why."""
    run: pd.Series | None
    skipped: tuple[Skip, ...]


def candidates(frame: pd.DataFrame, tasks: str | tuple[str, ...], filters, exclude=None) -> pd.DataFrame:
    """Runs of ``tasks`` whose tags equal ``filters`` (a tag no run has matches nothing) and differ
    from ``exclude``, newest first."""
    if frame.empty or f"tags.{schema.TAG_TASK}" not in frame:
        return frame.iloc[0:0]
    tasks = (tasks,) if isinstance(tasks, str) else tuple(tasks)
    mask = frame[f"tags.{schema.TAG_TASK}"].isin(tasks)
    for key, value in dict(filters).items():
        col = f"tags.{key}"
        if col not in frame:
            return frame.iloc[0:0]
        mask &= frame[col] == value
    for key, value in dict(exclude or {}).items():
        col = f"tags.{key}"
        if col in frame:
            mask &= frame[col] != value
    return frame[mask]


def missing_metrics(run: pd.Series, keys) -> list[str]:
    """Metric keys absent from ``run`` or not finite (NaN/inf mean a broken evaluation)."""
    out = []
    for key in keys:
        value = run.get(f"metrics.{key}")
        if value is None or not isinstance(value, numbers.Real) or not math.isfinite(float(value)):
            out.append(key)
    return out


def select_run(frame: pd.DataFrame, spec: schema.TableSpec, row: schema.Row) -> Selection:
    """The newest FINISHED run of the row that has every required metric; newer unusable runs are
    returned as skips (FAILED/KILLED/RUNNING, or FINISHED without the metrics: a partial run)."""
    skipped: list[Skip] = []
    required = schema.required_metrics(spec)
    for _, run in candidates(frame, spec.tasks, row.filters, row.exclude).iterrows():
        status = str(run["status"])
        if status != FINISHED:
            skipped.append(Skip(spec.id, row.id, run["run_id"], status, f"run status {status}"))
            continue
        missing = missing_metrics(run, required)
        if missing:
            skipped.append(Skip(spec.id, row.id, run["run_id"], status,
                                f"partial run: no finite metric {', '.join(missing)}"))
            continue
        return Selection(run, tuple(skipped))
    return Selection(None, tuple(skipped))


def download_artifact(uri: str, run_id: str, artifact_path: str, dst: Path) -> Path | None:
    """Download one artifact of a run into ``dst``; ``None`` (with a warning) when it is not there."""
    client = client_for(uri)
    parent = str(Path(artifact_path).parent)
    names = {f.path for f in with_retry(client.list_artifacts)(run_id, None if parent == "." else parent)}
    if artifact_path not in names:
        log.warning("run %s has no artifact %s", run_id, artifact_path)
        return None
    dst.mkdir(parents=True, exist_ok=True)
    return Path(with_retry(client.download_artifacts)(run_id, artifact_path, str(dst)))


def list_files(uri: str, run_id: str, prefix: str | None = None, suffix: str = ".png") -> list[str]:
    """Artifact paths under ``prefix`` (recursively) ending in ``suffix``, sorted."""
    client = client_for(uri)
    out, stack = [], [prefix]
    while stack:
        for f in with_retry(client.list_artifacts)(run_id, stack.pop()):
            if f.is_dir:
                stack.append(f.path)
            elif f.path.lower().endswith(suffix):
                out.append(f.path)
    return sorted(out)
