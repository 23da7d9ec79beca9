"""``task=explore`` through the Hydra app on a tiny procedural setting (two workers, oracle predictor)."""

from __future__ import annotations

import csv

import numpy as np
import pytest
from mlflow.tracking import MlflowClient

from sensemap_bench.app import run_task

TINY = ["task=explore", "task.maps=1", "task.starts=2", "task.workers=2", "task.pngs=1", "task.progress=false",
        "task.episode.max_time_s=600", "dataset.source.n_plans=8", "+dataset.source.kinds=[apartment]", "world.lidar.range_px=48",
        "world.lidar.beams=240"]


def run(compose, tmp_path, monkeypatch, *extra):
    monkeypatch.setenv("SENSEMAP_ROOT", str(tmp_path))
    uri = f"sqlite:///{tmp_path}/mlflow.db"
    cfg = compose(*TINY, f"tracking.uri={uri}", f"tracking.artifact_root={tmp_path}/art", *extra)
    summary = run_task(cfg)
    client = MlflowClient(tracking_uri=uri)
    exp = client.get_experiment_by_name(cfg.tracking.experiment)
    run_ = client.search_runs([exp.experiment_id], order_by=["attributes.start_time DESC"], max_results=1)[0]
    return summary, client, run_


@pytest.mark.slow
def test_explore_task_logs_rows_curves_pngs_and_oracle_beats_frontier(compose, tmp_path, monkeypatch):
    base, client, run_f = run(compose, tmp_path, monkeypatch, "explorer=frontier")
    assert run_f.info.status == "FINISHED" and run_f.data.tags["explorer"] == "frontier"
    for key in ("exploration_time_s_mean", "coverage_mean", "ra_mean", "time_with_compute_s_mean", "episodes"):
        assert key in run_f.data.metrics
    assert run_f.data.metrics["episodes"] == 2
    # every episode finished by exploring (counted per explorer, printed beside Table 6)
    assert run_f.data.metrics["episodes_hit_limit"] == 0 and "episodes_time_limit" in run_f.data.metrics
    assert run_f.data.tags["rho_map"] == "observation" and run_f.data.tags["ra_map"].startswith("observation")
    local = client.download_artifacts(run_f.info.run_id, "explore", str(tmp_path / "dl"))
    with open(f"{local}/episodes.csv") as fh:
        rows = list(csv.DictReader(fh))
    assert len(rows) == 2 and {r["explorer"] for r in rows} == {"frontier"}
    with open(f"{local}/curves.csv") as fh:
        curves = list(csv.DictReader(fh))
    assert list(curves[0])[:4] == ["time_s", "mean", "std", "ep0"]
    cov = np.array([float(r["mean"]) for r in curves])
    assert (np.diff(cov) >= 0).all() and cov[-1] == pytest.approx(base["coverage_mean"], abs=1e-6)
    pngs = sorted(p.name for p in (tmp_path / "dl" / "explore" / "maps").iterdir())
    assert len(pngs) == 1 and pngs[0].startswith("000_")

    oracle, _, run_s = run(compose, tmp_path, monkeypatch, "explorer=sensemap", "predictor.oracle=true")
    assert run_s.data.tags["explorer"] == "sensemap"
    assert run_s.data.tags["rho_map"] == "observation" and run_s.data.tags["ra_map"].startswith("reconstruction")
    assert run_s.data.tags["explorer_observed_override"] == "True" and run_s.data.tags["explorer_distance"] == "path"
    # the same maps and starts; the perfect predictor explores sooner and reconstructs the free space
    assert oracle["exploration_time_s_mean"] < base["exploration_time_s_mean"]
    assert oracle["ra_mean"] >= 0.99 and oracle["predictions_mean"] > 0


def test_which_model_predicts_is_a_top_level_key_that_a_sweep_over_explorers_can_set(compose):
    # Hydra composes a multirun's first config with the default explorer (frontier, no predictor node):
    # `-m explorer=frontier,sensemap predictor.oracle=true` must compose there and reach each SenseMap job
    assert "predictor" not in compose("task=explore", "predictor.oracle=true").explorer
    for explorer in ("sensemap", "sensemap_safe", "sensemap_large"):
        cfg = compose("task=explore", f"explorer={explorer}", "predictor.oracle=true", "predictor.run_id=abc")
        assert (cfg.explorer.predictor.oracle, cfg.explorer.predictor.run_id) == (True, "abc")
    # one run may still set the explorer's own key
    cfg = compose("task=explore", "explorer=sensemap", "explorer.predictor.checkpoint=/m.ckpt")
    assert cfg.explorer.predictor.checkpoint == "/m.ckpt" and cfg.explorer.predictor.oracle is False


def test_predictor_lookup_takes_the_newest_run_of_this_scale_loss_and_input_size(store, tmp_path):
    from omegaconf import OmegaConf

    from sensemap_bench.explore.predictor_choice import resolve_predictor_source

    uri = store.uri  # a copy of a migrated sqlite: no schema set-up per test
    client = MlflowClient(uri)
    exp = client.create_experiment("e", artifact_location=str(tmp_path / "art"))

    def train_run(status="FINISHED", **tags):
        tags = {"task": "train", "model": "sensemapnet", "scale": "demo", "loss": "mix", "input_px": "64", **tags}
        run = client.create_run(exp, tags=tags)
        client.set_terminated(run.info.run_id, status)
        return run.info.run_id

    cfg = OmegaConf.create({"predictor": {"model_name": "sensemapnet", "scale": None, "loss": "mix"}})
    fits = train_run()
    explorer_model = train_run(purpose="explorer")  # no longer preferred: simply the newest that fits
    train_run(loss="mse")
    train_run(input_px="128")
    train_run(status="FAILED")
    choice = resolve_predictor_source(cfg, uri, scale="demo", input_px=64)
    assert choice.source == {"run_id": explorer_model} and explorer_model != fits
    assert choice.tags == {"predictor_run_id": explorer_model, "predictor_model": "sensemapnet",
                           "predictor_scale": "demo", "predictor_loss": "mix", "predictor_input_px": "64"}
    cfg.predictor.loss = "mse"
    assert resolve_predictor_source(cfg, uri, scale="demo", input_px=64).tags["predictor_loss"] == "mse"


def test_predictor_lookup_refuses_a_run_of_another_scale_or_size_naming_it(store, tmp_path):
    from omegaconf import OmegaConf

    from sensemap_bench.explore.predictor_choice import resolve_predictor_source

    uri = store.uri  # a copy of a migrated sqlite: no schema set-up per test
    client = MlflowClient(uri)
    exp = client.create_experiment("e", artifact_location=str(tmp_path / "art"))
    demo = client.create_run(exp, tags={"task": "train", "model": "sensemapnet", "scale": "demo", "loss": "mix"})
    client.log_param(demo.info.run_id, "dataset.loader.resize", "64")  # an older run: no input_px tag
    client.set_terminated(demo.info.run_id, "FINISHED")
    rid = demo.info.run_id
    cfg = OmegaConf.create({"predictor": {"model_name": "sensemapnet", "scale": None, "loss": "mix"}})
    with pytest.raises(ValueError, match=rf"no finished train run of model 'sensemapnet' fits this explore run "
                                         rf"\(scale paper, loss mix, input_px 640\); newest found: run {rid} "
                                         rf"\(model sensemapnet, scale demo, loss mix, input_px 64\): scale demo, "
                                         rf"expected paper; input_px 64, expected 640"):
        resolve_predictor_source(cfg, uri, scale="paper", input_px=640)
    # the same run named explicitly is checked just the same: a 64-px demo model is never resized into it
    cfg.predictor.run_id = rid
    with pytest.raises(ValueError, match=rf"run_id={rid}: run {rid} .* does not fit this explore run: "
                                         r"scale demo, expected paper; input_px 64, expected 640"):
        resolve_predictor_source(cfg, uri, scale="paper", input_px=640)
    assert resolve_predictor_source(cfg, uri, scale="demo", input_px=64).source == {"run_id": rid}
    cfg.predictor.run_id = None
    cfg.predictor.model_name = "sensemapnet_large"
    with pytest.raises(ValueError, match="no finished train run of model 'sensemapnet_large'"):
        resolve_predictor_source(cfg, uri, scale="demo", input_px=64)
