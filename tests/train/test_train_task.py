"""End to end through the app: the 4-run sweep, resume after SIGKILL, evaluate, and a failing job.

Each test runs ``python -m sensemap_bench`` in a subprocess against a temporary project root
(``SENSEMAP_ROOT``), an sqlite store in it, a tiny 32-px dataset and the small model variants
(``small_conf``: a copy of ``conf/`` passed as the primary config path).
"""

from __future__ import annotations

import itertools
import signal
import subprocess
import time
from pathlib import Path

import mlflow
import pytest
import torch
from mlflow.tracking import MlflowClient

from tests.helpers.app import REPO, app_env, run_app, start_app
from tests.helpers.data import make_tiny_dataset
from tests.helpers.models import base_overrides, small_conf

pytestmark = pytest.mark.slow

TEST_METRICS = (
    "test/ssim", "test/lpips", "test/fid", "test/iou", "test/f1", "test/iou_unobserved",
    "test/f1_unobserved", "test/mse", "test/latency_ms", "params/total",
)  # fmt: skip
EPOCH_METRICS = ("train/loss", "val/loss", "val/ssim", "val/iou_unobserved", "lr")


@pytest.fixture(scope="module")
def root(tmp_path_factory) -> Path:
    """One project root and sqlite store for the module (MLflow's schema setup is paid once);
    each test writes into an experiment of its own."""
    return tmp_path_factory.mktemp("project")


@pytest.fixture(scope="module")
def conf(root) -> Path:
    return small_conf(root / "conf")


def env_of(root: Path) -> dict[str, str]:
    """The app's environment here: its own torch hub cache, one thread (tiny models: more threads only
    contend on two shared cores)."""
    return app_env(root, TORCH_HOME=str(root / "torch_home"), OMP_NUM_THREADS="1")


def train(root: Path, args: list[str]) -> subprocess.CompletedProcess:
    return run_app(args, env_of(root), REPO, timeout=600)


def uri_of(root: Path) -> str:
    return f"sqlite:///{root}/mlflow.db"


def runs_of(root: Path, experiment: str, task: str = "train"):
    client = MlflowClient(uri_of(root))
    exp = client.get_experiment_by_name(experiment)
    return client, client.search_runs([exp.experiment_id], filter_string=f"tags.task = '{task}'")


def artifact_paths(client, run_id: str, path: str | None = None) -> list[str]:
    out = []
    for a in client.list_artifacts(run_id, path):
        out.extend(artifact_paths(client, run_id, a.path) if a.is_dir else [a.path])
    return out


def check(proc: subprocess.CompletedProcess) -> None:
    assert proc.returncode == 0, (
        f"app failed ({proc.returncode}):\n{proc.stdout[-3000:]}\n{proc.stderr[-6000:]}"
    )


def test_sweep_of_two_models_and_two_losses_gives_four_finished_children(root, conf, tmp_path):
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=10, n_test=3)
    exp = "sweep"
    args = [
        "-cp",
        str(conf),
        "-m",
        "model=unet,sensemapnet",
        "loss=mse,mix",
        *base_overrides(root, dataset, 2, exp),
    ]
    proc = train(root, args)
    check(proc)
    # no noise a user cannot act on (issue 17): dependency deprecations and Lightning's cloud-logger tip
    output = proc.stdout + proc.stderr
    assert "deprecated" not in output and "💡 Tip" not in output, output[-3000:]

    mlflow.set_tracking_uri(uri_of(root))
    try:
        runs = mlflow.search_runs(experiment_names=[exp], output_format="pandas")
    finally:
        mlflow.set_tracking_uri(None)
    parents = runs[runs["tags.sensemap.role"] == "sweep"]
    assert len(parents) == 1 and parents.iloc[0]["status"] == "FINISHED"
    children = runs[runs["tags.mlflow.parentRunId"] == parents.iloc[0]["run_id"]]
    assert len(children) == 4
    assert set(children["status"]) == {"FINISHED"}
    combos = set(zip(children["tags.model"], children["tags.loss"]))
    assert combos == set(itertools.product(("unet", "sensemapnet"), ("mse", "mix")))
    # named by what they are (the UI's Run Name column), the job number last
    jobs = itertools.product(("unet", "sensemapnet"), ("mse", "mix"))  # Hydra's job order
    assert set(children["tags.mlflow.runName"]) == {f"train {m}+{lo} #{i}" for i, (m, lo) in enumerate(jobs)}
    assert set(children["tags.weights"]) == {"random"}
    for metric in TEST_METRICS:
        assert children[f"metrics.{metric}"].notna().all(), metric
    assert children["metrics.test/ssim"].between(-1, 1).all()
    assert (children["metrics.test/lpips"] >= 0).all() and (children["metrics.test/fid"] >= 0).all()

    client = MlflowClient(uri_of(root))
    for run_id in children["run_id"]:
        (used,) = client.get_run(run_id).inputs.dataset_inputs  # the UI's Dataset column
        assert used.dataset.name == "ds" and used.tags[0].value == "training"
        for metric in EPOCH_METRICS:
            steps = sorted(m.step for m in client.get_metric_history(run_id, metric))
            assert steps == [0, 1], (metric, steps)
        lrs = [m.value for m in sorted(client.get_metric_history(run_id, "lr"), key=lambda m: m.step)]
        assert lrs == pytest.approx([1e-3, 1e-4])
        files = artifact_paths(client, run_id)
        for name in (
            "checkpoints/best.ckpt",
            "checkpoints/last.ckpt",
            "metrics/test.json",
            "config/config.yaml",
        ):
            assert name in files, (name, files)
        assert any(f.startswith("images/") and f.endswith(".png") for f in files)
        test_json = client.download_artifacts(run_id, "metrics/test.json", str(tmp_path / run_id))
        import json

        data = json.loads(Path(test_json).read_text())
        assert data["test/ssim"] == pytest.approx(
            children.set_index("run_id").loc[run_id, "metrics.test/ssim"]
        )
        # the published checkpoint holds the weights only (resuming uses the local full file)
        best = client.download_artifacts(run_id, "checkpoints/best.ckpt", str(tmp_path / run_id / "ck"))
        slim = torch.load(best, map_location="cpu", weights_only=False)
        assert slim["weights_only"] is True and "optimizer_states" not in slim and slim["state_dict"]
        # it describes itself: the model config, the side it trained at and its loss
        row = children.set_index("run_id").loc[run_id]
        hp = slim["hyper_parameters"]
        assert hp["input_px"] == 32 and hp["loss"] == row["tags.loss"]
        assert hp["model_cfg"]["name"] == row["tags.model"]
        assert (row["tags.input_px"], row["tags.dataset_id"], row["tags.dataset_fallback"]) == ("32", "ds", "false")
    # a finished fit keeps best/last only: the *.prev.ckpt fallbacks are for unfinished fits
    folders = list((root / "outputs" / "checkpoints").iterdir())
    assert len(folders) == 4
    for folder in folders:
        assert sorted(p.name for p in folder.iterdir()) == ["best.ckpt", "last.ckpt"], folder


def last_epoch(path: Path) -> int | None:
    try:
        return int(torch.load(path, map_location="cpu", weights_only=False)["epoch"])
    except Exception:  # noqa: BLE001 - not written yet
        return None


def test_sigkilled_training_resumes_into_the_same_run_and_evaluates(root, conf, tmp_path):
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=16, n_test=3)
    epochs, exp = 6, "resume"
    args = [
        "-cp", str(conf), "model=unet", "loss=mse", *base_overrides(root, dataset, epochs, exp),
        "datamodule.batch_size=2", "evaluation.test.fid=false", "callbacks.tracking.grid_every=4",
    ]  # fmt: skip
    app = start_app(args, env_of(root), REPO, tmp_path / "train1.log")
    proc = app.proc
    try:
        deadline = time.monotonic() + 240
        ckpts = root / "outputs" / "checkpoints"
        killed_after = None
        seen_keys = {p.name for p in ckpts.glob("*")}
        while time.monotonic() < deadline and proc.poll() is None:
            found = [p for p in ckpts.glob("*/last.ckpt") if p.parent.name not in seen_keys]
            epoch = last_epoch(found[0]) if found else None
            if epoch is not None and epoch >= 1:
                app.signal(signal.SIGKILL)
                killed_after = epoch
                break
            time.sleep(0.02)
        proc.wait(timeout=60)
    finally:
        if proc.poll() is None:
            app.signal(signal.SIGKILL)
    assert killed_after is not None, f"training never reached epoch 1 / ended early:\n{app.output()[-4000:]}"
    assert killed_after < epochs - 1, "kill came too late to test a resume"

    client, runs = runs_of(root, exp)
    assert len(runs) == 1 and runs[0].info.status == "RUNNING", "SIGKILL leaves the run open"
    run_id = runs[0].info.run_id

    check(train(root, args))
    client, runs = runs_of(root, exp)
    assert [r.info.run_id for r in runs] == [run_id], "the rerun continued the same MLflow run"
    run = runs[0]
    assert run.info.status == "FINISHED"
    resumed_from = int(run.data.tags["resumed_from_epoch"])
    assert resumed_from >= killed_after
    steps = sorted(m.step for m in client.get_metric_history(run_id, "train/loss"))
    assert steps == list(range(epochs)), "each epoch trained exactly once across the two processes"
    lr = {m.step: m.value for m in client.get_metric_history(run_id, "lr")}
    assert lr[epochs - 1] == pytest.approx(1e-4) and lr[0] == pytest.approx(1e-3)
    assert "test/ssim" in run.data.metrics

    # task=evaluate on the finished run: a new run linked to it, same metrics definition.
    proc = train(root, ["-cp", str(conf), "task=evaluate", f"run_id={run_id}", f"tracking.uri={uri_of(root)}",
                          f"tracking.experiment={exp}", "++pretrained=false", "evaluation.test.fid=false",
                          "evaluation.test.latency_reps=2"])  # fmt: skip
    check(proc)
    client, evals = runs_of(root, exp, task="evaluate")
    assert len(evals) == 1 and evals[0].info.status == "FINISHED"
    ev = evals[0]
    assert ev.data.tags["source_run_id"] == run_id and ev.data.tags["model"] == "unet"
    assert ev.data.tags["dataset_id"] == run.data.tags["dataset_id"] == "ds"
    assert ev.data.metrics["test/ssim"] == pytest.approx(run.data.metrics["test/ssim"], abs=1e-6)
    assert ev.data.metrics["test/iou_unobserved"] == pytest.approx(
        run.data.metrics["test/iou_unobserved"], abs=1e-9
    )
    assert client.get_run(run_id).data.tags["sensemap.last_evaluation"] == ev.info.run_id


def test_a_raising_training_job_ends_failed_with_its_traceback(root, conf, tmp_path):
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=8, n_test=2)
    # depth 6 needs inputs divisible by 64: the first training step raises inside fit.
    overrides = base_overrides(root, dataset, 1, "failing")
    proc = train(root, ["-cp", str(conf), "model=unet", "model.depth=6", *overrides])
    assert proc.returncode != 0
    assert "multiples of 64" in proc.stderr
    client, runs = runs_of(root, "failing")
    assert len(runs) == 1 and runs[0].info.status == "FAILED"
    assert "error/traceback.txt" in artifact_paths(client, runs[0].info.run_id)


def test_pretrained_run_loads_backbones_from_the_hub_cache_and_is_tagged_imagenet(root, conf, tmp_path):
    from sensemap_bench.metrics import backbones

    # A seeded random AlexNet saved under torchvision's file name: the real loading path, offline.
    cache = root / "torch_home" / "hub" / "checkpoints"
    cache.mkdir(parents=True, exist_ok=True)
    state = {f"features.{k}": v for k, v in backbones.alexnet_features(False, seed=1).state_dict().items()}
    torch.save(state, cache / backbones.WEIGHT_FILES[backbones.ALEXNET])
    dataset = make_tiny_dataset(tmp_path / "ds", n_train=8, n_test=2)
    overrides = [o for o in base_overrides(root, dataset, 1, "imagenet") if o != "++pretrained=false"]
    proc = train(root, ["-cp", str(conf), "model=unet", "loss=mse", "pretrained=true", "evaluation.test.fid=false",
                          *overrides])  # fmt: skip
    check(proc)
    _, runs = runs_of(root, "imagenet")
    assert len(runs) == 1 and runs[0].info.status == "FINISHED"
    assert runs[0].data.tags["weights"] == "imagenet"
    assert runs[0].data.metrics["test/lpips"] >= 0
