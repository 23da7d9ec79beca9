"""Config-level decisions of the train task: protocol choice, trainer presets, fail-fast weight checks."""

from __future__ import annotations

import pytest

from sensemap_bench.metrics.backbones import MissingWeightsError, require_weights
from sensemap_bench.tasks.train import needed_backbones, protocol_of


@pytest.fixture
def cfg_of(monkeypatch, tmp_path, compose):
    monkeypatch.setenv("SENSEMAP_ROOT", str(tmp_path))
    return compose


@pytest.mark.slow
def test_lama_fourier_trains_with_lamas_protocol_by_default(cfg_of):
    assert protocol_of(cfg_of("model=lama_fourier")) == "lama"
    assert protocol_of(cfg_of("model=lama_fourier", "loss=mix")) == "lama"
    assert protocol_of(cfg_of("model=unet", "loss=mix")) == "supervised"
    assert protocol_of(cfg_of("model=lama_fourier", "task.protocol=supervised")) == "supervised"
    with pytest.raises(ValueError, match="task.protocol"):
        protocol_of(cfg_of("task.protocol=gan"))


def test_lama_defaults_are_big_lamas(cfg_of):
    lama = cfg_of("model=lama_fourier").lama
    assert (lama.l1_known, lama.adversarial, lama.r1, lama.feature_matching, lama.perceptual) == (
        10,
        10,
        0.001,
        100,
        30,
    )
    assert (lama.lr_g, lama.lr_d, lama.grad_clip) == (1e-3, 1e-4, 1.0)
    assert lama.perceptual_network.network == "vgg16"


def test_gpu_preset_is_the_papers_schedule(cfg_of):
    cfg = cfg_of("trainer=gpu")
    t, opt = cfg.trainer, cfg.optimizer
    assert (t.max_epochs, t.precision, t.accelerator) == (300, "bf16-mixed", "gpu")
    assert (opt.lr, opt.lr_late, opt.switch_fraction) == (1e-3, 1e-4, 0.5)
    assert t.gradient_clip_val is None, "the gpu preset inherits the cpu one"


def test_needed_backbones_follow_loss_metrics_and_pretrained(cfg_of):
    assert needed_backbones(cfg_of("loss=mix", "pretrained=true"), "supervised") == [
        "vgg16", "alexnet", "fid_inception"
    ]  # fmt: skip
    assert needed_backbones(cfg_of("loss=mse", "pretrained=true", "evaluation.test.fid=false"), "supervised") == [
        "alexnet"
    ]  # fmt: skip
    assert needed_backbones(cfg_of("loss=mix", "pretrained=false"), "supervised") == []


def test_missing_weights_fail_before_training_naming_file_and_folder(cfg_of, monkeypatch, tmp_path):
    monkeypatch.setenv("TORCH_HOME", str(tmp_path / "th"))
    cfg = cfg_of("model=unet", "loss=mix", "pretrained=true")
    with pytest.raises(MissingWeightsError, match=r"vgg16-397923af\.pth.*th/hub/checkpoints"):
        require_weights(needed_backbones(cfg, protocol_of(cfg)))


def test_ddp_settings_reach_the_trainer_the_task_builds(cfg_of, tmp_path):
    from lightning.pytorch.strategies import DDPStrategy

    from sensemap_bench.tasks.train import build_trainer

    cfg = cfg_of("trainer=ddp", "trainer.accelerator=cpu", "trainer.precision=32-true", "trainer.devices=2",
                 "trainer.num_nodes=3", "trainer.sync_batchnorm=true")
    trainer = build_trainer(cfg, None, tmp_path / "ddp", "supervised")
    assert isinstance(trainer.strategy, DDPStrategy) and type(trainer.strategy).__name__ == "DDPStrategy"
    assert (trainer.num_nodes, trainer.num_devices) == (3, 2)
    assert trainer.strategy._layer_sync is not None, "sync_batchnorm=true converts BatchNorm layers"
    spawn = build_trainer(cfg_of("trainer=ddp", "trainer.accelerator=cpu", "trainer.precision=32-true",
                                 "trainer.strategy=ddp_spawn", "trainer.sync_batchnorm=false"),
                          None, tmp_path / "spawn", "supervised")
    assert spawn.strategy.launcher is not None and type(spawn.strategy).__name__ == "DDPStrategy"
    assert spawn.strategy._start_method == "spawn" and spawn.strategy._layer_sync is None
    single = build_trainer(cfg_of(), None, tmp_path / "cpu", "supervised")
    assert not isinstance(single.strategy, DDPStrategy) and single.num_nodes == 1
    assert getattr(single.strategy, "_layer_sync", None) is None
