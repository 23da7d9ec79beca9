"""Build a SenseMapDataset: drive a robot through floor plans and save robot-centred crops.

Order and identity. The floor plans of the configured source(s) are put in a seeded random order;
map ``i`` of that order goes to ``test`` when ``floor((i+1)(1-r)) > floor(i(1-r))`` (``r`` = train
ratio), which splits by map (no map in both splits) and keeps the ratio in every prefix. Maps are
simulated in that order until the prefix holds ``samples`` crops; the last map contributes just what
is needed. A map's samples depend only on the seed and the map's id, never on the worker that ran it,
so the same config gives byte-identical files and manifest with any number of workers.

Safety. Everything is written under ``<datasets>/.<id>.partial/``. Each map is one shard, written in a
``.tmp-`` folder and renamed into ``shards/`` when complete, so an interrupted build (Ctrl-C, SIGKILL)
resumes from its finished shards and never keeps a truncated sample; finished shards are re-hashed
against their rows before reuse (a power cut can leave a renamed folder with unwritten files; such a
shard is redone). The final layout is
assembled with hard links in a temporary folder and renamed to ``<datasets>/<id>/`` in one step; the
partial folder is then removed. A lock file keeps two builders out of the same partial folder.
"""

from __future__ import annotations

import contextlib
import fcntl
import json
import logging
import multiprocessing as mp
import os
import shutil
import signal
import time
from collections import deque
from collections.abc import Iterator, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass, replace
from pathlib import Path

import numpy as np
import yaml
from omegaconf import DictConfig

from sensemap_bench.data import layout
from sensemap_bench.data.identity import build_spec, dataset_dir, dataset_id, resolve_fallback, spec_hash
from sensemap_bench.data.simulate import MapJob, ShardSample, SimSettings, iter_jobs, simulate_map
from sensemap_bench.workers import portable_errors

log = logging.getLogger(__name__)

SHARDS = "shards"
SHARD_ROWS = "rows.csv"
SHARD_META = "meta.json"
TMP_PREFIX = ".tmp-"


def split_of(index: int, train_ratio: float) -> str:
    """Map position -> split, spreading test maps evenly so every prefix keeps the ratio."""
    if not 0.0 < train_ratio <= 1.0:
        raise ValueError(f"dataset.train_ratio must be in (0, 1], got {train_ratio}")
    t = 1.0 - train_ratio
    return "test" if np.floor((index + 1) * t + 1e-9) > np.floor(index * t + 1e-9) else "train"


@dataclass(frozen=True)
class BuildReport:
    """What a build did: where the dataset is, how many samples/maps, and how long it took."""

    path: Path
    dataset_id: str
    samples: int
    train: int
    test: int
    maps: dict[str, int]
    seconds: float
    built: bool  # False when the dataset already existed
    shards_reused: int = 0

    @property
    def samples_per_s(self) -> float:
        """Build throughput; NaN when no time was measured."""
        return self.samples / self.seconds if self.seconds > 0 else float("nan")


def val_fraction_of(cfg: DictConfig) -> float:
    """The share of training maps the DataModule holds out for validation (``datamodule.val_fraction``)."""
    from omegaconf import OmegaConf

    return float(OmegaConf.select(cfg, "datamodule.val_fraction", default=0.1))


def split_fault(train: int, test: int, maps_train: int, maps_test: int, val_fraction: float = 0.1) -> str | None:
    """Why a dataset with these counts cannot serve training and testing (None when it can).

    Training carves its validation maps from the train split (``datamodule.val_fraction``), so it
    needs two train maps; the test metrics need two test samples (as ``tasks.train.check_split_sizes``)."""
    need_maps = 2 if val_fraction > 0 else 1
    if maps_train >= need_maps and train > 0 and test >= 2:
        return None
    return (f"train {train} samples ({maps_train} maps), test {test} samples ({maps_test} maps): training "
            f"needs >= {need_maps} train maps (validation is carved by map) and testing >= 2 test samples")


def _split_error(ident: str, fault: str, cfg: DictConfig) -> ValueError:
    d = cfg.dataset
    return ValueError(f"dataset {ident} cannot serve training and testing: {fault}; raise dataset.samples "
                      f"(now {d.get('samples')}) or take fewer crops per map (dataset.starts_per_map="
                      f"{d.get('starts_per_map')}, dataset.samples_per_episode={d.get('samples_per_episode')})")


def check_report_splits(report: BuildReport, cfg: DictConfig) -> None:
    """``ValueError`` naming the counts when a built dataset cannot serve training and testing."""
    if not report.maps:  # a foreign dataset: no map information, the loader checks it
        return
    fault = split_fault(report.train, report.test, report.maps.get("train", 0), report.maps.get("test", 0),
                        val_fraction_of(cfg))
    if fault:
        raise _split_error(report.dataset_id, fault, cfg)


# --------------------------------------------------------------------------------------------------
# Shards
# --------------------------------------------------------------------------------------------------


def shard_name(job: MapJob) -> str:
    """File stem of a map job's shard: its index, zero-padded so shards sort in job order, and its key."""
    return f"{job.index:06d}-{job.key}"


def write_shard(shards_dir: Path, job: MapJob, samples: Sequence[ShardSample], meta: dict) -> None:
    """Write a complete shard atomically: into a temp folder, then one rename."""
    final = shards_dir / shard_name(job)
    tmp = shards_dir / f"{TMP_PREFIX}{shard_name(job)}-{os.getpid()}"
    shutil.rmtree(tmp, ignore_errors=True)
    records = []
    for s in samples:
        h_obs, h_gt = layout.write_pair(tmp, job.split, s.name, s.obs_img, s.gt_img)
        records.append(layout.SampleRecord(
            s.name, job.split, job.source, job.map_id, s.start, s.step,
            round(s.x, 6), round(s.y, 6), round(s.theta, 6), round(s.coverage, 6), h_obs, h_gt))
    (tmp).mkdir(parents=True, exist_ok=True)
    (tmp / SHARD_ROWS).write_text(layout.manifest_text(records))
    # The meta file is written last: a shard folder without it is never taken as finished.
    (tmp / SHARD_META).write_text(json.dumps({**meta, "samples": len(records)}, sort_keys=True))
    os.rename(tmp, final)


def read_shard(shards_dir: Path, job: MapJob, verify: bool = False
               ) -> tuple[list[layout.SampleRecord], dict] | None:
    """A finished shard's records in sample order, or None if the map has not been completed.

    ``verify`` re-hashes its files against its rows (used when resuming: after a power cut a renamed
    folder may hold files the disk never finished writing); a shard that fails is removed and redone.
    """
    d = shards_dir / shard_name(job)
    if not (d / SHARD_META).is_file():
        return None
    try:
        records = layout.read_manifest(d / SHARD_ROWS)
        if verify:
            for r in records:
                for path, digest in ((layout.obs_path(d, r.split, r.name), r.obs_sha256),
                                     (layout.gt_path(d, r.split, r.name), r.gt_sha256)):
                    if layout.sha256_bytes(path.read_bytes()) != digest:
                        raise layout.LayoutError(path, "SHA-256 differs from the shard's rows")
        meta = json.loads((d / SHARD_META).read_text())
    except (OSError, ValueError) as exc:
        log.warning("shard %s is damaged (%s); it will be rebuilt", d, exc)
        shutil.rmtree(d, ignore_errors=True)
        return None
    records.sort(key=lambda r: (r.start, r.step))
    return records, meta


@portable_errors
def _run_job(args: tuple[str, MapJob, SimSettings]) -> tuple[list[layout.SampleRecord], dict]:
    """Worker: simulate one map and write its shard; returns its records (sample order) and meta."""
    shards_dir, job, settings = Path(args[0]), args[1], args[2]
    samples, meta = simulate_map(job, settings)
    write_shard(shards_dir, job, samples, meta)
    return read_shard(shards_dir, job)  # type: ignore[return-value]


class _Ready:
    """A result known without a worker (a shard finished by an earlier, interrupted build)."""

    def __init__(self, value):
        self.value = value

    def result(self):
        return self.value


def _worker_init() -> None:
    """Workers die quietly on SIGTERM and leave Ctrl-C to the parent (which then stops them), instead
    of inheriting the parent's handlers (the tracked run turns SIGTERM into an exception)."""
    signal.signal(signal.SIGTERM, signal.SIG_DFL)
    signal.signal(signal.SIGINT, signal.SIG_IGN)


def _stop_pool(pool: ProcessPoolExecutor) -> None:
    """Cancel queued maps and stop the ones in flight (their shards are not needed)."""
    procs = list((getattr(pool, "_processes", None) or {}).values())  # no public API to stop running tasks
    pool.shutdown(wait=False, cancel_futures=True)
    for proc in procs:
        if proc.is_alive():
            proc.terminate()
    for proc in procs:
        proc.join(timeout=10)


def _results(jobs: Iterator[MapJob], shards_dir: Path, settings: SimSettings, workers: int
             ) -> Iterator[tuple[MapJob, list[layout.SampleRecord], dict]]:
    """(job, records, meta) in map order. Lazy, with at most ``2 × workers`` maps in flight, so plans
    are loaded only as needed and the caller can stop as soon as it has enough samples. A worker that
    dies (killed, out of memory) fails the build with ``BrokenProcessPool`` instead of hanging it."""
    pool = None
    if workers > 1:
        ctx = mp.get_context("spawn" if os.environ.get("SENSEMAP_SPAWN") else "fork")
        pool = ProcessPoolExecutor(workers, mp_context=ctx, initializer=_worker_init)
    pending: deque = deque()

    def submit() -> bool:
        job = next(jobs, None)
        if job is None:
            return False
        done = read_shard(shards_dir, job, verify=True)
        if done is not None:
            pending.append((job.bookkeeping(), _Ready((done[0], {**done[1], "reused": True}))))
        elif pool is None:
            pending.append((job.bookkeeping(), _Ready(_run_job((str(shards_dir), job, settings)))))
        else:
            pending.append((job.bookkeeping(), pool.submit(_run_job, (str(shards_dir), job, settings))))
        return True

    try:
        for _ in range(max(1, 2 * workers)):
            if not submit():
                break
        while pending:
            job, fut = pending.popleft()
            records, meta = fut.result()
            submit()
            yield job, records, meta
    finally:
        if pool is not None:
            _stop_pool(pool)


# --------------------------------------------------------------------------------------------------
# Build
# --------------------------------------------------------------------------------------------------


@contextlib.contextmanager
def _lock(path: Path) -> Iterator[None]:
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w") as f:
        try:
            fcntl.flock(f, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            raise RuntimeError(f"{path}: another build of this dataset is running") from None
        try:
            yield
        finally:
            fcntl.flock(f, fcntl.LOCK_UN)


def config_text(cfg: DictConfig | dict, ident: str) -> str:
    """The ``config.yaml`` stored with a dataset: its id and the settings that built it."""
    spec = build_spec(cfg)
    return yaml.safe_dump({"dataset_id": ident, "hash": spec_hash(spec), **spec}, sort_keys=True)


def build_dataset(cfg: DictConfig, progress: bool = True, workers: int | None = None,
                  require_splits: bool = False) -> BuildReport:
    """Build the dataset ``cfg`` describes (or find it built) and return where it is.

    ``require_splits``: a selection that cannot serve training and testing (``split_fault``) is an
    error before anything is assembled (its shards stay for a larger build to reuse)."""
    t0 = time.perf_counter()
    cfg = resolve_fallback(cfg)
    dest = dataset_dir(cfg)
    ident = dataset_id(cfg)
    if cfg.dataset.get("root"):  # an existing folder in the layout (e.g. the published dataset)
        return _existing_report(dest, dest.name, time.perf_counter() - t0)
    if (dest / layout.MANIFEST).is_file():
        return _existing_report(dest, ident, time.perf_counter() - t0)
    settings = SimSettings.from_cfg(cfg)
    workers = int(workers if workers is not None else cfg.dataset.get("workers", 1) or 1)
    target = int(cfg.dataset.samples)
    partial = dest.parent / f".{dest.name}.partial"
    shards_dir = partial / SHARDS
    with _lock(dest.parent / f".{dest.name}.lock"):
        if (dest / layout.MANIFEST).is_file():  # finished by another process while we waited
            return _existing_report(dest, ident, time.perf_counter() - t0)
        shards_dir.mkdir(parents=True, exist_ok=True)
        for stale in shards_dir.glob(f"{TMP_PREFIX}*"):  # left by a crash: never half a shard
            shutil.rmtree(stale, ignore_errors=True)
        ratio = float(cfg.dataset.train_ratio)
        jobs = (replace(j, split=split_of(j.source_index, ratio)) for j in iter_jobs(cfg))
        selected: list[layout.SampleRecord] = []
        used: list[MapJob] = []
        reused, seen_grids = 0, set()
        bar = _bar(target, progress, f"build {ident}")
        for job, records, meta in _results(jobs, shards_dir, settings, workers):
            reused += int(bool(meta.get("reused")))
            grid = meta.get("grid_sha256")
            if grid in seen_grids:  # the same floor twice (e.g. a copied file): keep the first only
                log.warning("map %s/%s repeats an earlier floor (grid %s); skipped", job.source, job.map_id, grid)
                continue
            seen_grids.add(grid)
            take = records[: max(0, target - len(selected))]
            if take:
                used.append(job)
            selected.extend(take)
            bar.update(len(take))
            if len(selected) >= target:
                break
        bar.close()
        if not selected:
            raise ValueError(f"dataset {ident}: the source gave no samples (no floor plans, or no start cells)")
        if len(selected) < target:
            log.warning("dataset %s: the source ran out of maps at %d of %d samples", ident, len(selected), target)
        if require_splits:
            n = {s: sum(r.split == s for r in selected) for s in layout.SPLITS}
            m = {s: len(v) for s, v in layout.maps_by_split(selected).items()}
            fault = split_fault(n["train"], n["test"], m["train"], m["test"],
                                val_fraction_of(cfg))
            if fault:
                raise _split_error(ident, fault, cfg)
        _assemble(partial, shards_dir, used, selected, dest, config_text(cfg, ident))
        shutil.rmtree(partial, ignore_errors=True)
    report = _existing_report(dest, ident, time.perf_counter() - t0, built=True, reused=reused)
    log.info("dataset %s: %d samples (train %d, test %d) from %s maps in %.1f s (%.2f samples/s)",
             ident, report.samples, report.train, report.test, report.maps, report.seconds, report.samples_per_s)
    return report


def _assemble(partial: Path, shards_dir: Path, jobs: Sequence[MapJob], records: Sequence[layout.SampleRecord],
              dest: Path, config: str) -> None:
    """Link the selected samples into the final layout in a temp folder, then rename it into place."""
    by_map = {(j.source, j.map_id): j for j in jobs}
    staging = partial / "assembled"
    shutil.rmtree(staging, ignore_errors=True)
    for split in layout.SPLITS:
        for sub in (layout.OBS_DIR, layout.GT_DIR):
            (staging / split / sub).mkdir(parents=True, exist_ok=True)
    for r in records:
        shard = shards_dir / shard_name(by_map[(r.source, r.map_id)])
        for sub in (layout.OBS_DIR, layout.GT_DIR):
            src = shard / r.split / sub / r.name
            dst = staging / r.split / sub / r.name
            try:
                os.link(src, dst)
            except OSError:
                shutil.copy2(src, dst)
    layout.write_manifest(staging / layout.MANIFEST, records)
    (staging / layout.CONFIG).write_text(config)
    dest.parent.mkdir(parents=True, exist_ok=True)
    os.rename(staging, dest)


def _existing_report(dest: Path, ident: str, seconds: float, built: bool = False, reused: int = 0) -> BuildReport:
    if not (dest / layout.MANIFEST).is_file():  # a foreign dataset: no map information
        index = layout.scan_layout(dest)
        n = {s: len(index[s]) for s in layout.SPLITS}
        return BuildReport(dest, ident, sum(n.values()), n["train"], n["test"], {}, seconds, built, reused)
    records = layout.read_manifest(dest / layout.MANIFEST)
    maps = {s: len(m) for s, m in layout.maps_by_split(records).items()}
    n = {s: sum(r.split == s for r in records) for s in layout.SPLITS}
    return BuildReport(dest, ident, len(records), n["train"], n["test"], maps, seconds, built, reused)


def ensure_dataset(cfg: DictConfig, progress: bool = True, require_splits: bool = False) -> Path:
    """The folder of the dataset ``cfg`` describes, building it first when it is missing.

    This is what the train task calls, so a fresh checkout trains without a separate build step.
    """
    return build_dataset(cfg, progress=progress, require_splits=require_splits).path


def _bar(total: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not enabled, desc=desc, unit="sample", dynamic_ncols=True)

