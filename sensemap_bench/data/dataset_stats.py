"""Dataset statistics, the paper's Tables 1–3, for any dataset in the layout.

* Table 1: pixels per observation channel (free, unknown, obstacle) per sample.
* Table 2: ground-truth free and obstacle pixels per sample, and their ratio free/obstacle.
* Table 3: coverage per sample = observed free pixels / ground-truth free pixels.

Each is summarised over samples by mean, max, min, std and var (population, ddof = 0). The paper's
values (``reports/paper_values.yaml``, key ``dataset``) are shown beside ours, also as shares of the
crop area so that a 128×128 dataset can be compared with the paper's 640×640 one.

The ``frame`` variants count a dataset as if a ``w``-pixel obstacle frame were drawn around every
observation (exactly what the builder's ``frame_px`` option writes); since drawing it is idempotent,
both the frameless and the framed statistics come from one frameless dataset.
"""

from __future__ import annotations

import math
import multiprocessing as mp
from collections.abc import Mapping, Sequence
from concurrent.futures import ProcessPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import yaml

from sensemap_bench.config import PACKAGE_DIR
from sensemap_bench.data import layout
from sensemap_bench.workers import portable_errors

COUNT_COLUMNS = ("obs_free", "obs_unknown", "obs_obstacle", "gt_free", "gt_obstacle")
STATISTICS = ("mean", "max", "min", "std", "var")
# (table, row, paper key, how to get the per-sample values from the counts frame)
ROWS: tuple[tuple[str, str, str], ...] = (
    ("table1_obs_pixels", "free", "obs_free"),
    ("table1_obs_pixels", "unknown", "obs_unknown"),
    ("table1_obs_pixels", "obstacle", "obs_obstacle"),
    ("table2_gt_pixels", "free", "gt_free"),
    ("table2_gt_pixels", "obstacle", "gt_obstacle"),
    ("table2_gt_pixels", "ratio_free_obstacle", "ratio"),
    ("table3_coverage", "coverage", "coverage"),
)
#: Why a crop has no value for a derived row (Table 2's ratio, Table 3's coverage): it is excluded
#: from that row's statistics, and the tables say how many were.
EXCLUDED_BECAUSE = {
    "ratio": "no ground-truth obstacle pixel (free/obstacle undefined)",
    "coverage": "no ground-truth free pixel (coverage undefined)",
}
TITLES = {
    "table1_obs_pixels": "Table 1: pixels per observation channel",
    "table2_gt_pixels": "Table 2: ground-truth free / obstacle pixels",
    "table3_coverage": "Table 3: coverage (observed free / ground-truth free)",
}


# --------------------------------------------------------------------------------------------------
# Kernels
# --------------------------------------------------------------------------------------------------


def count_pair(obs_img: np.ndarray, gt_img: np.ndarray, frames: Sequence[int] = (0,)) -> np.ndarray:
    """Counts (len(frames) × 5: obs free, unknown, obstacle, gt free, gt obstacle) for one pair.

    ``frame = w > 0`` counts the observation with a ``w``-pixel obstacle border drawn over it.
    """
    h, w = gt_img.shape
    gt_obst = int(np.count_nonzero(gt_img))
    gt_counts = (h * w - gt_obst, gt_obst)
    out = np.empty((len(frames), 5), dtype=np.int64)
    for i, f in enumerate(frames):
        inner = obs_img[f : h - f, f : w - f] if f > 0 else obs_img
        hot = np.count_nonzero(inner.reshape(-1, 3), axis=0)  # one-hot: per-channel counts
        border = h * w - inner.shape[0] * inner.shape[1]
        out[i] = (hot[0], hot[1], hot[2] + border, *gt_counts)
    return out


def excluded_count(values: np.ndarray) -> int:
    """Crops without a finite value (``summarize`` leaves them out; the tables report this count)."""
    return int(np.count_nonzero(~np.isfinite(np.asarray(values, dtype=np.float64))))


def summarize(values: np.ndarray) -> dict[str, float]:
    """mean/max/min/std/var over the finite values (see ``excluded_count`` for the others)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    if v.size == 0:
        return {s: float("nan") for s in STATISTICS}
    return {"mean": float(v.mean()), "max": float(v.max()), "min": float(v.min()),
            "std": float(v.std()), "var": float(v.var())}


def per_sample_values(counts: pd.DataFrame) -> pd.DataFrame:
    """Add the derived per-sample columns ``ratio`` (gt free/obstacle) and ``coverage``."""
    out = counts.copy()
    with np.errstate(divide="ignore", invalid="ignore"):
        out["ratio"] = out["gt_free"] / out["gt_obstacle"].where(out["gt_obstacle"] > 0)
        out["coverage"] = out["obs_free"] / out["gt_free"].where(out["gt_free"] > 0)
    return out


# --------------------------------------------------------------------------------------------------
# Reading a dataset
# --------------------------------------------------------------------------------------------------


@portable_errors
def _count_chunk(args: tuple[str, list[tuple[str, str]], tuple[int, ...]]) -> list[np.ndarray]:
    root, items, frames = args
    out = []
    for split, name in items:
        obs = layout.read_obs(layout.obs_path(Path(root), split, name))
        gt = layout.read_gt(layout.gt_path(Path(root), split, name), obs.shape[:2])
        out.append(count_pair(obs, gt, frames))
    return out


def collect_counts(
    root: str | Path, frames: Sequence[int] = (0,), workers: int = 2, progress: bool = True,
    verify: bool = False,
) -> pd.DataFrame:
    """One row per (sample, frame): split, name, frame, the five counts and the crop area."""
    root = Path(root)
    index = layout.load_index(root, verify=verify)
    items = [(s, n) for s in layout.SPLITS for n in index[s]]
    frames = tuple(int(f) for f in frames)
    chunk = max(1, min(256, math.ceil(len(items) / max(1, workers) / 8)))
    jobs = [(str(root), items[i : i + chunk], frames) for i in range(0, len(items), chunk)]
    results: list[np.ndarray] = []
    bar = _bar(len(items), progress, "stats")
    if workers > 1 and len(jobs) > 1:
        # forkserver, not fork: the stats task calls this with MLflow's threads (and a test worker's
        # torch/OpenVINO pools) alive, and a forked child inherits whatever locks they held; the
        # workers only read PNGs, so starting them clean costs ~1 s of imports
        with ProcessPoolExecutor(max_workers=workers, mp_context=mp.get_context("forkserver")) as pool:
            for part in pool.map(_count_chunk, jobs):
                results.extend(part)
                bar.update(len(part))
    else:
        for job in jobs:
            part = _count_chunk(job)
            results.extend(part)
            bar.update(len(part))
    bar.close()
    first = layout.read_gt(layout.gt_path(root, *items[0]))
    area = int(first.shape[0] * first.shape[1])
    counts = np.stack(results) if results else np.zeros((0, len(frames), 5), np.int64)
    rows = []
    for fi, f in enumerate(frames):
        df = pd.DataFrame(counts[:, fi, :], columns=list(COUNT_COLUMNS))
        df.insert(0, "frame", f)
        df.insert(0, "name", [n for _, n in items])
        df.insert(0, "split", [s for s, _ in items])
        rows.append(df)
    out = pd.concat(rows, ignore_index=True)
    out["area"] = area
    return out


def _bar(total: int, enabled: bool, desc: str):
    from tqdm.auto import tqdm

    return tqdm(total=total, disable=not enabled, desc=desc, unit="sample")


# --------------------------------------------------------------------------------------------------
# Tables
# --------------------------------------------------------------------------------------------------


def paper_values() -> dict[str, Any]:
    """The ``dataset`` key of ``paper_values.yaml`` (checkout's ``reports/`` or the packaged copy)."""
    for path in (PACKAGE_DIR.parent / "reports" / "paper_values.yaml", PACKAGE_DIR / "paper_values.yaml"):
        if path.is_file():
            data = yaml.safe_load(path.read_text()) or {}
            if "dataset" in data:
                return data["dataset"]
    raise FileNotFoundError("no 'dataset' key in reports/paper_values.yaml")


@dataclass(frozen=True)
class StatsResult:
    """Long table: one row per (split, frame, table, row, statistic) with ours and the paper's value."""

    table: pd.DataFrame
    counts: pd.DataFrame
    area: int
    n_samples: dict[str, int]


def compute_tables(counts: pd.DataFrame, paper: Mapping[str, Any] | None = None) -> StatsResult:
    """Summaries over all samples ('all') and per split, for each frame variant, beside the paper."""
    values = per_sample_values(counts)
    area = int(values["area"].iloc[0])
    paper_area = float(paper.get("crop_size", 640)) ** 2 if paper else float("nan")
    records = []
    for frame, by_frame in values.groupby("frame", sort=True):
        groups = [("all", by_frame)] + [(s, g) for s, g in by_frame.groupby("split", sort=False)]
        for split, g in groups:
            for table, row, column in ROWS:
                ours = summarize(g[column].to_numpy())
                excluded = excluded_count(g[column].to_numpy())
                ref = (paper or {}).get(table, {}).get(row, {}) if paper else {}
                pixels = table != "table3_coverage" and row != "ratio_free_obstacle"
                for stat in STATISTICS:
                    o, p = ours[stat], float(ref.get(stat, float("nan")))
                    scale_o = area if pixels else 1.0
                    scale_p = paper_area if pixels else 1.0
                    power = 2 if stat == "var" else 1
                    records.append({
                        "split": split, "frame": int(frame), "table": table, "row": row, "statistic": stat,
                        "ours": o, "paper": p,
                        # Pixel counts as a share of the crop, so different crop sizes compare.
                        "ours_share": o / scale_o**power, "paper_share": p / scale_p**power,
                        "excluded": excluded,
                    })
    n = {"all": int((values["frame"] == values["frame"].iloc[0]).sum())}
    first = values[values["frame"] == values["frame"].iloc[0]]
    n.update({s: int((first["split"] == s).sum()) for s in layout.SPLITS})
    return StatsResult(pd.DataFrame.from_records(records), counts, area, n)


def _fmt(v: float) -> str:
    if not np.isfinite(v):
        return "–"
    if abs(v) >= 1000:
        return f"{v:,.0f}"
    if abs(v) >= 10:
        return f"{v:.2f}"
    return f"{v:.3f}"


def markdown(result: StatsResult, title: str, paper: Mapping[str, Any] | None = None) -> str:
    """The three tables per frame variant: each cell ``ours (paper)``; pixel rows also as crop shares."""
    side = round(math.sqrt(result.area))
    n = result.n_samples
    lines = [f"# {title}", "",
             (f"Samples: {n['all']} (train {n['train']}, test {n['test']}); "
              f"crop {side}×{side} = {result.area:,} px.")]
    if paper:
        size = paper.get("crop_size", "?")
        lines += [(f"Paper: {paper.get('samples', {}).get('total', '?')} samples at {size}×{size} "
                   f"({paper.get('reference', '')}). Cells read `ours (paper)`; 'share' columns divide pixel "
                   "counts by the crop area (var by its square) so different crop sizes compare."), ""]
    t = result.table[result.table["split"] == "all"]
    for frame in sorted(t["frame"].unique()):
        label = "as stored" if frame == 0 else f"with a {frame}-pixel obstacle frame drawn around each observation"
        lines += [f"## Statistics {label}", ""]
        for table, heading in TITLES.items():
            sub = t[(t["frame"] == frame) & (t["table"] == table)]
            lines += [f"### {heading}", "",
                      "| Category | Mean | Max | Min | Std | Var | Mean share | Paper mean share |",
                      "|---|---|---|---|---|---|---|---|"]
            for row in dict.fromkeys(sub["row"]):
                r = sub[sub["row"] == row].set_index("statistic")
                cells = [f"{_fmt(r.loc[s, 'ours'])} ({_fmt(r.loc[s, 'paper'])})" for s in STATISTICS]
                lines.append(f"| {row} | " + " | ".join(cells)
                             + f" | {_fmt(r.loc['mean', 'ours_share'])} | {_fmt(r.loc['mean', 'paper_share'])} |")
            lines.append("")
            lines += [f"{note}.\n" for note in exclusion_notes(sub)]
    return "\n".join(lines)


def exclusion_notes(rows: pd.DataFrame) -> list[str]:
    """"<row>: N of M crops excluded (why)" for each row of a table (long format) that left crops out."""
    out = []
    for table, row, column in ROWS:
        sel = rows[(rows["table"] == table) & (rows["row"] == row)]
        if sel.empty or "excluded" not in sel or column not in EXCLUDED_BECAUSE:
            continue
        n = int(sel["excluded"].iloc[0])
        out.append(f"{row}: {n:,} crop(s) excluded from every statistic ({EXCLUDED_BECAUSE[column]})")
    return out


def headline(result: StatsResult) -> dict[str, float]:
    """Flat metrics for MLflow: ``<frame>/<table row>_<statistic>`` plus shares of the crop."""
    out: dict[str, float] = {}
    t = result.table[result.table["split"] == "all"]
    for rec in t.itertuples():
        key = f"frame{rec.frame}/{rec.row}_{rec.statistic}"
        if np.isfinite(rec.ours):
            out[key] = float(rec.ours)
        if rec.statistic == "mean" and rec.table != "table3_coverage" and rec.row != "ratio_free_obstacle":
            out[f"frame{rec.frame}/{rec.row}_share"] = float(rec.ours_share)
        if rec.statistic == "mean" and rec.row in ("ratio_free_obstacle", "coverage"):
            out[f"frame{rec.frame}/{rec.row}_excluded"] = float(rec.excluded)
    out.update({f"samples_{k}": float(v) for k, v in result.n_samples.items()})
    return out


# --------------------------------------------------------------------------------------------------
# Contact sheet
# --------------------------------------------------------------------------------------------------


def pick_samples(index: Mapping[str, Sequence[str]], n: int) -> list[tuple[str, str]]:
    """``n`` samples spread evenly over both splits (deterministic)."""
    items = [(s, name) for s in layout.SPLITS for name in index[s]]
    if not items:
        return []
    idx = np.unique(np.linspace(0, len(items) - 1, num=min(n, len(items))).round().astype(int))
    return [items[i] for i in idx]


def contact_sheet(root: str | Path, out_path: str | Path, n: int = 8, frame: int = 0) -> Path:
    """A PNG of ``n`` obs/gt pairs side by side (obs as a viewer shows it: blue free, green unknown,
    red obstacle; gt with obstacles black), titled by name and coverage."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    root, out_path = Path(root), Path(out_path)
    picks = pick_samples(layout.scan_layout(root), n)
    cols = 4  # two pairs per row
    rows = max(1, math.ceil(len(picks) / 2))
    fig, axes = plt.subplots(rows, cols, figsize=(cols * 2.6, rows * 2.9), squeeze=False)
    for ax in axes.ravel():
        ax.axis("off")
    for k, (split, name) in enumerate(picks):
        obs = layout.read_obs(layout.obs_path(root, split, name))
        obs = layout.add_frame(obs, frame) if frame else obs
        gt = layout.read_gt(layout.gt_path(root, split, name))
        free_gt = np.count_nonzero(gt == 0)
        cov = np.count_nonzero(obs[..., 0]) / free_gt if free_gt else float("nan")
        a_obs, a_gt = axes[k // 2, (k % 2) * 2], axes[k // 2, (k % 2) * 2 + 1]
        a_obs.imshow(obs[..., ::-1], interpolation="nearest")
        a_obs.set_title(f"{split}/{Path(name).stem}"[:34], fontsize=6)
        a_gt.imshow(255 - gt, cmap="gray", vmin=0, vmax=255, interpolation="nearest")
        a_gt.set_title(f"gt, coverage {cov:.2f}", fontsize=6)
    fig.tight_layout()
    out_path.parent.mkdir(parents=True, exist_ok=True)
    fig.savefig(out_path, dpi=130)
    plt.close(fig)
    return out_path
