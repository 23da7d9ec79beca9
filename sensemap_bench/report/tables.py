"""Tables as data: for each schema row the selected run, our value and the paper's per column.

Kept free of formatting so the Markdown, HTML, LaTeX and CSV renderers show the same numbers and
the tests can assert cells directly.
"""

from __future__ import annotations

import math
from collections.abc import Mapping
from dataclasses import dataclass

import pandas as pd

from sensemap_bench.report import schema
from sensemap_bench.report.paper import PaperValues
from sensemap_bench.report.query import Skip, missing_metrics, select_run

DEFAULT_UI_BASE = "http://127.0.0.1:5000"
PAPER_NOT_REPORTED = "not reported"


def run_url(ui_base: str, experiment_id: str, run_id: str) -> str:
    """The MLflow UI page of a run."""
    return f"{ui_base.rstrip('/')}/#/experiments/{experiment_id}/runs/{run_id}"


@dataclass(frozen=True)
class RunRef:
    """The run behind a table row: its ids, link, and the dataset, scale and weights it used."""
    run_id: str
    experiment_id: str
    url: str
    name: str
    dataset: str
    scale: str
    weights: str
    start_time: int
    scale_tag: str = ""  # the raw ``scale`` tag (``scale`` is the run's study, see query.study_column)
    source_run_id: str = ""  # evaluate runs: the training run they re-tested
    weights_from: str = ""  # explore runs: the predictor's training run the weights tag came from

    @property
    def short_id(self) -> str:
        """The first 8 characters of the run id, for tables."""
        return self.run_id[:8]

    @property
    def uncalibrated(self) -> bool:
        """Whether the run used random backbones, so its perceptual metrics are not comparable with the
        paper."""
        return self.weights in schema.UNCALIBRATED_WEIGHTS


@dataclass(frozen=True)
class Cell:
    """One table cell: our value beside the paper's, with why either is empty."""
    ours: float | None
    paper: float | None
    uncalibrated: bool = False
    note: str = ""  # why ``ours`` is empty although the row has a run (e.g. the optional key is absent)
    paper_note: str = ""  # why ``paper`` is empty: "not reported" (the paper prints "–")
    paper_mark: str = ""  # the mark of a footnote on the paper's value (e.g. a conflict between tables)


@dataclass(frozen=True)
class RowResult:
    """One filled row: its run (None if missing), its cells by column id, and the command that would make the
    run."""
    row: schema.Row
    run: RunRef | None
    cells: Mapping[str, Cell]
    command: str | None  # the command that would produce the row's run, when it has none


@dataclass(frozen=True)
class TableResult:
    """One filled table: its rows, the runs skipped while filling it, and derived notes."""
    spec: schema.TableSpec
    rows: tuple[RowResult, ...]
    skipped: tuple[Skip, ...]
    notes: tuple[str, ...] = ()  # derived statements printed under the table

    def row(self, row_id: str) -> RowResult:
        """The filled row with id ``row_id``; KeyError naming the table if none."""
        for r in self.rows:
            if r.row.id == row_id:
                return r
        raise KeyError(f"{self.spec.id}: no row {row_id!r}")

    def cell(self, row_id: str, column_id: str) -> Cell:
        """The cell at (``row_id``, ``column_id``)."""
        return self.row(row_id).cells[column_id]

    @property
    def missing(self) -> tuple[RowResult, ...]:
        """The rows that found no usable run."""
        return tuple(r for r in self.rows if r.run is None)


def tag(run: pd.Series, key: str, default: str = "") -> str:
    """Tag ``key`` of ``run`` as text; ``default`` when the run lacks it (pandas gives NaN)."""
    value = run.get(f"tags.{key}")
    return default if value is None or (isinstance(value, float) and math.isnan(value)) else str(value)


def predictor_weights(run: pd.Series, frame: pd.DataFrame | None) -> tuple[str, str]:
    """(weights tag, run id) of the training run an explore run's predictor came from, if known."""
    pred = tag(run, schema.TAG_PREDICTOR_RUN)
    col = f"tags.{schema.TAG_WEIGHTS}"
    if not pred or frame is None or frame.empty or col not in frame:
        return "", ""
    match = frame[frame["run_id"] == pred]
    if match.empty or pd.isna(match.iloc[0][col]):
        return "", ""
    return str(match.iloc[0][col]), pred


def dataset_label(run: pd.Series) -> str:
    """The data a run used: its resolved dataset name (``<name> (fallback for <requested>)`` when a
    missing source was replaced), else the name inside its ``dataset_id``; a run that recorded neither
    shows the requested choice marked unverified, never as if it were that dataset."""
    requested = tag(run, schema.TAG_DATASET)
    name = tag(run, schema.TAG_DATASET_NAME) or tag(run, schema.TAG_DATASET_ID).rpartition("-")[0]
    if not name:
        return f"{requested} (unverified)" if requested else "?"
    fallback = tag(run, schema.TAG_DATASET_FALLBACK)
    if fallback == "true" or (not fallback and requested and name != requested):
        return f"{name} (fallback for {requested or '?'})"
    return name


def run_ref(run: pd.Series, ui_base: str, frame: pd.DataFrame | None = None) -> RunRef:
    """The provenance of ``run`` with its UI link under ``ui_base``; ``frame`` (all runs) lets an exploration
    run inherit its predictor's weights tag."""
    weights, weights_from = tag(run, schema.TAG_WEIGHTS), ""
    if not weights:
        weights, weights_from = predictor_weights(run, frame)
    return RunRef(
        run_id=str(run["run_id"]),
        experiment_id=str(run["experiment_id"]),
        url=run_url(ui_base, str(run["experiment_id"]), str(run["run_id"])),
        name=tag(run, schema.TAG_RUN_NAME),
        dataset=dataset_label(run),
        scale=str(run["study"]) if "study" in run and pd.notna(run["study"]) else tag(run, schema.TAG_SCALE, "?"),
        scale_tag=tag(run, schema.TAG_SCALE),
        weights=weights or "n/a",
        start_time=int(run["start_time"]),
        source_run_id=tag(run, schema.TAG_SOURCE_RUN),
        weights_from=weights_from,
    )


def build_table(
    spec: schema.TableSpec,
    frame: pd.DataFrame,
    paper: PaperValues,
    study: str,
    ui_base: str = DEFAULT_UI_BASE,
) -> TableResult:
    """One table of the study: the latest FINISHED complete run per row, paper values beside."""
    rows, skipped = [], []
    marks = paper.marks() if spec.has_paper else {}
    for row in spec.rows:
        sel = select_run(frame, spec, row)
        skipped.extend(sel.skipped)
        ref = None if sel.run is None else run_ref(sel.run, ui_base, frame)
        cells = {}
        for col in spec.columns:
            paper_value = paper.value(spec.id, row.id, col.id) if spec.has_paper else None
            paper_note = PAPER_NOT_REPORTED if spec.has_paper and paper.not_reported(spec.id, row.id, col.id) else ""
            ours, note = None, ""
            if sel.run is not None:
                if missing_metrics(sel.run, [col.metric]):
                    note = f"no metric {col.metric} in the run"
                else:
                    ours = float(sel.run[f"metrics.{col.metric}"]) * col.scale
            cells[col.id] = Cell(ours, paper_value, bool(ref and ref.uncalibrated and col.backbone), note,
                                 paper_note, marks.get((spec.id, row.id, col.id), ""))
        command = None if ref is not None else row.command.format(study=study)
        rows.append(RowResult(row, ref, cells, command))
    notes = paper.table_footnotes(spec.id) if spec.has_paper else ()
    return TableResult(spec, tuple(rows), tuple(skipped), notes)


STATS_COLUMNS = ("split", "frame", "table", "row", "statistic", "ours", "paper")


def stats_cells(stats: pd.DataFrame, spec: schema.TableSpec, row: schema.Row) -> dict[str, Cell]:
    """One row of Tables 1-3 from the stats task's long CSV (split ``all``)."""
    csv_row, frame = row.id.rsplit("@", 1)
    sel = stats[(stats["split"].astype(str) == schema.STATS_SPLIT) & (stats["table"] == row.filters["table"])
                & (stats["row"] == csv_row) & (stats["frame"].astype(int) == int(frame))]
    by_stat = sel.drop_duplicates("statistic", keep="last").set_index("statistic")
    cells = {}
    for col in spec.columns:
        if col.metric not in by_stat.index:
            cells[col.id] = Cell(None, None, note=f"no {csv_row}/{col.metric} at frame {frame} in "
                                                  f"{schema.STATS_ARTIFACT}")
            continue
        ours, paper_value = (pd.to_numeric(by_stat.loc[col.metric, k], errors="coerce") for k in ("ours", "paper"))
        cells[col.id] = Cell(float(ours) if pd.notna(ours) else None,
                             float(paper_value) if pd.notna(paper_value) else None)
    return cells


def check_stats(stats: pd.DataFrame, where: str) -> pd.DataFrame:
    """``stats`` if it has every statistics column; else a one-line error naming ``where``."""
    missing = [c for c in STATS_COLUMNS if c not in stats.columns]
    if missing:
        raise ValueError(f"{where}: missing column(s) {', '.join(missing)}; expected {list(STATS_COLUMNS)}")
    return stats


def build_stats_tables(run: pd.Series | None, stats: pd.DataFrame | None, study: str, ui_base: str,
                       skipped: tuple[Skip, ...] = ()) -> list[TableResult]:
    """Tables 1-3 from one stats run and its CSV; ``run is None``: every row missing, with the command."""
    ref = None if run is None else run_ref(run, ui_base)
    out = []
    for spec in schema.STATS_TABLES:
        rows = []
        for row in spec.rows:
            if ref is None:
                cells = {c.id: Cell(None, None) for c in spec.columns}
            else:
                cells = stats_cells(stats, spec, row)
            rows.append(RowResult(row, ref, cells, None if ref else row.command.format(study=study)))
        notes = stats_exclusions(stats, spec) if ref is not None else ()
        out.append(TableResult(spec, tuple(rows), skipped if spec is schema.TABLE1 else (), notes))
    return out


def stats_exclusions(stats: pd.DataFrame, spec: schema.TableSpec) -> tuple[str, ...]:
    """"<row>: N crops excluded" for each row whose statistics left crops out (Table 2's ratio needs an
    obstacle, Table 3's coverage a free pixel), from the stats CSV's ``excluded`` column."""
    if "excluded" not in stats.columns:
        return ()
    out = []
    for row in spec.rows:
        csv_row, frame = row.id.rsplit("@", 1)
        sel = stats[(stats["split"].astype(str) == schema.STATS_SPLIT) & (stats["table"] == row.filters["table"])
                    & (stats["row"] == csv_row) & (stats["frame"].astype(int) == int(frame))]
        n = pd.to_numeric(sel["excluded"], errors="coerce").dropna()
        if csv_row in schema.STATS_EXCLUDABLE and not n.empty:
            out.append(f"{row.label}: {int(n.iloc[-1]):,} crop(s) excluded from every statistic "
                       f"({schema.STATS_EXCLUDABLE[csv_row]}).")
    return tuple(out)


def relative_change(new: float | None, base: float | None) -> float | None:
    """Percent change from ``base`` to ``new``; None if either is missing or ``base`` is 0."""
    return None if new is None or base is None or base == 0 else 100.0 * (new - base) / base


def pct(v: float | None) -> str:
    """A signed percentage with one decimal, or a dash."""
    return "—" if v is None else f"{v:+.1f}%"


def num(v: float | None) -> str:
    """A number with three decimals, or a dash."""
    return "—" if v is None else f"{v:.3f}"


def predictor_notes(t: TableResult, frame: pd.DataFrame) -> tuple[str, ...]:
    """"<explorer>: predictor run <id> (model, loss, input px)" for each explore row with a model."""
    out = []
    for r in t.rows:
        if r.run is None or frame is None or frame.empty:
            continue
        match = frame[frame["run_id"] == r.run.run_id]
        if match.empty:
            continue
        run = match.iloc[0]
        source = tag(run, schema.TAG_PREDICTOR_RUN) or tag(run, schema.TAG_PREDICTOR_CHECKPOINT)
        if not source:
            continue
        kind = "training run" if tag(run, schema.TAG_PREDICTOR_RUN) else "checkpoint"
        out.append(f"{r.row.label}: predictor from {kind} {source} (model {tag(run, 'predictor_model', '?')}, "
                   f"loss {tag(run, schema.TAG_PREDICTOR_LOSS, 'not recorded')}, input "
                   f"{tag(run, schema.TAG_PREDICTOR_INPUT_PX, '?')} px).")
    return tuple(out)


def exploration_notes(t: TableResult, base: str = "frontier") -> tuple[str, ...]:
    """"<explorer> vs <base>: time ±x% (paper ±y%), coverage a vs b" for each other explorer row."""
    if base not in {r.row.id for r in t.rows}:
        return ()
    ref = t.row(base)
    out = []
    for r in t.rows:
        if r.row.id == base:
            continue
        time_s, ref_time = r.cells["time_s"], ref.cells["time_s"]
        cov, ref_cov = r.cells["coverage"], ref.cells["coverage"]
        ours = relative_change(time_s.ours, ref_time.ours)
        theirs = relative_change(time_s.paper, ref_time.paper)
        if ours is None and theirs is None:
            continue
        out.append(f"{r.row.label} vs {ref.row.label}: exploration time {pct(ours)} (paper {pct(theirs)}); "
                   f"coverage {num(cov.ours)} vs {num(ref_cov.ours)} (paper {num(cov.paper)} vs {num(ref_cov.paper)}).")
    return tuple(out)


#: printed under Table 6: which map is M in each equation and which region each sum runs over
#: (sensemap_bench/explore/episode_metrics.py; paper Eq. 11-12, source lines 413-421)
METRIC_RULE = ("ρ (Eq. 11): M = the observation map (what the LiDAR saw) for every explorer, summed over the "
               "explorable region (ground-truth free cells connected to the start); predictions never count, "
               "as ρ is exploration coverage and the frontier explorer has no prediction. RA (Eq. 12): a "
               "precision, M = the explorer's final map (SenseMap: binarised M_PROB; frontier: its observed "
               "free cells, for which the paper reports none), summed over the whole map; ra_recall (final "
               "free over the explorable region) is logged beside it.")


def _run_field(frame: pd.DataFrame | None, run_id: str, column: str) -> object:
    if frame is None or frame.empty or column not in frame:
        return None
    match = frame[frame["run_id"] == run_id]
    if match.empty or pd.isna(match.iloc[0][column]):
        return None
    return match.iloc[0][column]


def exploration_rule_notes(t: TableResult, frame: pd.DataFrame | None) -> tuple[str, ...]:
    """Under Table 6: the Eq. 11/12 rule, M per explorer and its options (run tags), episodes that hit a
    limit."""
    maps, limits, options = [], [], []
    for r in t.rows:
        if r.run is None:
            continue
        rho = _run_field(frame, r.run.run_id, "tags.rho_map")
        ra = _run_field(frame, r.run.run_id, "tags.ra_map")
        if rho is not None or ra is not None:
            maps.append(f"{r.row.label}: ρ on {rho or '?'}, RA on {ra or '?'}")
        opts = {k: _run_field(frame, r.run.run_id, f"tags.explorer_{k}") for k in ("observed_override", "distance")}
        if any(v is not None for v in opts.values()):
            options.append(f"{r.row.label}: " + ", ".join(f"{k}={v}" for k, v in opts.items() if v is not None))
        hit = _run_field(frame, r.run.run_id, "metrics.episodes_hit_limit")
        n = _run_field(frame, r.run.run_id, "metrics." + schema.M_EPISODES)
        if hit is not None:
            of = f" of {float(n):.0f}" if n is not None else ""
            limits.append(f"{r.row.label} {float(hit):.0f}{of}")
    out = [METRIC_RULE]
    if maps:
        out.append("M per explorer: " + "; ".join(maps) + ".")
    if options:
        out.append("Explorer options (observed_override: seen cells reset to the LiDAR's reading, not in "
                   "Alg. 2; distance: Eq. 7's C.dis, path length or the paper's centroid distance): "
                   + "; ".join(options) + ".")
    out.append("Episodes that hit a limit (task.episode.max_time_s or max_steps) instead of finishing: "
               + (", ".join(limits) if limits else "not logged by these runs") + ".")
    return tuple(out)
