"""The paper's optimiser schedule: Adam, one learning rate for the first part of the epochs, another after.

Paper: lr 1e-3 for the first half of 300 epochs, 1e-4 for the second. The switch epoch is
``round(max_epochs * switch_fraction)`` (at least 1, so a 1-epoch smoke run keeps the first rate).
"""

from __future__ import annotations

from dataclasses import dataclass

import torch


@dataclass(frozen=True)
class OptimSettings:
    """Adam with a step schedule: ``lr`` until ``switch_fraction`` of the epochs, then ``lr_late``."""
    lr: float = 1e-3
    lr_late: float = 1e-4
    switch_fraction: float = 0.5
    betas: tuple[float, float] = (0.9, 0.999)
    weight_decay: float = 0.0
    fused: bool = False  # one fused Adam kernel (optimizer.fused; same update up to rounding)

    def __post_init__(self) -> None:
        if self.lr <= 0 or self.lr_late <= 0:
            raise ValueError(f"optimizer: lr and lr_late must be > 0, got {self.lr}, {self.lr_late}")
        if not 0.0 <= self.switch_fraction <= 1.0:
            raise ValueError(
                f"optimizer.switch_fraction must lie in [0, 1], got {self.switch_fraction}"
            )

    @classmethod
    def from_cfg(cls, node) -> OptimSettings:
        """Settings from a config node (``betas`` as a tuple of floats)."""
        node = dict(node or {})
        if "betas" in node:
            node["betas"] = tuple(float(b) for b in node["betas"])
        return cls(**node)


def switch_epoch(max_epochs: int, fraction: float) -> int:
    """First epoch (0-based) trained with the late learning rate."""
    return max(1, round(max_epochs * fraction))


def lr_at_epoch(epoch: int, max_epochs: int, settings: OptimSettings) -> float:
    """The learning rate used during 0-based ``epoch``."""
    return settings.lr if epoch < switch_epoch(max_epochs, settings.switch_fraction) else settings.lr_late


def make_adam(params, settings: OptimSettings, max_epochs: int):
    """Adam at ``settings.lr`` and an epoch-wise ``LambdaLR`` that drops to ``lr_late`` at the switch epoch."""
    opt = torch.optim.Adam(params, lr=settings.lr, betas=settings.betas, weight_decay=settings.weight_decay,
                           **({"fused": True} if settings.fused else {}))
    ratio = settings.lr_late / settings.lr
    boundary = switch_epoch(max_epochs, settings.switch_fraction)
    sched = torch.optim.lr_scheduler.LambdaLR(opt, lambda epoch: 1.0 if epoch < boundary else ratio)
    return opt, sched


def adam_schedule(params, max_epochs: int, **settings):
    """``make_adam`` with ``OptimSettings(**settings)``: the target of ``conf/optimizer/adam.yaml``, a
    ``_partial_`` node the module calls with its parameters and its number of epochs."""
    return make_adam(params, OptimSettings.from_cfg(settings), max_epochs)


def optim_settings(optimizer) -> OptimSettings:
    """The settings an instantiated ``optimizer`` partial carries (checked now, before any epoch)."""
    return OptimSettings.from_cfg(getattr(optimizer, "keywords", {}))
