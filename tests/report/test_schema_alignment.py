"""The report's schema against what the other tasks actually log: a renamed key fails here first."""

from __future__ import annotations

from sensemap_bench.report import schema


def tiny_eval(lpips: bool, fid: bool) -> dict[str, float]:
    import torch
    from torch import nn

    from sensemap_bench.train.evaluation import EvalSettings, evaluate_predictor

    torch.manual_seed(0)
    model = nn.Conv2d(3, 1, 3, padding=1)
    x = torch.zeros(4, 3, 32, 32)
    x[:, 1] = 1.0
    y = (torch.rand(4, 1, 32, 32) > 0.5).float()
    return evaluate_predictor(model, [{"input": x, "target": y}],
                              EvalSettings(pretrained=False, lpips=lpips, fid=fid, latency_reps=1))


def test_training_keys_are_logged_by_the_evaluation():
    """Every train-table key but FID (its Inception pass costs half a minute on 2 cores; it is logged
    as ``test/fid`` by the same ``test/<MapMetrics key>`` rule, which the metric tests cover)."""
    keys = set(tiny_eval(lpips=True, fid=False))
    for spec in (schema.TABLE4, schema.TABLE5, schema.EXTRA_PREDICTION):
        for col in spec.columns:
            if col.metric != schema.M_FID:
                assert col.metric in keys, (spec.id, col.metric)
    assert schema.M_FID == "test/fid"


def test_exploration_keys_are_the_explore_summary():
    from sensemap_bench.explore.coverage_times import time_keys
    from sensemap_bench.explore.efficiency import EFFICIENCY_KEYS
    from sensemap_bench.explore.episode_metrics import SUMMARY_KEYS

    logged = {f"{k}_mean" for k in (*SUMMARY_KEYS, *time_keys(), "coverage_auc", *EFFICIENCY_KEYS)} | {"episodes"}
    logged |= {f"{k}_n" for k in time_keys()}
    for spec in (schema.TABLE6, schema.EXTRA_EXPLORATION, schema.EXTRA_EFFICIENCY):
        for col in spec.columns:
            assert col.metric in logged, (spec.id, col.metric)


def test_image_folders_and_tags_match_the_tasks():
    import inspect

    from sensemap_bench.tasks import evaluate, explore, stats
    from sensemap_bench.train.callbacks import GRID_DIR

    assert schema.TRAIN_IMAGES[0] == GRID_DIR
    explore_src = inspect.getsource(explore.run)
    assert 'log_artifacts(tmp, "explore")' in explore_src and '"curves.csv"' in explore_src
    assert schema.CURVE_ARTIFACT == "explore/curves.csv" and '/ "maps" /' in explore_src
    # the predictor tags the report reads are the ones the lookup returns and the task sets
    from omegaconf import OmegaConf

    oracle = explore.resolve_predictor_source(OmegaConf.create({"predictor": {"oracle": True}}), "unused://")
    assert oracle.tags == {schema.TAG_PREDICTOR_ORACLE: "True"} and "**pred_tags" in explore_src
    assert schema.TAG_PREDICTOR_RUN == "predictor_run_id"
    assert "source_run_id=run_id" in inspect.getsource(evaluate.run)
    stats_src = inspect.getsource(stats.run)
    assert '"dataset_stats.csv"' in stats_src and 'log_artifact(path, "stats")' in stats_src


def test_stats_csv_rows_are_the_schemas():
    from sensemap_bench.data.dataset_stats import ROWS, STATISTICS

    assert tuple(STATISTICS) == schema.STATISTICS
    logged = {(table, row) for table, row, _ in ROWS}
    for spec in schema.STATS_TABLES:
        for row in spec.rows:
            assert (row.filters["table"], row.id.rsplit("@", 1)[0]) in logged, row.id
