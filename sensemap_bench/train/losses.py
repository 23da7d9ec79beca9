"""Training losses of the paper (Eq. 3, 4, 5) and a perceptual loss for LaMa's protocol.

All map losses take **logits** B×1×H×W (what models return) and the ground truth B×1×H×W (0/1, any
dtype) and compare the obstacle *probability* ``sigmoid(logits)`` with it, as the paper does. Each has
``terms(logits, target) -> dict`` (the parts, for logging; ``"loss"`` is the total) and ``forward``
returning the total.

Loss networks are frozen, kept in eval mode, and left *out* of ``state_dict()`` (and not expected back
by ``load_state_dict``): they are rebuilt from the hub cache on construction, so checkpoints stay small
and a checkpoint never smuggles in random weights where ImageNet ones are expected.
"""

from __future__ import annotations

import abc
from collections.abc import Sequence

import torch
import torch.nn.functional as F
from torch import nn

from sensemap_bench.metrics import backbones

#: Johnson et al. (2016) used relu2_2 for content; the common perceptual-loss choice (and ours) is the
#: last ReLU of each of the first four VGG16 blocks: low layers keep wall edges, deep ones room layout.
DEFAULT_VGG16_LAYERS: tuple[str, ...] = ("relu1_2", "relu2_2", "relu3_3", "relu4_3")

#: torchvision AlexNet ``features`` indices of its five ReLUs.
ALEXNET_LAYERS: dict[str, int] = {"relu1": 1, "relu2": 4, "relu3": 7, "relu4": 9, "relu5": 11}

_NETWORKS = {
    "vgg16": (backbones.vgg16_features, backbones.VGG16_LAYERS, DEFAULT_VGG16_LAYERS),
    "alexnet": (backbones.alexnet_features, ALEXNET_LAYERS, tuple(ALEXNET_LAYERS)),
}

IMAGENET_MEAN = (0.485, 0.456, 0.406)
IMAGENET_STD = (0.229, 0.224, 0.225)


def _as_float_target(target: torch.Tensor, like: torch.Tensor) -> torch.Tensor:
    if target.shape != like.shape:
        raise ValueError(
            f"loss: target shape {tuple(target.shape)} must equal prediction shape {tuple(like.shape)}"
        )
    return target.to(device=like.device, dtype=like.dtype)


class MapLoss(nn.Module, abc.ABC):
    """Base class: ``forward(logits, target)`` is ``terms(...)["loss"]``."""

    @abc.abstractmethod
    def terms(self, logits: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """The loss and its parts for logging; must contain ``"loss"``."""

    def forward(self, logits: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """The scalar training loss for ``logits`` against the target map."""
        return self.terms(logits, target)["loss"]

    #: ``"imagenet"`` / ``"random"`` for losses with a pretrained network, ``None`` otherwise.
    weights_tag: str | None = None


class MSELoss(MapLoss):
    """Paper Eq. 3: mean over pixels (and the batch) of ``(sigmoid(logits) − gt)²``."""

    def terms(self, logits: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """MSE between the predicted probabilities and the target; the loss is the MSE."""
        prob = torch.sigmoid(logits)
        mse = F.mse_loss(prob, _as_float_target(target, prob))
        return {"mse": mse, "loss": mse}


class PerceptualLoss(nn.Module):
    """Feature reconstruction loss (Eq. 4) between two [0, 1] maps through a frozen ImageNet network.

    ``forward(pred, target)`` takes *probability* maps B×1×H×W (replicated to RGB and
    ImageNet-normalised) and returns the mean (``reduction="mean"``, Eq. 4) or sum (``"sum"``, as
    LaMa's perceptual term does) over ``layers`` of ‖φⱼ(pred) − φⱼ(target)‖² / (CⱼHⱼWⱼ), averaged over
    the batch. ``network``: ``"vgg16"`` (layers ``relu1_1``…``relu5_3``, default
    :data:`DEFAULT_VGG16_LAYERS`) or ``"alexnet"`` (``relu1``…``relu5``); integer ``features`` indices
    are accepted too. Gradients flow to ``pred``; the network's weights never change.
    """

    def __init__(
        self,
        network: str = "vgg16",
        layers: Sequence[str | int] | None = None,
        pretrained: bool = True,
        seed: int = 0,
        reduction: str = "mean",
    ):
        super().__init__()
        if network not in _NETWORKS:
            raise ValueError(f"PerceptualLoss: network must be one of {sorted(_NETWORKS)}, got {network!r}")
        if reduction not in ("mean", "sum"):
            raise ValueError(f"PerceptualLoss: reduction must be 'mean' or 'sum', got {reduction!r}")
        build, names, default = _NETWORKS[network]
        layers = tuple(default if layers is None else layers)
        if not layers:
            raise ValueError("PerceptualLoss: layers must not be empty")
        idx = []
        for layer in layers:
            if isinstance(layer, int):
                idx.append(layer)
            elif layer in names:
                idx.append(names[layer])
            else:
                raise ValueError(
                    f"PerceptualLoss: unknown {network} layer {layer!r}; expected one of {list(names)}"
                )
        self.network = network
        self.layers = layers
        self.reduction = reduction
        self.pretrained = bool(pretrained)
        self.weights_tag = backbones.weights_tag(self.pretrained)
        features = build(self.pretrained, seed)
        if max(idx) >= len(features) or min(idx) < 0:
            raise ValueError(f"PerceptualLoss: layer index out of range 0..{len(features) - 1}: {idx}")
        self._taps = tuple(sorted(set(idx)))
        self.net = features[: max(idx) + 1]
        for m in self.net:  # an in-place ReLU would overwrite a tapped conv output (integer layers)
            if isinstance(m, nn.ReLU):
                m.inplace = False
        self.register_buffer("mean", torch.tensor(IMAGENET_MEAN).view(1, 3, 1, 1), persistent=False)
        self.register_buffer("std", torch.tensor(IMAGENET_STD).view(1, 3, 1, 1), persistent=False)
        self.register_state_dict_post_hook(_drop_net_keys)
        self.register_load_state_dict_pre_hook(_keep_current_net)

    def train(self, mode: bool = True) -> PerceptualLoss:  # the loss network stays in eval mode
        """Keep the loss network in eval mode whatever ``mode`` says; returns self."""
        return super().train(False)

    def _features(self, maps: torch.Tensor) -> list[torch.Tensor]:
        x = (maps.expand(-1, 3, -1, -1) - self.mean.to(maps.dtype)) / self.std.to(maps.dtype)
        out = []
        for i, layer in enumerate(self.net):
            x = layer(x)
            if i in self._taps:
                out.append(x)
        return out

    def forward(self, pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
        """Feature distance between ``(B, 1, H, W)`` maps ``pred`` and ``target`` over the loss network's
        layers (no gradient through the target)."""
        if pred.ndim != 4 or pred.shape[1] != 1:
            raise ValueError(f"PerceptualLoss: maps must be B×1×H×W, got {tuple(pred.shape)}")
        target = _as_float_target(target, pred)
        fp = self._features(pred)
        with torch.no_grad():
            ft = self._features(target)
        per_layer = torch.stack([F.mse_loss(a, b) for a, b in zip(fp, ft)])
        return per_layer.mean() if self.reduction == "mean" else per_layer.sum()


def _drop_net_keys(module: nn.Module, state_dict: dict, prefix: str, local_metadata) -> None:
    for key in [k for k in state_dict if k.startswith(prefix + "net.")]:
        del state_dict[key]


def _keep_current_net(module: nn.Module, state_dict: dict, prefix: str, *args) -> None:
    """Load pre-hook: the frozen network always keeps the weights it was built with."""
    for key in [k for k in state_dict if k.startswith(prefix + "net.")]:
        del state_dict[key]
    for name, tensor in module.net.state_dict().items():
        state_dict[prefix + "net." + name] = tensor


class MixLoss(MapLoss):
    """Paper Eq. 5: ``w_mse · MSE(sigmoid(logits), gt) + w_feat · feature reconstruction`` (Eq. 4).

    Defaults follow the paper: w_mse = 10, w_feat = 1, VGG16 ImageNet loss network at
    :data:`DEFAULT_VGG16_LAYERS`. ``pretrained=False`` uses a seeded random VGG16 (tag ``weights=random``).
    """

    def __init__(
        self,
        w_mse: float = 10.0,
        w_feat: float = 1.0,
        layers: Sequence[str | int] = DEFAULT_VGG16_LAYERS,
        pretrained: bool = True,
        seed: int = 0,
        network: str = "vgg16",
    ):
        super().__init__()
        if w_mse < 0 or w_feat < 0:
            raise ValueError(f"MixLoss: weights must be non-negative, got w_mse={w_mse}, w_feat={w_feat}")
        self.w_mse = float(w_mse)
        self.w_feat = float(w_feat)
        self.feat = PerceptualLoss(network=network, layers=layers, pretrained=pretrained, seed=seed)
        self.weights_tag = self.feat.weights_tag

    def terms(self, logits: torch.Tensor, target: torch.Tensor) -> dict[str, torch.Tensor]:
        """The hybrid loss: weighted sum of the MSE and the feature term, with each term for logging."""
        prob = torch.sigmoid(logits)
        target = _as_float_target(target, prob)
        mse = F.mse_loss(prob, target)
        feat = self.feat(prob, target)
        return {"mse": mse, "feat": feat, "loss": self.w_mse * mse + self.w_feat * feat}
