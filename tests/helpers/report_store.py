"""Helpers for the report tests: a real MLflow store (sqlite in a temp dir) with known runs.

What it holds (study ``demo`` unless said otherwise):

* train runs for every Table 4/5 row except ``unet/mse`` (the missing-cell path), with
  ``weights=random`` on the UNet and LaMa runs (uncalibrated LPIPS/FID) and ``imagenet`` elsewhere;
* ``sensemapnet/mix`` history: an old complete FINISHED run (the one to pick), then a newer FAILED
  run, a newer FINISHED run without ``FID`` (partial), and a newest RUNNING run: all three skipped;
* a ``paper``-scale sensemapnet/mix run with other numbers (must never leak into ``demo``);
* a newer ``task=evaluate`` re-test of ``sensemapnet/mse`` (its numbers win; images from the source);
* explore runs for the three explorers in the explore task's format (``explore/curves.csv`` wide,
  ``explore/maps/*.png``), the SenseMap ones naming their predictor run (weights from there);
* training PNG grids ``images/val_epoch*.png`` on the SenseMapNet runs;
* a newer SenseMap explore run with the oracle predictor (must be left out of the tables);
* a stats run with ``stats/dataset_stats.csv`` (values from ``stats_value``) and a newer FAILED one.
"""

from __future__ import annotations

import json
import os
import shutil
from dataclasses import asdict, dataclass, field
from pathlib import Path

import numpy as np

os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")

from sensemap_bench.report import schema

EXPERIMENT = "sensemap-bench"
T0 = 1_700_000_000_000  # ms; start times are T0 + k·1000 so "newest" is unambiguous

# (model, loss) -> (ssim, lpips, fid, params, iou_unobs, f1_unobs, latency or None, weights)
TRAIN = {
    ("unet", "mix"): (0.61, 0.41, 151.5, 43_570_000, 0.31, 0.47, 3.5, "random"),
    ("sensemapnet", "mse"): (0.66, 0.38, 120.25, 14_360_000, 0.35, 0.52, 2.25, "imagenet"),
    ("sensemapnet", "mix"): (0.72, 0.33, 99.75, 14_360_000, 0.41, 0.58, 2.5, "imagenet"),
    ("sensemapnet_large", "mix"): (0.74, 0.31, 95.5, 39_350_000, 0.43, 0.60, 4.75, "imagenet"),
    ("lama_fourier", "lama"): (0.58, 0.45, 170.0, 27_040_000, 0.29, 0.45, None, "random"),
}
# the evaluate re-test of sensemapnet/mse (ImageNet backbones)
EVALUATE = (0.67, 0.36, 110.5, 14_360_000, 0.36, 0.53, 2.0, "imagenet")
def explore_extra(t: float) -> dict[str, float]:
    """Time to coverage and efficiency metrics of an explore run (frontier-only runs have them all)."""
    return {schema.M_TTC80: 0.5 * t, schema.M_TTC80_N: 2.0, schema.M_TTC90: 0.8 * t, schema.M_TTC90_N: 1.0,
            schema.M_TTC90_COMPUTE: 0.9 * t, schema.M_AUC: 0.7, schema.M_PATH_PER_M2: 0.4,
            schema.M_REPLANS: 20.0, schema.M_TURN_SHARE: 0.2, schema.M_ABANDONED: 30.0}


# explorer -> (time, coverage, ra, time_compute, curve final coverage per episode)
EXPLORE = {
    "frontier": (2000.0, 0.93, 0.91, 2100.0, (0.90, 0.96)),
    "sensemap": (1200.0, 0.89, 0.87, 1500.0, (0.86, 0.92)),
    "sensemap_large": (1300.0, 0.90, 0.88, 1700.0, (0.88, 0.92)),
}
STATS_ROWS = (("table1_obs_pixels", "free"), ("table1_obs_pixels", "unknown"), ("table1_obs_pixels", "obstacle"),
              ("table2_gt_pixels", "free"), ("table2_gt_pixels", "obstacle"),
              ("table2_gt_pixels", "ratio_free_obstacle"), ("table3_coverage", "coverage"))


def stats_value(table: str, row: str, stat: str, frame: int, split: str = "all") -> float:
    """A distinct known number per cell of the stats CSV (the paper's = ours / 2, frame 0 only)."""
    i = STATS_ROWS.index((table, row))
    j = schema.STATISTICS.index(stat)
    return 1000.0 * (i + 1) + 10.0 * j + frame + (0.5 if split == "test" else 0.0)


def write_stats_csv(path: Path) -> Path:
    import pandas as pd

    recs = []
    for split in ("all", "test"):
        for frame in schema.STATS_FRAMES:
            for table, row in STATS_ROWS:
                for stat in schema.STATISTICS:
                    ours = stats_value(table, row, stat, frame, split)
                    recs.append({"split": split, "frame": frame, "table": table, "row": row, "statistic": stat,
                                 "ours": ours, "paper": ours / 2 if frame == 0 else float("nan"),
                                 "ours_share": 0.1, "paper_share": 0.1})
    path.parent.mkdir(parents=True, exist_ok=True)
    pd.DataFrame(recs).to_csv(path, index=False)
    return path


CURVE_TIMES = np.array([0.0, 500.0, 1000.0, 1500.0, 2000.0])


def curves(finals: tuple[float, ...]) -> np.ndarray:
    """E×T coverage on CURVE_TIMES: episode e rises linearly to finals[e] at t = 1000 + 500·e, then
    stays (as the explore task writes them: resampled and carried forward)."""
    ends = 1000.0 + 500.0 * np.arange(len(finals))
    return np.asarray(finals)[:, None] * np.minimum(CURVE_TIMES[None, :] / ends[:, None], 1.0)


def write_curves_csv(path: Path, values: np.ndarray) -> Path:
    """The explore task's layout: time_s, mean, std, ep0, ep1, ..."""
    import pandas as pd

    frame = pd.DataFrame({"time_s": CURVE_TIMES, "mean": values.mean(0), "std": values.std(0)})
    for i, row in enumerate(values):
        frame[f"ep{i}"] = row
    path.parent.mkdir(parents=True, exist_ok=True)
    frame.to_csv(path, index=False, float_format="%.6f")
    return path


@dataclass
class Store:
    uri: str
    root: Path
    experiment_id: str
    ids: dict[str, str] = field(default_factory=dict)


def make_run(client, exp_id: str, start: int, tags: dict, metrics: dict, status: str,
             artifacts: dict[str, Path] | None = None) -> str:
    from mlflow.entities import Metric, RunTag

    run = client.create_run(exp_id, start_time=start, tags={"mlflow.runName": "-".join(
        str(tags.get(k)) for k in ("task", "model", "loss", "explorer") if tags.get(k))})
    rid = run.info.run_id
    client.log_batch(rid, metrics=[Metric(k, float(v), start, 0) for k, v in metrics.items()],
                     tags=[RunTag(k, str(v)) for k, v in tags.items()])
    for artifact_path, local in (artifacts or {}).items():
        client.log_artifact(rid, str(local), artifact_path)
    if status != "RUNNING":
        client.set_terminated(rid, status=status, end_time=start + 500)
    return rid


def train_metrics(values) -> dict:
    ssim, lpips, fid, params, iou_u, f1_u, latency, _ = values
    out = {schema.M_SSIM: ssim, schema.M_LPIPS: lpips, schema.M_FID: fid, schema.M_PARAMS: params,
           schema.M_IOU_UNOBS: iou_u, schema.M_F1_UNOBS: f1_u, schema.M_IOU_ALL: iou_u + 0.1,
           schema.M_F1_ALL: f1_u + 0.1}
    if latency is not None:
        out[schema.M_LATENCY] = latency
    return out


def write_png(path: Path, seed: int) -> Path:
    import matplotlib.pyplot as plt

    rng = np.random.default_rng(seed)
    img = rng.random((24, 72, 3))
    plt.imsave(path, img)
    return path


def build_store(root: Path, template: Path | None = None) -> Store:
    """The store described above, under ``root``; ``template``: a migrated empty sqlite to start from
    (MLflow's schema set-up costs seconds)."""
    from mlflow.tracking import MlflowClient

    root.mkdir(parents=True, exist_ok=True)
    if template is not None:
        shutil.copyfile(template, root / "mlflow.db")
    uri = f"sqlite:///{root / 'mlflow.db'}"
    client = MlflowClient(tracking_uri=uri)
    exp_id = client.create_experiment(EXPERIMENT, artifact_location=(root / "mlartifacts").as_uri())
    store = Store(uri, root, exp_id)
    files = root / "files"
    files.mkdir()
    grids = {e: write_png(files / f"val_epoch{e:04d}.png", e) for e in (2, 10)}
    image_dir = schema.TRAIN_IMAGES[0]

    def base(task: str, scale: str = "demo", **extra) -> dict:
        return {"task": task, "scale": scale, "dataset": "procedural", "dataset_name": "procedural",
                "dataset_fallback": "false", "experiment": scale,
                "git_commit": "abc", "package_version": "0.1.0", **extra}

    def log_grids(rid: str) -> None:
        for path in grids.values():  # natural order: epoch 10 is the last, not epoch 2
            client.log_artifact(rid, str(path), image_dir)

    for k, ((model, loss), values) in enumerate(TRAIN.items(), start=1):
        tags = base("train", model=model, loss=loss, weights=values[-1])
        rid = make_run(client, exp_id, T0 + k * 1000, tags, train_metrics(values), "FINISHED")
        store.ids[f"{model}/{loss}"] = rid
        if model == "sensemapnet":
            log_grids(rid)
    # sensemapnet/mix history: newer runs that must all be skipped
    mix = base("train", model="sensemapnet", loss="mix", weights="imagenet")
    better = list(TRAIN[("sensemapnet", "mix")])
    better[0] = 0.99
    store.ids["failed"] = make_run(client, exp_id, T0 + 50_000, mix, train_metrics(better), "FAILED")
    partial = train_metrics(better)
    partial.pop(schema.M_FID)
    store.ids["partial"] = make_run(client, exp_id, T0 + 51_000, mix, partial, "FINISHED")
    store.ids["running"] = make_run(client, exp_id, T0 + 52_000, mix, {}, "RUNNING")
    store.ids["paper_scale"] = make_run(client, exp_id, T0 + 53_000, {**mix, "scale": "paper",
                                        "experiment": "paper"}, train_metrics(better), "FINISHED")
    # a re-test of sensemapnet/mse with ImageNet backbones: newer, so its numbers fill the row
    store.ids["evaluate"] = make_run(
        client, exp_id, T0 + 54_000,
        base("evaluate", model="sensemapnet", loss="mse", weights="imagenet",
             source_run_id=store.ids["sensemapnet/mse"]), train_metrics(EVALUATE), "FINISHED")
    for k, (explorer, (t, cov, ra, tc, finals)) in enumerate(EXPLORE.items(), start=60):
        folder = files / explorer
        write_curves_csv(folder / "explore" / "curves.csv", curves(finals))
        (folder / "explore" / "maps").mkdir(parents=True)
        for i in range(2):
            write_png(folder / "explore" / "maps" / f"{i:03d}_map{i}.png", k + i)
        metrics = {schema.M_TIME: t, schema.M_COVERAGE: cov, schema.M_RA: ra, schema.M_TIME_COMPUTE: tc,
                   schema.M_PATH: t / 10, schema.M_EPISODES: len(finals), **explore_extra(t)}
        extra = {} if explorer == "frontier" else {
            schema.TAG_PREDICTOR_RUN: store.ids["sensemapnet/mix" if explorer == "sensemap" else "sensemapnet_large/mix"]}
        metrics["episodes_hit_limit"] = float(explorer == "frontier")  # printed beside Table 6
        extra.update(rho_map="observation", ra_map="observation" if explorer == "frontier" else "reconstruction")
        if explorer != "frontier":
            extra.update(explorer_observed_override="True", explorer_distance="path")
        rid = make_run(client, exp_id, T0 + k * 1000, base("explore", explorer=explorer, **extra), metrics,
                       "FINISHED")
        client.log_artifacts(rid, str(folder / "explore"), "explore")
        store.ids[explorer] = rid
    # a newer SenseMap run with the ground-truth oracle predictor: an upper bound, never Table 6's SenseMap
    store.ids["oracle"] = make_run(client, exp_id, T0 + 70_000,
                                   base("explore", explorer="sensemap", predictor_oracle="True"),
                                   {schema.M_TIME: 10.0, schema.M_COVERAGE: 1.0, schema.M_RA: 1.0}, "FINISHED")
    stats_csv = write_stats_csv(files / "stats" / "dataset_stats.csv")
    rid = make_run(client, exp_id, T0 + 80_000, base("stats", dataset_id="procedural-abc123"), {"samples_all": 10},
                   "FINISHED")
    client.log_artifact(rid, str(stats_csv), "stats")
    store.ids["stats"] = rid
    store.ids["stats_failed"] = make_run(client, exp_id, T0 + 81_000, base("stats"), {}, "FAILED")
    return store


def shared_store(tmp_path_factory, template: Path | None = None) -> Store:
    """The store built once for every xdist worker (tests.helpers.shared); each worker gets its own
    copy of the database (the runs a test logs stay in its worker), the artifacts are shared."""
    from tests.helpers.shared import built_once

    def build(root: Path) -> None:
        (root / "store.json").write_text(json.dumps(asdict(build_store(root, template)), default=str))

    folder = built_once(tmp_path_factory, "report-store", build)
    fields = json.loads((folder / "store.json").read_text())
    own = tmp_path_factory.mktemp("report-store") / "mlflow.db"
    shutil.copyfile(folder / "mlflow.db", own)
    return Store(f"sqlite:///{own}", folder, fields["experiment_id"], fields["ids"])
