"""``task=evaluate run_id=<training run>``: test a trained run's best checkpoint again.

The evaluation is a run of its own (the app opens one for every job), linked both ways: it carries
``source_run_id`` and the source run's model/loss/dataset/scale tags, and the source run gets the tag
``sensemap.last_evaluation``. The training run's own ``test/*`` metrics are never overwritten, so an
evaluation with other settings (say ImageNet backbones, ``pretrained=true``, after a demo trained with
random ones) sits beside them rather than replacing them.

What is rebuilt from the source run: its resolved config (artifact ``config/config.yaml``: model,
dataset, seed) and its checkpoint (artifact ``checkpoints/best.ckpt``, else the local file in its
``checkpoint_dir`` tag; ``task.checkpoint=last`` for the last one). What comes from this command:
``pretrained`` (ImageNet or seeded random LPIPS/FID backbones; the run is tagged ``weights``
accordingly), ``evaluation.test.*`` (LPIPS/FID on or off, latency repetitions), the device, and
``predictor.*``: the model is evaluated (and its latency timed) in its deployed form, e.g.
``predictor.backend=onnxruntime predictor.precision=int8`` (tags ``predictor_backend/precision/threads``).
"""

from __future__ import annotations

import logging
import tempfile
from pathlib import Path

from omegaconf import DictConfig, OmegaConf

from sensemap_bench.tracking.inputs import log_dataset
from sensemap_bench.tracking.run import TrackedRun
from sensemap_bench.tracking.store import with_retry
from sensemap_bench.train import checkpoints as ck
from sensemap_bench.train.evaluation import EvalSettings, evaluate_predictor, log_results

log = logging.getLogger(__name__)

COPIED_TAGS = ("model", "loss", "dataset", "experiment", "scale", "protocol", "weights", "purpose")
CONFIG_ARTIFACT = "config/config.yaml"


class EvaluateError(RuntimeError):
    """The source run cannot be evaluated; the message names the run and what is missing."""


def source_config(client, run_id: str, workdir: Path) -> DictConfig:
    """The config that trained run ``run_id``, downloaded from its artifacts into ``workdir``."""
    try:
        path = with_retry(client.download_artifacts)(run_id, CONFIG_ARTIFACT, str(workdir))
    except Exception as exc:  # noqa: BLE001 - any store error: one line naming the run
        raise EvaluateError(f"run {run_id}: no artifact {CONFIG_ARTIFACT} ({exc})") from None
    return OmegaConf.load(path)


def source_checkpoint(client, run, which: str, workdir: Path) -> Path:
    """The run's ``<which>.ckpt``: its MLflow artifact, else the local file its tags name."""
    name = f"{which}.ckpt"
    try:
        return Path(
            with_retry(client.download_artifacts)(run.info.run_id, f"checkpoints/{name}", str(workdir))
        )
    except Exception as exc:  # noqa: BLE001 - not logged (killed run): try the local folder
        log.info(
            "run %s has no checkpoints/%s artifact (%s); trying its local folder", run.info.run_id, name, exc
        )
    folder = run.data.tags.get("checkpoint_dir")
    local = Path(folder) / name if folder else None
    if local is not None and local.is_file():
        return local
    raise EvaluateError(
        f"run {run.info.run_id}: no checkpoint artifact checkpoints/{name} and no local file "
        f"{local or '(no checkpoint_dir tag)'}"
    )


def model_state(ckpt_path: Path) -> dict:
    """The generator/model weights (``model.`` prefix stripped) of a training checkpoint."""
    state = ck.load_model_weights(ckpt_path)
    model = {k[len("model.") :]: v for k, v in state.items() if k.startswith("model.")}
    if not model:
        raise EvaluateError(f"{ckpt_path}: no 'model.*' weights in the checkpoint's state_dict")
    return model


def deployed_model(model, datamodule, cfg: DictConfig):
    """The model as ``cfg.predictor`` deploys it (backend, precision, threads; int8 calibrated on the
    source run's training crops), and the tags that say so."""
    from sensemap_bench.models.deploy import DeployedModel, DeploySettings, calibration_crops, deploy

    settings = DeploySettings.from_cfg(cfg.get("predictor"))
    datamodule.setup()
    size = datamodule.image_size
    runtime = deploy(model, size, settings,
                     lambda: calibration_crops(datamodule.root, settings.calibration_crops, (size, size)))
    tags = {"predictor_backend": runtime.backend, "predictor_precision": runtime.precision,
            "predictor_threads": runtime.threads}
    return DeployedModel(model, runtime), tags


def run(cfg: DictConfig, tracked: TrackedRun) -> dict[str, float]:
    """Evaluate the checkpoint of training run ``cfg.run_id`` on the test split; returns the test metrics
    logged to ``tracked``."""
    from sensemap_bench.data.identity import dataset_tags
    from sensemap_bench.models import build_model
    from sensemap_bench.tasks.train import build_datamodule, eval_settings, pretrained_flag

    run_id = str(cfg.run_id)
    client = tracked.client
    try:
        source = with_retry(client.get_run)(run_id)
    except Exception as exc:  # noqa: BLE001
        raise EvaluateError(f"run_id={run_id}: no such MLflow run at {tracked.uri} ({exc})") from None
    kind = source.data.tags.get("task")
    if kind != "train":
        raise EvaluateError(f"run_id={run_id}: a {kind or 'untagged'} run, not a training run "
                            "(task=evaluate re-tests the checkpoint of a task=train run)")
    which = str(cfg.task.get("checkpoint", "best"))
    with tempfile.TemporaryDirectory() as tmp:
        scfg = source_config(client, run_id, Path(tmp))
        ckpt = source_checkpoint(client, source, which, Path(tmp))
        model = build_model(scfg.model)
        model.load_state_dict(model_state(ckpt), strict=True)
        datamodule = build_datamodule(scfg)
        log_dataset(tracked, datamodule.root, "evaluation")
        model, deployed_tags = deployed_model(model, datamodule, cfg)
        pretrained = pretrained_flag(cfg)
        base = eval_settings(cfg)
        settings = EvalSettings(**{**base.__dict__, "pretrained": pretrained, "seed": int(scfg.seed)})
        results = evaluate_predictor(model, datamodule.test_dataloader(), settings)

    from sensemap_bench.metrics.backbones import weights_tag

    tags = {k: source.data.tags[k] for k in COPIED_TAGS if k in source.data.tags}
    tags.update(dataset_tags(scfg))  # what this evaluation read, resolved now (a fallback says so)
    tags.update(
        source_run_id=run_id,
        source_checkpoint=which,
        weights=weights_tag(pretrained),
        **deployed_tags,
        **{"mlflow.runName": f"evaluate {source.data.tags.get('mlflow.runName', run_id)}"},
    )
    tracked.set_tags(tags)
    log_results(tracked, results)
    with_retry(client.set_tag)(run_id, "sensemap.last_evaluation", tracked.run_id)
    log.info(
        "evaluated run %s (%s checkpoint): %s",
        run_id,
        which,
        ", ".join(f"{k}={v:.4g}" for k, v in sorted(results.items())),
    )
    return results
