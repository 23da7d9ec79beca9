"""The one place that says which MLflow tags and metric keys each report table reads.

Every table cell is (row tag filters, column metric key). The training, exploration and dataset tasks
own their key names; when they rename a key, this module is the only thing to change. Paper values are
looked up as ``paper_values.yaml[table.id][row.id][column.id]``.

Tags every tracked run has (``sensemap_bench/tracking/run.py``): ``task``, ``model``, ``loss``,
``dataset``, ``explorer``, ``experiment``, ``scale``, ``weights`` (where it applies), ``git_commit``,
``package_version``; children of a sweep carry ``mlflow.parentRunId``.
"""

from __future__ import annotations

from collections.abc import Mapping
from dataclasses import dataclass, field
from types import MappingProxyType

# ---- tags ------------------------------------------------------------------------------------------
TAG_TASK = "task"
TAG_SCALE = "scale"
TAG_DATASET = "dataset"
#: what the run really read (sensemap_bench/data/identity.py ``dataset_tags``): ``dataset`` is only the
#: requested choice, and a missing real source builds the procedural fallback instead
TAG_DATASET_ID = "dataset_id"
TAG_DATASET_NAME = "dataset_name"
TAG_DATASET_FALLBACK = "dataset_fallback"
TAG_WEIGHTS = "weights"
TAG_EXPERIMENT = "experiment"
TAG_RUN_NAME = "mlflow.runName"
#: ``weights`` tag values meaning the ImageNet backbones (LPIPS' AlexNet, FID's Inception, the hybrid
#: loss' VGG16) were seeded random networks: those numbers are not comparable with the paper's.
UNCALIBRATED_WEIGHTS = frozenset({"random"})

# ---- artifacts -------------------------------------------------------------------------------------
#: Coverage-vs-time curves of an explore run (tasks/explore.py): CSV, one line per time of the fixed
#: grid, columns ``time_s``, ``mean``, ``std``, then one column ``ep<i>`` per episode.
CURVE_ARTIFACT = "explore/curves.csv"
CURVE_TIME_COLUMN = "time_s"
CURVE_EPISODE_PREFIX = "ep"
#: Qualitative PNGs: (artifact folder, which file): the training callback's validation grids
#: (``images/val_epoch0004.png``: the last epoch is the one to show) and the explore task's final maps
#: (``explore/maps/000_<map>.png``: the first episode, the same map and start for every explorer).
TRAIN_IMAGES = ("images", "last")
EXPLORE_IMAGES = ("explore/maps", "first")
#: Dataset statistics (tasks/stats.py): long CSV, columns split, frame, table, row, statistic, ours, paper.
STATS_ARTIFACT = "stats/dataset_stats.csv"
#: A ``task=evaluate`` run names the training run it re-tested here (its images live there).
TAG_SOURCE_RUN = "source_run_id"
#: A ``task=explore`` run with a learned predictor names its training run here.
TAG_PREDICTOR_RUN = "predictor_run_id"
#: ... and one with the ground truth as its "model" (an upper bound, not the paper's SenseMap) says so.
TAG_PREDICTOR_ORACLE = "predictor_oracle"
#: ... a checkpoint file instead of a run; the predictor's loss and the input side it was trained at.
TAG_PREDICTOR_CHECKPOINT = "predictor_checkpoint"
TAG_PREDICTOR_LOSS = "predictor_loss"
TAG_PREDICTOR_INPUT_PX = "predictor_input_px"
#: a model trained outside the study's budget (``+tags.purpose=explorer``): the model tables leave it
#: out, their rows share one budget (the explore task takes the study's model by scale/loss/size)
TAG_PURPOSE = "purpose"
PURPOSE_EXPLORER = "explorer"


def frozen(d: Mapping[str, str] | None = None) -> Mapping[str, str]:
    """A read-only copy of ``d`` (empty by default), so specs stay immutable."""
    return MappingProxyType(dict(d or {}))


@dataclass(frozen=True)
class Column:
    """One metric column. ``scale`` multiplies the logged value (e.g. parameter count → millions)."""

    id: str
    label: str
    metric: str
    fmt: str = ".3f"  # a format spec, or "auto" (digits by magnitude, see cells.number)
    scale: float = 1.0
    better: str = "higher"  # "higher" | "lower" | "": printed as ↑ / ↓ / nothing in headers
    backbone: bool = False  # depends on an ImageNet network: uncalibrated when weights=random
    required: bool = True  # a run without it is partial and skipped
    paper: bool = True  # the paper publishes this column (False: our extension, no value to print beside)


@dataclass(frozen=True)
class Row:
    """One table row: the runs whose tags match ``filters`` (plus task and scale) are its candidates."""

    id: str
    label: str
    filters: Mapping[str, str] = field(default_factory=frozen)
    #: The command that would produce the row's run; ``{study}`` is the study (= experiment preset).
    command: str = ""
    #: Tags whose value rules a run out (e.g. an explore run with the ground-truth oracle predictor).
    exclude: Mapping[str, str] = field(default_factory=frozen)


@dataclass(frozen=True)
class TableSpec:
    """A report table: which runs fill it, its rows and columns, and its caption."""
    id: str
    title: str
    #: The ``task`` tag values whose runs fill the table (the newest usable one wins).
    tasks: tuple[str, ...]
    rows: tuple[Row, ...]
    columns: tuple[Column, ...]
    caption: str = ""
    #: Whether ``paper_values.yaml`` has a section for this table.
    has_paper: bool = True

    @property
    def task(self) -> str:
        """The task that produces the table's runs (used in commands and completeness checks)."""
        return self.tasks[0]

    def row(self, row_id: str) -> Row:
        """The row with id ``row_id``; KeyError naming the table if none."""
        for r in self.rows:
            if r.id == row_id:
                return r
        raise KeyError(f"table {self.id}: no row {row_id!r}")


# ---- metric keys logged by the tasks ---------------------------------------------------------------
# Training/evaluation (sensemap_bench/tasks/train.py): final test-split metrics.
M_SSIM = "test/ssim"
M_LPIPS = "test/lpips"
M_FID = "test/fid"
M_PARAMS = "params/total"
M_IOU_UNOBS = "test/iou_unobserved"
M_F1_UNOBS = "test/f1_unobserved"
M_IOU_ALL = "test/iou"
M_F1_ALL = "test/f1"
M_LATENCY = "test/latency_ms"
# Exploration (sensemap_bench/tasks/explore.py): means over the episodes of one explorer run.
M_TIME = "exploration_time_s_mean"
M_COVERAGE = "coverage_mean"
M_RA = "ra_mean"
M_TIME_COMPUTE = "time_with_compute_s_mean"
M_COMPUTE = "compute_s_mean"
M_PATH = "path_length_m_mean"
M_PREDICTIONS = "predictions_mean"
M_EPISODES = "episodes"
# time to coverage (explore/coverage_times.py: a mean over the episodes that reached the level, `_n` of them)
M_TTC80 = "time_to_rho80_s_mean"
M_TTC80_N = "time_to_rho80_s_n"
M_TTC90 = "time_to_rho90_s_mean"
M_TTC90_N = "time_to_rho90_s_n"
M_TTC90_COMPUTE = "time_to_rho90_compute_s_mean"
M_AUC = "coverage_auc_mean"
# efficiency figures (explore/efficiency.py)
M_PATH_PER_M2 = "path_per_covered_m2_mean"
M_REPLANS = "replans_per_min_mean"
M_TURN_SHARE = "turn_share_mean"
M_ABANDONED = "targets_abandoned_mean"

#: Training runs, and ``task=evaluate`` re-tests of them (same keys, tags copied from the source run;
#: e.g. a demo model re-tested with ImageNet backbones replaces its uncalibrated numbers).
TRAIN_TASKS = ("train", "evaluate")
TRAIN_CMD = "python -m sensemap_bench task=train experiment={study} model={model} loss={loss}"
EXPLORE_CMD = "python -m sensemap_bench task=explore experiment={study} explorer={explorer}"


def train_row(model: str, loss: str | None, label: str, row_id: str | None = None) -> Row:
    """A Table 4/5 row filled by the training run of ``model`` with ``loss`` (None: the model's own protocol,
    as LaMa)."""
    filters = {"model": model} if loss is None else {"model": model, "loss": loss}
    command = TRAIN_CMD.format(study="{study}", model=model, loss=loss)
    if loss is None:  # LaMa trains with its own protocol: no loss override
        command = command.replace(" loss=None", "")
    return Row(row_id or (model if loss is None else f"{model}/{loss}"), label, frozen(filters), command,
               exclude=frozen({TAG_PURPOSE: PURPOSE_EXPLORER}))


def explore_row(explorer: str, label: str) -> Row:
    """A Table 6 row filled by the exploration run of ``explorer`` (oracle-predictor runs excluded)."""
    return Row(explorer, label, frozen({"explorer": explorer}),
               EXPLORE_CMD.format(study="{study}", explorer=explorer),
               exclude=frozen({TAG_PREDICTOR_ORACLE: "True"}))


SSIM = Column("ssim", "SSIM", M_SSIM, ".3f", better="higher")
LPIPS = Column("lpips", "LPIPS", M_LPIPS, ".3f", better="lower", backbone=True)
FID = Column("fid", "FID", M_FID, ".2f", better="lower", backbone=True)
PARAMS = Column("params_m", "Params (M)", M_PARAMS, ".2f", scale=1e-6, better="lower")

#: Table 4's rows (the loss ablation), also the head of the extra prediction table.
TABLE4_ROWS = (
        train_row("unet", "mse", "UNet + MSE"),
        train_row("unet", "mix", "UNet + hybrid"),
        train_row("sensemapnet", "mse", "SenseMapNet + MSE"),
        train_row("sensemapnet", "mix", "SenseMapNet + hybrid"),
)

TABLE4 = TableSpec(
    id="table4",
    title="Table 4: loss ablation (MSE vs hybrid)",
    tasks=TRAIN_TASKS,
    rows=TABLE4_ROWS,
    columns=(SSIM, LPIPS, FID),
    caption="Test-split map quality; hybrid = Eq. 5 (w_mse·MSE + w_feat·VGG16 feature loss).",
)

TABLE5 = TableSpec(
    id="table5",
    title="Table 5: model comparison",
    tasks=TRAIN_TASKS,
    rows=(
        # LaMa trains with its own protocol whatever the loss tag says, so its row filters on model only.
        train_row("lama_fourier", None, "LaMa-Fourier"),
        train_row("unet", "mix", "UNet", row_id="unet"),
        train_row("sensemapnet_large", "mix", "SenseMapNetLarge", row_id="sensemapnet_large"),
        train_row("sensemapnet", "mix", "SenseMapNet", row_id="sensemapnet"),
    ),
    columns=(PARAMS, SSIM, LPIPS, FID),
    caption="UNet and SenseMap models with the hybrid loss; LaMa-Fourier with LaMa's own protocol.",
)

TABLE6 = TableSpec(
    id="table6",
    title="Table 6: exploration",
    tasks=("explore",),
    rows=(
        explore_row("frontier", "Frontier-base"),
        explore_row("sensemap", "SenseMap"),
        explore_row("sensemap_large", "SenseMapLarge"),
    ),
    columns=(
        Column("time_s", "Time (s)", M_TIME, ".1f", better="lower"),
        Column("coverage", "Coverage ρ", M_COVERAGE, ".3f", better="higher"),
        Column("ra", "RA", M_RA, ".3f", better="higher"),
        Column("ttc80_s", "t→ρ0.8 (s)", M_TTC80, ".1f", better="lower", required=False, paper=False),
        Column("ttc80_n", "n(ρ0.8)", M_TTC80_N, ".0f", better="", required=False, paper=False),
        Column("ttc90_s", "t→ρ0.9 (s)", M_TTC90, ".1f", better="lower", required=False, paper=False),
        Column("ttc90_n", "n(ρ0.9)", M_TTC90_N, ".0f", better="", required=False, paper=False),
        Column("ttc90_compute_s", "t→ρ0.9 incl. compute (s)", M_TTC90_COMPUTE, ".1f", better="lower", required=False, paper=False),
        Column("auc", "Coverage AUC", M_AUC, ".3f", better="higher", required=False, paper=False),
    ),
    caption="Means over episodes; time is simulated motion time (the paper's exploration time). "
    "t→ρ: first time coverage reaches ρ, a mean over the n episodes that reached it (explorers stop at "
    "different coverages, so mean times alone do not compare them); incl. compute adds the measured "
    "prediction, fusion and planning time on this CPU; AUC: mean coverage over the episode time limit.",
)

EXTRA_PREDICTION = TableSpec(
    id="extra_prediction",
    title="Extra: map-native scores and latency",
    tasks=TRAIN_TASKS,
    rows=(
        *TABLE4_ROWS,
        train_row("sensemapnet_large", "mix", "SenseMapNetLarge + hybrid"),
        train_row("lama_fourier", None, "LaMa-Fourier"),
    ),
    columns=(
        Column("iou_unobs", "IoU (unobserved)", M_IOU_UNOBS, ".3f"),
        Column("f1_unobs", "F1 (unobserved)", M_F1_UNOBS, ".3f"),
        Column("iou", "IoU (crop)", M_IOU_ALL, ".3f", required=False),
        Column("f1", "F1 (crop)", M_F1_ALL, ".3f", required=False),
        Column("latency_ms", "Latency (ms)", M_LATENCY, ".2f", better="lower", required=False),
    ),
    caption="Obstacle IoU/F1 after thresholding, on the unobserved pixels (what prediction is for) "
    "and on the whole crop; latency = one forward pass.",
    has_paper=False,
)

EXTRA_EXPLORATION = TableSpec(
    id="extra_exploration",
    title="Extra: compute-inclusive exploration time",
    tasks=("explore",),
    rows=TABLE6.rows,
    columns=(
        Column("time_s", "Sim. time (s)", M_TIME, ".1f", better="lower"),
        Column("time_compute_s", "Time incl. compute (s)", M_TIME_COMPUTE, ".1f", better="lower"),
        Column("compute_s", "Compute (s)", M_COMPUTE, ".1f", better="lower", required=False),
        Column("path_m", "Path (m)", M_PATH, ".1f", better="lower", required=False),
        Column("predictions", "Predictions", M_PREDICTIONS, ".1f", better="", required=False),
        Column("episodes", "Episodes", M_EPISODES, ".0f", better="", required=False),
    ),
    caption="Simulated time plus measured prediction and planning time (onboard compute is the "
    "paper's point).",
    has_paper=False,
)

EXTRA_EFFICIENCY = TableSpec(
    id="extra_efficiency",
    title="Extra: exploration efficiency",
    tasks=("explore",),
    rows=(*TABLE6.rows, explore_row("sensemap_safe", "SenseMap-safe")),
    columns=(
        Column("path_per_m2", "Path per covered m² (m)", M_PATH_PER_M2, ".3f", better="lower"),
        Column("replans", "Re-plans / min", M_REPLANS, ".1f", better="lower"),
        Column("turn_share", "Share of time turning", M_TURN_SHARE, ".3f", better="lower"),
        Column("abandoned", "Targets abandoned", M_ABANDONED, ".1f", better="lower"),
        Column("ttc90_s", "t→ρ0.9 (s)", M_TTC90, ".1f", better="lower", required=False),
        Column("ttc90_n", "n(ρ0.9)", M_TTC90_N, ".0f", better="", required=False),
        Column("coverage", "Coverage ρ", M_COVERAGE, ".3f", better="higher"),
    ),
    caption="Per-episode means. An 8 m swath needs 0.125 m of path per m²; turning is in-place rotation "
    "before heading changes; abandoned = waypoints given up before reaching them. SenseMap-safe falls "
    "back on the classic frontier rules when the fused map has no frontier left.",
    has_paper=False,
)

# ---- Tables 1-3: dataset statistics, read from the stats run's CSV artifact ----------------------
# (its flat metrics ``frame<f>/<row>_<stat>`` name Table 1's and Table 2's free/obstacle rows alike,
# so the long CSV is the unambiguous source). Row id ``<csv row>@<frame>``; the paper column comes from
# the same CSV (the stats task reads the ``dataset:`` key of paper_values.yaml).
STATS_CMD = "python -m sensemap_bench task=stats experiment={study}"
STATS_SPLIT = "all"
STATS_FRAMES = (0, 2)
STATISTICS = ("mean", "max", "min", "std", "var")
#: Rows whose per-crop value can be undefined, and why (the CSV's ``excluded`` column counts those crops).
STATS_EXCLUDABLE = MappingProxyType({
    "ratio_free_obstacle": "no ground-truth obstacle pixel",
    "coverage": "no ground-truth free pixel",
})


def stats_table(table_id: str, csv_table: str, title: str, rows: tuple[tuple[str, str], ...], fmt: str,
                caption: str) -> TableSpec:
    """A dataset-statistics table: each of ``rows`` once per obstacle frame, one column per statistic in
    format ``fmt``."""
    out = []
    for frame in STATS_FRAMES:
        suffix = "" if frame == 0 else f" (+{frame}-px frame)"
        out += [Row(f"{row}@{frame}", f"{label}{suffix}", frozen({"table": csv_table, "frame": str(frame)}),
                    STATS_CMD) for row, label in rows]
    cols = tuple(Column(stat, stat.capitalize(), stat, fmt, better="", required=False) for stat in STATISTICS)
    return TableSpec(table_id, title, ("stats",), tuple(out), cols, caption)


TABLE1 = stats_table("table1", "table1_obs_pixels", "Table 1: pixels per observation channel",
                     (("free", "Free"), ("unknown", "Uncertain"), ("obstacle", "Obstacle")), "auto",
                     "Pixels per sample of each one-hot observation channel.")
TABLE2 = stats_table("table2", "table2_gt_pixels", "Table 2: ground-truth free / obstacle pixels",
                     (("free", "Free"), ("obstacle", "Obstacle"), ("ratio_free_obstacle", "Ratio free/obstacle")),
                     "auto", "Ground-truth pixels per sample and their ratio.")
TABLE3 = stats_table("table3", "table3_coverage", "Table 3: coverage", (("coverage", "Coverage"),), "auto",
                     "Observed free pixels / ground-truth free pixels, per sample.")
STATS_TABLES = (TABLE1, TABLE2, TABLE3)

TABLES: tuple[TableSpec, ...] = (TABLE4, TABLE5, TABLE6, EXTRA_PREDICTION, EXTRA_EXPLORATION, EXTRA_EFFICIENCY)

#: Figure 7 is drawn from the explore runs of these rows (one curve per explorer).
FIGURE7_TABLE = TABLE6


def table(table_id: str) -> TableSpec:
    """The report table with id ``table_id``; KeyError listing the known ids if none."""
    for t in TABLES:
        if t.id == table_id:
            return t
    raise KeyError(f"no report table {table_id!r}; known: {', '.join(t.id for t in TABLES)}")


#: Metrics every FINISHED run of a task must have to count as complete; a run without one is partial
#: and skipped in *every* table, so one row never shows different runs in different tables.
COMPLETE_METRICS: Mapping[str, tuple[str, ...]] = MappingProxyType({
    "train": (M_SSIM, M_LPIPS, M_FID),
    "evaluate": (M_SSIM, M_LPIPS, M_FID),
    "explore": (M_TIME, M_COVERAGE, M_RA),
})


def required_metrics(spec: TableSpec) -> tuple[str, ...]:
    """The task's completeness metrics plus the table's required columns, in order, no repeats."""
    keys = COMPLETE_METRICS.get(spec.task, ()) + tuple(c.metric for c in spec.columns if c.required)
    return tuple(dict.fromkeys(keys))
