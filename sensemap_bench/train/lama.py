"""LaMa's training protocol (Suvorov et al. 2022, big-lama config) for ``model=lama_fourier``.

Per batch, with ``mask`` = the unobserved pixels (LaMa's "missing" region), ``pred`` = sigmoid of the
generator's logits and ``real`` = the ground-truth map:

generator step (Adam, lr 1e-3)
    10 × L1 on the known pixels (LaMa: ``weight_known`` 10, ``weight_missing`` 0)
    + 30 × perceptual(pred, real)  — LaMa uses an ADE20k-segmentation ResNet50 here, whose weights
      cannot be had offline; the network is configurable (``perceptual.network``, default VGG16) and
      the substitution is recorded in the run tag ``lama.perceptual``
    + 10 × non-saturating adversarial ``softplus(−D(pred))``
    + 100 × feature matching: mean over discriminator layers of MSE(features(pred), features(real))
discriminator step (Adam, lr 1e-4)
    ``softplus(−D(real))`` + 0.001 × R1 (‖∇_real D(real)‖² per sample, mean) +
    fake term where the unknown region of ``pred`` counts as fake (``softplus(D)``) and the known
    region as real (``softplus(−D)``): LaMa's ``mask_as_fake_target`` with the mask resized to the
    discriminator's patch grid (nearest).
Both steps clip the gradient norm at 1. Manual optimisation (two optimisers, each step explicit).
The learning rates stay constant (LaMa's protocol) unless ``schedule: true`` applies the paper's
first-half/second-half drop to both.

``val/loss`` (what ``best.ckpt`` monitors) is the reconstruction part, 10 × L1-known + 30 × perceptual:
the adversarial terms of a two-player game do not fall monotonically.
"""

from __future__ import annotations

from dataclasses import dataclass

import torch
import torch.nn.functional as F
from torch import nn

from sensemap_bench.train.module import MapPredictionModule, split_batch, unknown_mask
from sensemap_bench.train.schedule import OptimSettings, make_adam


@dataclass(frozen=True)
class LamaWeights:
    """LaMa's loss weights and optimiser settings (big-lama defaults)."""

    l1_known: float = 10.0
    l1_missing: float = 0.0
    perceptual: float = 30.0
    adversarial: float = 10.0
    r1: float = 0.001
    feature_matching: float = 100.0
    lr_g: float = 1e-3
    lr_d: float = 1e-4
    grad_clip: float = 1.0
    schedule: bool = False

    @classmethod
    def from_cfg(cls, node) -> LamaWeights:
        """Weights from a config node; keys that are not fields are ignored."""
        node = {k: v for k, v in dict(node or {}).items() if k in cls.__dataclass_fields__}
        return cls(**node)


def masked_l1(pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor, w_known: float, w_missing: float):
    """Mean of |pred − target| weighted ``w_missing`` inside ``mask`` and ``w_known`` outside (LaMa)."""
    weights = mask * w_missing + (1.0 - mask) * w_known
    return (weights * (pred - target).abs()).mean()


def feature_matching(fake: list[torch.Tensor], real: list[torch.Tensor]) -> torch.Tensor:
    """Mean over layers of the MSE between discriminator activations (real ones are targets)."""
    return torch.stack([F.mse_loss(f, r.detach()) for f, r in zip(fake, real)]).mean()


def r1_penalty(real_logits: torch.Tensor, real: torch.Tensor) -> torch.Tensor:
    """R1: mean over samples of ‖∂ΣD(real)/∂real‖² (graph kept so it trains D)."""
    (grad,) = torch.autograd.grad(real_logits.sum(), real, create_graph=True)
    return grad.pow(2).flatten(1).sum(1).mean()


def discriminator_fake_loss(fake_logits: torch.Tensor, mask: torch.Tensor) -> torch.Tensor:
    """LaMa's ``mask_as_fake_target``: unknown patches are fake, known patches real (per-patch map)."""
    m = F.interpolate(mask, size=fake_logits.shape[-2:], mode="nearest")
    return m * F.softplus(fake_logits) + (1.0 - m) * F.softplus(-fake_logits)


class LamaModule(MapPredictionModule):
    """Generator = the map predictor, plus a PatchGAN discriminator and a frozen perceptual network.

    ``perceptual(pred, target) -> scalar`` on [0, 1] maps. The discriminator is checkpointed (it is
    needed to resume); the perceptual network is rebuilt from the config.
    """

    #: MLflow keys of the two optimisers' learning rates.
    lr_names = ("lr", "lr_d")

    def __init__(
        self,
        model: nn.Module,
        discriminator: nn.Module,
        perceptual: nn.Module,
        weights: LamaWeights,
        max_epochs: int,
        val_metrics=None,
        fused: bool = False,
    ) -> None:
        super().__init__(model, None, None, max_epochs, val_metrics)
        self.fused = bool(fused)
        self.discriminator = discriminator
        self.perceptual = perceptual
        self.w = weights
        self.automatic_optimization = False

    # -- losses -----------------------------------------------------------------------------------
    def reconstruction(
        self, pred: torch.Tensor, target: torch.Tensor, mask: torch.Tensor
    ) -> dict[str, torch.Tensor]:
        """LaMa's reconstruction terms for probabilities ``pred``: masked L1 (known and missing cells
        weighted apart, ``mask`` marks missing) and perceptual."""
        l1 = masked_l1(pred, target, mask, self.w.l1_known, self.w.l1_missing)
        perc = self.perceptual(pred, target) * self.w.perceptual
        return {"l1": l1, "perceptual": perc, "recon": l1 + perc}

    def eval_loss(self, logits: torch.Tensor, target: torch.Tensor, x: torch.Tensor) -> torch.Tensor:
        """The reconstruction loss used for validation and model selection, from ``logits`` and the
        observation ``x``."""
        pred = torch.sigmoid(logits.float())
        return self.reconstruction(pred, target, unknown_mask(x))["recon"]

    # -- training ---------------------------------------------------------------------------------
    def training_step(self, batch, batch_idx):
        """One adversarial step: the generator (reconstruction + adversarial + feature matching), then the
        discriminator."""
        opt_g, opt_d = self.optimizers()
        x, real = split_batch(batch)
        mask = unknown_mask(x)
        bs = x.shape[0]

        # Generator: D frozen (toggle), real features are constants.
        self.toggle_optimizer(opt_g)
        pred = torch.sigmoid(self.model(x).float())
        rec = self.reconstruction(pred, real, mask)
        fake_logits, fake_feats = self.discriminator(pred)
        with torch.no_grad():
            _, real_feats = self.discriminator(real)
        adv_g = F.softplus(-fake_logits).mean() * self.w.adversarial
        fm = feature_matching(fake_feats, real_feats) * self.w.feature_matching
        loss_g = rec["recon"] + adv_g + fm
        if not torch.isfinite(loss_g):
            raise FloatingPointError(
                f"generator loss is {loss_g.item()} at epoch {self.current_epoch}, batch {batch_idx}"
            )
        opt_g.zero_grad(set_to_none=True)
        self.manual_backward(loss_g)
        self.clip_gradients(opt_g, gradient_clip_val=self.w.grad_clip, gradient_clip_algorithm="norm")
        opt_g.step()
        self.untoggle_optimizer(opt_g)

        # Discriminator: real with R1, generator output detached, unknown region as fake.
        self.toggle_optimizer(opt_d)
        real_in = real.detach().requires_grad_(True)
        real_logits, _ = self.discriminator(real_in)
        r1 = r1_penalty(real_logits, real_in) * self.w.r1
        fake_logits_d, _ = self.discriminator(pred.detach())
        loss_d = F.softplus(-real_logits).mean() + r1 + discriminator_fake_loss(fake_logits_d, mask).mean()
        opt_d.zero_grad(set_to_none=True)
        self.manual_backward(loss_d)
        self.clip_gradients(opt_d, gradient_clip_val=self.w.grad_clip, gradient_clip_algorithm="norm")
        opt_d.step()
        self.untoggle_optimizer(opt_d)

        logs = {
            "train/loss": loss_g,
            "train/loss_d": loss_d,
            "train/l1_known": rec["l1"],
            "train/perceptual": rec["perceptual"],
            "train/recon": rec["recon"],
            "train/adversarial": adv_g,
            "train/feature_matching": fm,
            "train/r1": r1,
        }
        self.log_dict({k: v.detach() for k, v in logs.items()}, on_step=False, on_epoch=True, batch_size=bs)
        return loss_g.detach()

    def on_train_epoch_end(self) -> None:
        """Step both learning-rate schedules once per epoch (manual optimisation does not)."""
        if self.w.schedule:
            for sched in self.lr_schedulers():
                sched.step()

    def configure_optimizers(self):
        """Adam for the generator and the discriminator, each with its step schedule."""
        max_epochs = self.max_epochs
        fused = self.fused
        g = OptimSettings(lr=self.w.lr_g, lr_late=self.w.lr_g * 0.1, betas=(0.9, 0.999), fused=fused)
        d = OptimSettings(lr=self.w.lr_d, lr_late=self.w.lr_d * 0.1, betas=(0.9, 0.999), fused=fused)
        opt_g, sched_g = make_adam(self.model.parameters(), g, max_epochs)
        opt_d, sched_d = make_adam(self.discriminator.parameters(), d, max_epochs)
        return [opt_g, opt_d], [sched_g, sched_d]
