"""``task=train``: fit a map predictor, evaluate it on the test split, log everything to the job's run.

Resuming (``task.resume: true``): the app reopens the latest unfinished MLflow run of the same
resolved config; checkpoints live in ``<root>/outputs/checkpoints/<run_key>/`` (same config → same
folder), ``last.ckpt`` is rewritten atomically every epoch, so a job killed even by SIGKILL and started
again with the same command continues after its last finished epoch, into the same run. A fresh (not
resumed) run clears the folder first: a finished run's checkpoints never leak into a new run.

Protocols: ``supervised`` (``loss=`` applies, ``train.module.MapPredictionModule``) and ``lama``
(``train.lama.LamaModule``); ``task.protocol: auto`` picks ``lama`` for LaMa-Fourier.

Each runtime object comes from its own config node: the DataModule from ``datamodule``, the
optimiser and schedule from the ``optimizer`` partial, the Lightning Trainer from ``trainer``, its
callbacks from ``callbacks``, validation and test metrics from ``evaluation`` and LaMa's module
from ``lama``.
"""

from __future__ import annotations

import logging
import warnings
from pathlib import Path
from typing import Any

import lightning as L
import torch
from hydra.utils import instantiate
from omegaconf import DictConfig, OmegaConf

from sensemap_bench.tracking.inputs import log_dataset
from sensemap_bench.tracking.run import TAG_PREFIX, TrackedRun, run_key
from sensemap_bench.train import checkpoints as ck
from sensemap_bench.train import speed
from sensemap_bench.train.callbacks import count_parameters
from sensemap_bench.train.evaluation import EvalSettings, evaluate_predictor, log_results
from sensemap_bench.train.lama import LamaModule, LamaWeights
from sensemap_bench.train.module import MapPredictionModule, load_weights
from sensemap_bench.train.schedule import optim_settings

log = logging.getLogger(__name__)

# The frozen loss and metric networks (VGG16, LPIPS, Inception) are in eval mode on purpose; Lightning
# warns about every such module at each fit start.
warnings.filterwarnings("ignore", message=r"Found \d+ module\(s\) in eval mode at the start of training")
# Lightning 2.6's CombinedLoader builds torch's deprecated ``LeafSpec`` at every fit
# (lightning/pytorch/utilities/_pytree.py); nothing of ours calls it, so a user cannot act on it.
warnings.filterwarnings("ignore", message=r"`isinstance\(treespec, LeafSpec\)` is deprecated")


def _not_an_advert(record: logging.LogRecord) -> bool:
    """Lightning logs a "💡 Tip" advertising its cloud logger at every Trainer start; runs here log to
    MLflow, so the line is noise in every training's output."""
    return not str(record.msg).startswith("💡 Tip")


logging.getLogger("lightning.pytorch.utilities.rank_zero").addFilter(_not_an_advert)

#: Models whose own training protocol ``task.protocol: auto`` selects (by ``model._target_``).
NATIVE_PROTOCOLS: dict[str, str] = {"baselines.lama_fourier.LamaFourier": "lama"}
PROTOCOLS = ("supervised", "lama")
#: the report's header shows it per model (issue 14: the demo's training budget)
SAMPLES_SEEN = "train/samples_seen"
LAMA_PERCEPTUAL_ORIGINAL = "ade20k_resnet50dilated"


def pretrained_flag(cfg: DictConfig) -> bool:
    """The global ``pretrained`` switch (ImageNet backbones for losses and metrics); true when absent."""
    return bool(OmegaConf.select(cfg, "pretrained", default=True))


def protocol_of(cfg: DictConfig) -> str:
    """The training protocol: ``task.protocol``, or with ``auto`` the model's native one (supervised unless
    the model says otherwise)."""
    choice = str(OmegaConf.select(cfg, "task.protocol", default="auto"))
    if choice == "auto":
        return NATIVE_PROTOCOLS.get(str(cfg.model.get("_target_", "")), "supervised")
    if choice not in PROTOCOLS:
        raise ValueError(f"task.protocol must be auto or one of {PROTOCOLS}, got {choice!r}")
    return choice


def build_datamodule(cfg: DictConfig):
    """The DataModule of ``cfg.datamodule`` over the configured dataset (built first if it is not on
    disk yet); its memory is pinned for a GPU."""
    from sensemap_bench.data.datamodule import datamodule_node

    return instantiate(datamodule_node(cfg), root=str(dataset_root(cfg)), pin_memory=cfg.trainer.accelerator != "cpu")


def dataset_root(cfg: DictConfig) -> Path:
    """The dataset folder for ``cfg``, built first if needed (with a progress bar when the trainer shows
    one)."""
    from sensemap_bench.data import ensure_dataset

    progress = bool(OmegaConf.select(cfg, "trainer.enable_progress_bar", default=False))
    return Path(ensure_dataset(cfg, progress=progress, require_splits=True))


def val_metrics(cfg: DictConfig):
    """The validation metrics of every epoch (``evaluation.val``)."""
    return instantiate(cfg.evaluation.val)


def needed_backbones(cfg: DictConfig, protocol: str) -> list[str]:
    """The pretrained checkpoints this run will load (checked before training, not after it)."""
    from sensemap_bench.metrics import backbones as bb

    if not pretrained_flag(cfg):
        return []
    names = []
    net = cfg.lama.perceptual_network if protocol == "lama" else cfg.loss
    if str(net.get("_target_", "")).endswith(("MixLoss", "PerceptualLoss")):
        names.append(str(net.get("network", bb.VGG16)))
    ev = cfg.evaluation
    if ev.test.lpips or ev.val.lpips:
        names.append(bb.ALEXNET)
    if ev.test.fid or ev.val.fid:
        names.append(bb.FID_INCEPTION)
    return [n for n in dict.fromkeys(names) if n in bb.WEIGHT_FILES]


def build_module(
    cfg: DictConfig, protocol: str | None = None, input_px: int | None = None, loss: str | None = None
) -> tuple[L.LightningModule, dict[str, str]]:
    """The LightningModule for ``cfg`` and the run tags describing how it trains.

    Its checkpoints describe themselves (``hyper_parameters``: model config, ``input_px`` = the side it
    trains at, by default the config's ``input_px_of``, and the loss name when known), so a checkpoint
    file alone rebuilds the predictor (``explorer.predictor.checkpoint``)."""
    from sensemap_bench.data.identity import input_px_of
    from sensemap_bench.metrics.backbones import weights_tag
    from sensemap_bench.models import build_model

    protocol = protocol or protocol_of(cfg)
    model = build_model(cfg.model)
    epochs = int(cfg.trainer.max_epochs)
    tags = {"protocol": protocol, "weights": weights_tag(pretrained_flag(cfg))}
    if protocol == "lama":
        lama = cfg.lama
        perceptual = instantiate(lama.perceptual_network)
        module = LamaModule(
            model,
            instantiate(lama.discriminator),
            perceptual,
            LamaWeights.from_cfg(lama),
            epochs,
            val_metrics(cfg),
            fused=bool(cfg.optimizer.get("fused", False)),
        )
        net = str(getattr(perceptual, "network", type(perceptual).__name__))
        tags["lama.perceptual"] = f"{net} (substitutes LaMa's {LAMA_PERCEPTUAL_ORIGINAL})"
        tags["loss"] = "lama"
    else:
        criterion = instantiate(cfg.loss)
        optimizer = instantiate(cfg.optimizer)
        optim_settings(optimizer)  # a bad value fails here, not at the first step
        module = MapPredictionModule(model, criterion, optimizer, epochs, val_metrics(cfg))
    loss = tags.get("loss") or loss
    module.describe_model(cfg.model, input_px or input_px_of(cfg), **({"loss": str(loss)} if loss else {}))
    return module, tags


def build_callbacks(cfg: DictConfig, run: TrackedRun, ckpt_dir: Path) -> list[L.Callback]:
    """The checkpoint and MLflow callbacks of ``cfg.callbacks`` for this run and checkpoint folder."""
    c = cfg.callbacks
    return [instantiate(c.checkpoint, _partial_=True)(directory=ckpt_dir),
            instantiate(c.tracking, _partial_=True)(run=run, checkpoint_dir=ckpt_dir)]


def build_trainer(cfg: DictConfig, run: TrackedRun, ckpt_dir: Path, protocol: str) -> L.Trainer:
    """The Lightning Trainer of ``cfg.trainer``, with what a run decides: the resolved precision, the
    callbacks, atomic checkpoint writes, and no gradient clipping or accumulation for LaMa's manual
    optimisation."""
    t = cfg.trainer
    manual = protocol == "lama"
    accumulate = int(t.accumulate_grad_batches)
    if manual and accumulate != 1:
        log.warning(
            "LaMa's manual optimisation steps every batch: accumulate_grad_batches=%d ignored", accumulate
        )
        accumulate = 1
    trainer = instantiate(t, _partial_=True, _convert_="all")
    return trainer(
        precision=speed.resolve_precision(t.precision, str(t.accelerator)),
        accumulate_grad_batches=accumulate,
        gradient_clip_val=None if manual else t.gradient_clip_val,
        logger=False,
        callbacks=build_callbacks(cfg, run, ckpt_dir),
        plugins=[ck.AtomicCheckpointIO()],
        default_root_dir=str(ckpt_dir),
        enable_model_summary=False,
        num_sanity_val_steps=0,
    )


def samples_seen(trainer: L.Trainer, batch_size: int) -> int:
    """Training samples the fit went through, over all epochs and processes (restored on resume:
    Lightning checkpoints its batch progress); full batches only (``drop_last``)."""
    batches = trainer.fit_loop.epoch_loop.batch_progress.total.completed
    return int(batches) * batch_size * int(trainer.world_size)


def check_split_sizes(datamodule, cfg: DictConfig) -> None:
    """A clear error instead of a fit that silently runs zero steps."""
    datamodule.setup("fit")
    n_train, n_val, n_test = (len(s) for s in (datamodule.train_set, datamodule.val_set, datamodule.test_set))
    batch = int(datamodule.batch_size)
    if n_train < batch and datamodule.drop_last:
        raise ValueError(
            f"dataset {datamodule.root}: {n_train} training samples, fewer than datamodule.batch_size={batch} "
            "(datamodule.drop_last=true would train on nothing)"
        )
    if n_train == 0 or n_val == 0 or n_test < 2:
        raise ValueError(
            f"dataset {datamodule.root}: needs training and validation samples and at least 2 test samples, "
            f"got train {n_train}, val {n_val}, test {n_test}"
        )


def eval_settings(cfg: DictConfig) -> EvalSettings:
    """The test evaluation of ``evaluation.test``, on the trainer's device."""
    device = "cuda" if str(cfg.trainer.accelerator) in ("gpu", "cuda") else "cpu"
    return instantiate(cfg.evaluation.test, device=device)


def checkpoint_folder(cfg: DictConfig, run: TrackedRun) -> Path:
    """The run's checkpoint folder, keyed by its run key so a resumed run finds its checkpoints."""
    key = run.tags.get(f"{TAG_PREFIX}run_key") or run_key(cfg)
    return ck.checkpoint_dir(cfg.paths.root, key)


def run(cfg: DictConfig, tracked: TrackedRun) -> dict[str, Any]:
    """Train, test the best checkpoint, log to ``tracked``; returns the test metrics."""
    from sensemap_bench.data.identity import dataset_tags
    from sensemap_bench.metrics.backbones import require_weights

    L.seed_everything(int(cfg.seed), workers=True, verbose=False)
    threads = speed.apply_threads(cfg.task.get("threads"))
    protocol = protocol_of(cfg)
    require_weights(needed_backbones(cfg, protocol))
    ckpt_dir = checkpoint_folder(cfg, tracked)
    resume = None
    if tracked.resumed:
        resume = ck.find_resume_checkpoint(ckpt_dir)
    else:
        ck.clear_checkpoints(ckpt_dir)
    ckpt_dir.mkdir(parents=True, exist_ok=True)

    datamodule = build_datamodule(cfg)
    check_split_sizes(datamodule, cfg)
    log_dataset(tracked, datamodule.root, "training")
    input_px = datamodule.image_size
    module, tags = build_module(cfg, protocol, input_px=input_px, loss=tracked.tags.get("loss"))
    tags.update(dataset_tags(cfg), checkpoint_dir=str(ckpt_dir), input_px=str(input_px))
    precision = speed.resolve_precision(cfg.trainer.precision, str(cfg.trainer.accelerator))
    channels_last = speed.resolve_channels_last(cfg.task.get("channels_last", False), precision)
    if channels_last:
        module.to(memory_format=torch.channels_last)
    tags.update({"train.threads": str(threads), "train.precision": precision,
                 "train.channels_last": str(channels_last)})
    if resume is not None:
        tags["resumed_from_epoch"] = str(resume.epoch)
        log.info("resuming from %s (epoch %d finished)", resume.path, resume.epoch)
    tracked.set_tags(tags)
    tracked.log_metrics(count_parameters(module.model))

    trainer = build_trainer(cfg, tracked, ckpt_dir, protocol)
    trainer.fit(module, datamodule=datamodule, ckpt_path=str(resume.path) if resume else None)
    tracked.log_metrics({SAMPLES_SEEN: float(samples_seen(trainer, datamodule.batch_size))})

    best = ckpt_dir / ck.BEST
    if not best.is_file():
        raise ck.CheckpointError(f"{best}: training ended without a best checkpoint")
    load_weights(module, ck.load_model_weights(best))
    results = evaluate_predictor(module.model, datamodule.test_dataloader(), eval_settings(cfg))
    log_results(tracked, results, step=int(cfg.trainer.max_epochs))
    tracked.set_tags({"best_checkpoint": str(best)})
    log.info("test: %s", ", ".join(f"{k}={v:.4g}" for k, v in sorted(results.items())))
    return results
