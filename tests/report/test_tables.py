"""Every cell of every table from the known store, the missing-cell path, and broken-run skipping."""

from __future__ import annotations

import math

import pytest

from sensemap_bench.report import paper, query, schema
from sensemap_bench.report.tables import build_table, run_url
from tests.helpers.report_store import (
    EVALUATE,
    EXPERIMENT,
    EXPLORE,
    TRAIN,
    explore_extra,
    stats_value,
    train_metrics,
)

UI = "http://mlflow.example:5000"
PAPER_YAML = """
source: test paper
table4:
  unet/mix: {ssim: 0.5, lpips: null, fid: 200.0}
table5:
  sensemapnet: {params_m: 14.36, ssim: 0.78, lpips: 0.68, fid: 239.79}
table6:
  frontier: {time_s: 2335.56, coverage: 0.91, ra: null}
  sensemap: {time_s: 1248.68, coverage: 0.88, ra: 0.88}
"""


@pytest.fixture(scope="module")
def frame(store):
    return query.load_runs(store.uri, EXPERIMENT, "demo")


@pytest.fixture(scope="module")
def values(tmp_path_factory):
    path = tmp_path_factory.mktemp("paper") / "paper_values.yaml"
    path.write_text(PAPER_YAML)
    return paper.load(path)


@pytest.fixture(scope="module")
def tables(frame, values):
    return {spec.id: build_table(spec, frame, values, "demo", UI) for spec in schema.TABLES}


def expected_train(row: schema.Row) -> tuple[str, dict] | None:
    """(store key of the run that must fill the row, its metrics and weights)."""
    model, loss = row.filters["model"], row.filters.get("loss")
    if (model, loss) == ("sensemapnet", "mse"):
        return "evaluate", train_metrics(EVALUATE) | {"weights": EVALUATE[-1]}
    matches = [(f"{m}/{lo}", v) for (m, lo), v in TRAIN.items() if m == model and (loss is None or lo == loss)]
    if not matches:
        return None
    key, values = matches[0]
    return key, train_metrics(values) | {"weights": values[-1]}


def test_load_runs_only_the_study(frame, store):
    assert set(frame["tags.scale"]) == {"demo"}
    assert store.ids["paper_scale"] not in set(frame["run_id"])
    assert list(frame["start_time"]) == sorted(frame["start_time"], reverse=True)


@pytest.mark.parametrize("spec", [s for s in schema.TABLES if s.task == "train"], ids=lambda s: s.id)
def test_every_train_cell(spec, tables, store):
    t = tables[spec.id]
    assert [r.row.id for r in t.rows] == [r.id for r in spec.rows]
    for r in t.rows:
        expected = expected_train(r.row)
        if expected is None:
            assert r.run is None and all(c.ours is None for c in r.cells.values())
            continue
        key, exp = expected
        assert r.run.run_id == store.ids[key], r.row.id
        assert r.run.url == f"{UI}/#/experiments/{store.experiment_id}/runs/{store.ids[key]}"
        assert (r.run.dataset, r.run.scale, r.run.weights) == ("procedural", "demo", exp["weights"])
        for col in spec.columns:
            cell = r.cells[col.id]
            if col.metric in exp:
                assert cell.ours == pytest.approx(exp[col.metric] * col.scale, rel=1e-12), (r.row.id, col.id)
                assert cell.note == ""
            else:
                assert cell.ours is None and col.metric in cell.note
            assert cell.uncalibrated == (exp["weights"] == "random" and col.backbone), (r.row.id, col.id)


def test_every_explore_cell(tables, store):
    for tid in ("table6", "extra_exploration"):
        t = tables[tid]
        for r in t.rows:
            time_s, cov, ra, tc, _ = EXPLORE[r.row.id]
            got = {c: r.cells[c].ours for c in r.cells}
            want = {"time_s": time_s, "coverage": cov, "ra": ra, "time_compute_s": tc, "path_m": time_s / 10,
                    "predictions": None, "compute_s": None, "episodes": 2.0}
            logged = explore_extra(time_s)
            want.update({c.id: logged[c.metric] for c in t.spec.columns if c.metric in logged})
            assert {k: got[k] for k in got} == {k: want[k] for k in got}
            assert r.run.run_id == store.ids[r.row.id]
            assert not any(c.uncalibrated for c in r.cells.values())
        assert t.row("frontier").run.weights == "n/a" and t.row("frontier").run.weights_from == ""
        sensemap = t.row("sensemap").run
        assert (sensemap.weights, sensemap.weights_from) == ("imagenet", store.ids["sensemapnet/mix"])


def test_efficiency_table_per_explorer(tables, store):
    t = tables["extra_efficiency"]
    assert [r.row.id for r in t.rows] == ["frontier", "sensemap", "sensemap_large", "sensemap_safe"]
    for explorer in EXPLORE:
        cells = t.row(explorer).cells
        assert cells["path_per_m2"].ours == 0.4 and cells["turn_share"].ours == 0.2
        assert cells["ttc90_n"].ours == 1.0 and cells["coverage"].ours == EXPLORE[explorer][1]
    safe = t.row("sensemap_safe")
    assert safe.run is None and "explorer=sensemap_safe" in safe.command


def test_evaluate_run_replaces_its_training_numbers(tables, store):
    run = tables["table4"].row("sensemapnet/mse").run
    assert run.run_id == store.ids["evaluate"] and run.source_run_id == store.ids["sensemapnet/mse"]
    assert tables["table4"].cell("sensemapnet/mse", "ssim").ours == pytest.approx(EVALUATE[0])


def test_paper_values_beside_ours(tables):
    assert tables["table4"].cell("unet/mix", "ssim").paper == 0.5
    assert tables["table4"].cell("unet/mix", "lpips").paper is None
    assert tables["table4"].cell("unet/mix", "fid").paper == 200.0
    assert tables["table4"].cell("sensemapnet/mix", "ssim").paper is None
    assert tables["table5"].cell("sensemapnet", "fid").paper == 239.79
    assert tables["table5"].cell("sensemapnet", "params_m").ours == pytest.approx(14.36)
    assert tables["table6"].cell("sensemap", "time_s").paper == 1248.68
    assert tables["table6"].cell("frontier", "ra").paper is None
    assert all(c.paper is None for r in tables["extra_prediction"].rows for c in r.cells.values())


def test_missing_cell_lists_its_command(tables):
    row = tables["table4"].row("unet/mse")
    assert row.run is None
    assert row.command == "python -m sensemap_bench task=train experiment=demo model=unet loss=mse"
    assert [r.row.id for r in tables["table4"].missing] == ["unet/mse"]
    assert schema.TABLE5.row("lama_fourier").command == (
        "python -m sensemap_bench task=train experiment={study} model=lama_fourier")
    assert tables["table5"].missing == ()
    assert tables["table6"].missing == ()


def test_broken_and_partial_runs_are_skipped(tables, store):
    t = tables["table4"]
    assert t.row("sensemapnet/mix").run.run_id == store.ids["sensemapnet/mix"]
    assert t.cell("sensemapnet/mix", "ssim").ours == pytest.approx(0.72)
    skipped = {s.run_id: s for s in t.skipped}
    assert set(skipped) == {store.ids["running"], store.ids["partial"], store.ids["failed"]}
    assert skipped[store.ids["failed"]].status == "FAILED"
    assert skipped[store.ids["running"]].reason == "run status RUNNING"
    assert "partial run" in skipped[store.ids["partial"]].reason and schema.M_FID in skipped[
        store.ids["partial"]].reason
    assert "table4/sensemapnet/mix: skipped run" in skipped[store.ids["failed"]].message()


def test_non_finite_metric_is_missing(frame):
    row = frame.iloc[0].copy()
    row[f"metrics.{schema.M_SSIM}"] = math.nan
    assert query.missing_metrics(row, [schema.M_SSIM, "no/such"]) == [schema.M_SSIM, "no/such"]


def test_unknown_tag_matches_nothing(frame):
    assert query.candidates(frame, "train", {"no_such_tag": "x"}).empty
    assert query.candidates(frame.iloc[0:0], "train", {"model": "unet"}).empty


def test_empty_store_gives_all_missing(values, tmp_path):
    from sensemap_bench.report.build import ReportSettings, build_report

    empty = query.runs_frame([])
    for spec in schema.TABLES:
        t = build_table(spec, empty, values, "paper", UI)
        assert all(r.run is None and "experiment=paper" in r.command for r in t.rows)
    report, out = build_report(ReportSettings("sqlite:///unused.db", EXPERIMENT, "paper", tmp_path), frame=empty)
    assert report.warnings == [] and report.figures == []  # nothing to warn about: nothing ran
    assert len(report.commands) == 11 and (out / "report.html").is_file()
    assert report.commands[0] == ("python -m sensemap_bench task=stats experiment=paper",
                                  ["table1 (all rows)", "table2 (all rows)", "table3 (all rows)"])


def test_run_url_trims_slash():
    assert run_url("http://h:1/", "3", "abc") == "http://h:1/#/experiments/3/runs/abc"


def test_studies_found(store):
    frame = query.load_runs(store.uri, EXPERIMENT)
    found = query.studies(frame)
    assert found == sorted(found) and {"demo", "paper"} <= set(found)  # other tests may add studies
    frame.loc[frame.index[0], ["tags.scale", "tags.experiment"]] = ["custom", None]
    assert "custom" not in query.studies(frame)


def test_study_falls_back_to_the_preset_when_scale_is_custom():
    import pandas as pd

    frame = pd.DataFrame({"tags.scale": ["demo", "custom", None, "custom", "paper"],
                          "tags.experiment": ["x", "demo", "paper", None, "demo"]})
    assert list(query.study_column(frame)) == ["demo", "demo", "paper", "custom", "paper"]


def test_every_dataset_cell(store, tmp_path):
    from sensemap_bench.report.build import ReportSettings, stats_tables

    frame = query.load_runs(store.uri, EXPERIMENT, "demo")
    settings = ReportSettings(store.uri, EXPERIMENT, "demo", tmp_path)
    tables = stats_tables(frame, settings, tmp_path)
    assert [t.spec.id for t in tables] == ["table1", "table2", "table3"]
    for t in tables:
        for r in t.rows:
            assert r.run.run_id == store.ids["stats"] and r.command is None
            row, frame_px = r.row.id.rsplit("@", 1)
            for c in t.spec.columns:
                cell = r.cells[c.id]
                want = stats_value(r.row.filters["table"], row, c.metric, int(frame_px))
                assert cell.ours == want, (t.spec.id, r.row.id, c.id)
                assert cell.paper == (want / 2 if frame_px == "0" else None)
    assert [s.run_id for s in tables[0].skipped] == [store.ids["stats_failed"]]
    assert tables[0].row("obstacle@2").row.label == "Obstacle (+2-px frame)"


def test_dataset_tables_missing_give_the_stats_command(values, tmp_path):
    from sensemap_bench.report.tables import build_stats_tables

    for t in build_stats_tables(None, None, "paper", UI):
        assert all(r.run is None and r.command == "python -m sensemap_bench task=stats experiment=paper"
                   for r in t.rows)


def test_exploration_notes_compare_with_the_frontier(tables):
    from sensemap_bench.report.tables import exploration_notes

    notes = exploration_notes(tables["table6"])
    # ours: 1200 vs 2000 s = -40.0%; paper: 1248.68 vs 2335.56 s = -46.5%
    assert notes[0] == ("SenseMap vs Frontier-base: exploration time -40.0% (paper -46.5%); "
                        "coverage 0.890 vs 0.930 (paper 0.880 vs 0.910).")
    assert notes[1].startswith("SenseMapLarge vs Frontier-base: exploration time -35.0% (paper —)")


def test_explorer_purpose_runs_stay_out_of_the_model_tables():
    import pandas as pd

    row = schema.train_row("sensemapnet", "mix", "SenseMapNet + hybrid")
    frame = pd.DataFrame([
        {"run_id": "longer", "tags.task": "train", "tags.model": "sensemapnet", "tags.loss": "mix",
         "tags.purpose": schema.PURPOSE_EXPLORER},
        {"run_id": "table", "tags.task": "train", "tags.model": "sensemapnet", "tags.loss": "mix",
         "tags.purpose": None},
    ])
    assert list(query.candidates(frame, "train", row.filters, row.exclude).run_id) == ["table"]


def test_a_run_shows_the_data_it_used_never_a_fallback_under_the_real_name():
    import pandas as pd

    from sensemap_bench.report.tables import dataset_label

    def run(**tags):
        return pd.Series({f"tags.{k}": v for k, v in tags.items()})

    assert dataset_label(run(dataset="kth", dataset_name="kth", dataset_fallback="false")) == "kth"
    fallback = run(dataset="kth_houseexpo", dataset_name="procedural", dataset_fallback="true",
                   dataset_id="procedural-0123abcd4567")
    assert dataset_label(fallback) == "procedural (fallback for kth_houseexpo)"
    # older runs: the name inside dataset_id, else the request marked unverified
    assert dataset_label(run(dataset="kth_houseexpo", dataset_id="procedural-0123abcd4567")) == \
        "procedural (fallback for kth_houseexpo)"
    assert dataset_label(run(dataset="kth_houseexpo")) == "kth_houseexpo (unverified)"
    assert dataset_label(run()) == "?"


def test_table6_notes_name_each_explorers_predictor_run_loss_and_input_size():
    import pandas as pd

    from sensemap_bench.report.tables import Cell, RowResult, TableResult, predictor_notes, run_ref

    frame = pd.DataFrame([
        {"run_id": "f1", "experiment_id": "1", "start_time": 1, "tags.explorer": "frontier"},
        {"run_id": "s1", "experiment_id": "1", "start_time": 2, "tags.explorer": "sensemap",
         "tags.predictor_run_id": "trainrun1", "tags.predictor_model": "sensemapnet", "tags.predictor_loss": "mix",
         "tags.predictor_input_px": "64"},
        {"run_id": "l1", "experiment_id": "1", "start_time": 3, "tags.explorer": "sensemap_large",
         "tags.predictor_checkpoint": "/ck/best.ckpt", "tags.predictor_model": "sensemapnet_large",
         "tags.predictor_loss": "mix", "tags.predictor_input_px": "640"},
    ])
    rows = tuple(RowResult(spec_row, run_ref(frame.iloc[i], UI), {"time_s": Cell(None, None)}, None)
                 for i, spec_row in enumerate(schema.TABLE6.rows))
    notes = predictor_notes(TableResult(schema.TABLE6, rows, ()), frame)
    assert notes == (
        "SenseMap: predictor from training run trainrun1 (model sensemapnet, loss mix, input 64 px).",
        "SenseMapLarge: predictor from checkpoint /ck/best.ckpt (model sensemapnet_large, loss mix, input 640 px).",
    )


def test_table2_and_3_say_how_many_crops_a_statistic_excluded():
    import pandas as pd

    from sensemap_bench.report.tables import stats_exclusions

    stats = pd.DataFrame([
        {"split": "all", "frame": f, "table": t, "row": r, "statistic": "mean", "ours": 1.0, "paper": 1.0,
         "excluded": n}
        for f in (0, 2) for t, r, n in (("table2_gt_pixels", "free", 0), ("table2_gt_pixels", "ratio_free_obstacle", 7),
                                        ("table3_coverage", "coverage", 1))
    ])
    assert stats_exclusions(stats, schema.TABLE2) == (
        "Ratio free/obstacle: 7 crop(s) excluded from every statistic (no ground-truth obstacle pixel).",
        "Ratio free/obstacle (+2-px frame): 7 crop(s) excluded from every statistic (no ground-truth obstacle pixel).",
    )
    assert stats_exclusions(stats, schema.TABLE3)[0].startswith("Coverage: 1 crop(s) excluded")
    assert stats_exclusions(stats.drop(columns="excluded"), schema.TABLE2) == ()
