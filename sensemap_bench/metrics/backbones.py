"""Pretrained backbones (VGG16, AlexNet, FID-Inception) loaded from the torch hub cache, never downloaded.

The machines this benchmark runs on often have no internet, and a silent download in the middle of an
evaluation is a reproducibility hazard anyway. So every network is *constructed* with its library's
pretrained flags off and its state dict is loaded by us from the standard torch hub cache,
``torch.hub.get_dir()/checkpoints`` (= ``$TORCH_HOME/hub/checkpoints``), under the file names torchvision
and pytorch-fid themselves would download:

* ``vgg16-397923af.pth``: torchvision VGG16 (ImageNet), the loss network of ``MixLoss`` /
  ``PerceptualLoss``;
* ``alexnet-owt-7be5be79.pth``: torchvision AlexNet (ImageNet), the LPIPS trunk (LPIPS' linear heads
  ship inside the ``lpips`` package and are read from there);
* ``pt_inception-2015-12-05-6726825d.pth``: pytorch-fid's port of TF Inception-v3 (FID features).

A missing file raises :class:`MissingWeightsError` naming the file and the folder. With
``pretrained=False`` the same architectures get a *seeded* random initialisation (the global RNG is
left untouched), so demo/CI runs are deterministic; such runs must be tagged ``weights=random``
(:func:`weights_tag`) because their LPIPS/FID/perceptual numbers are not comparable with ImageNet ones.
"""

from __future__ import annotations

import copy
import functools
import warnings
from collections.abc import Callable, Iterable
from pathlib import Path
from unittest import mock

import torch
import torchvision
from torch import nn

VGG16 = "vgg16"
ALEXNET = "alexnet"
FID_INCEPTION = "fid_inception"

#: backbone name -> checkpoint file name in the torch hub cache.
WEIGHT_FILES: dict[str, str] = {
    VGG16: "vgg16-397923af.pth",
    ALEXNET: "alexnet-owt-7be5be79.pth",
    FID_INCEPTION: "pt_inception-2015-12-05-6726825d.pth",
}

_DESCRIPTIONS: dict[str, str] = {
    VGG16: "torchvision VGG16 ImageNet weights",
    ALEXNET: "torchvision AlexNet ImageNet weights",
    FID_INCEPTION: "pytorch-fid Inception-v3 FID weights",
}

#: torchvision VGG16 ``features`` indices of the ReLU outputs, by the usual names (Johnson et al. 2016).
VGG16_LAYERS: dict[str, int] = {
    "relu1_1": 1, "relu1_2": 3,
    "relu2_1": 6, "relu2_2": 8,
    "relu3_1": 11, "relu3_2": 13, "relu3_3": 15,
    "relu4_1": 18, "relu4_2": 20, "relu4_3": 22,
    "relu5_1": 25, "relu5_2": 27, "relu5_3": 29,
}  # fmt: skip


class MissingWeightsError(FileNotFoundError):
    """A pretrained checkpoint is not in the torch hub cache (we never download)."""


def weights_tag(pretrained: bool) -> str:
    """Value of the run tag ``weights``: ``"imagenet"`` for real checkpoints, ``"random"`` otherwise."""
    return "imagenet" if pretrained else "random"


def checkpoints_dir() -> Path:
    """``torch.hub.get_dir()/checkpoints``; re-read on every call so ``TORCH_HOME`` changes apply."""
    return Path(torch.hub.get_dir()) / "checkpoints"


def weights_path(name: str) -> Path:
    """Where the checkpoint of backbone ``name`` (a key of :data:`WEIGHT_FILES`) must be."""
    if name not in WEIGHT_FILES:
        raise KeyError(f"unknown backbone {name!r}; expected one of {sorted(WEIGHT_FILES)}")
    return checkpoints_dir() / WEIGHT_FILES[name]


def _missing_message(names: Iterable[str]) -> str:
    names = list(names)
    files = ", ".join(f"{WEIGHT_FILES[n]} ({_DESCRIPTIONS[n]})" for n in names)
    return (
        f"missing pretrained weights {files}: put the file(s) in {checkpoints_dir()}/ "
        "(nothing is downloaded), or set pretrained=false to use seeded random backbones (tag weights=random)"
    )


def missing_weights(names: Iterable[str] = tuple(WEIGHT_FILES)) -> list[str]:
    """Names among ``names`` whose checkpoint file is absent."""
    return [n for n in names if not weights_path(n).is_file()]


def require_weights(names: Iterable[str] = tuple(WEIGHT_FILES)) -> None:
    """Fail fast (before a long training) when any needed checkpoint is absent, listing all of them."""
    missing = missing_weights(names)
    if missing:
        raise MissingWeightsError(_missing_message(missing))


def load_checkpoint(name: str) -> dict[str, torch.Tensor]:
    """The state dict stored for backbone ``name``, on CPU; :class:`MissingWeightsError` if absent."""
    path = weights_path(name)
    if not path.is_file():
        raise MissingWeightsError(_missing_message([name]))
    try:
        state = torch.load(path, map_location="cpu", weights_only=True)
    except Exception as exc:  # corrupt / truncated file: say which one (torch's reason can run to pages)
        first = (str(exc).strip().splitlines() or [""])[0]
        raise ValueError(f"{path}: cannot read as a torch state dict ({type(exc).__name__}: {first})") from exc
    if not isinstance(state, dict):
        raise TypeError(f"{path}: expected a state dict (mapping of tensors), got {type(state).__name__}")
    return state


def _load_into(module: nn.Module, state: dict[str, torch.Tensor], name: str) -> None:
    try:
        module.load_state_dict(state, strict=True)
    except RuntimeError as exc:
        first = str(exc).strip().splitlines()[0]
        raise ValueError(f"{weights_path(name)}: does not match the {_DESCRIPTIONS[name]}: {first}") from exc


def _subdict(state: dict[str, torch.Tensor], prefix: str) -> dict[str, torch.Tensor]:
    return {k[len(prefix) :]: v for k, v in state.items() if k.startswith(prefix)}


def freeze(module: nn.Module) -> nn.Module:
    """Eval mode and no gradients for the parameters (gradients still flow to the *inputs*)."""
    module.eval()
    for p in module.parameters():
        p.requires_grad_(False)
    return module


class _Seeded:
    """Context manager: run initialisation under ``torch.manual_seed(seed)`` without touching the caller's RNG."""

    def __init__(self, seed: int):
        self.seed = int(seed)
        self._fork = None

    def __enter__(self):
        self._fork = torch.random.fork_rng(devices=[])
        self._fork.__enter__()
        torch.manual_seed(self.seed)
        return self

    def __exit__(self, *exc):
        return self._fork.__exit__(*exc)


_RANDOM_BUILT: dict[tuple[str, int], nn.Module] = {}


def _reuse_random(build: Callable[..., nn.Module]) -> Callable[..., nn.Module]:
    """A seeded random backbone is a pure function of its seed: build it once per process and hand out
    copies. A sweep's jobs in one process (Hydra's basic launcher) otherwise initialise VGG16, AlexNet
    and Inception again for every job (3.5 s a job on a 2-core machine). Pretrained ones are read from
    their files every time."""

    @functools.wraps(build)
    def built(pretrained: bool, seed: int = 0) -> nn.Module:
        if pretrained:
            return build(pretrained, seed)
        key = (build.__name__, int(seed))
        if key not in _RANDOM_BUILT:
            _RANDOM_BUILT[key] = build(False, seed)
        return copy.deepcopy(_RANDOM_BUILT[key])

    return built


@_reuse_random
def vgg16_features(pretrained: bool, seed: int = 0) -> nn.Sequential:
    """Frozen torchvision VGG16 ``features`` (conv part, 31 modules; index by :data:`VGG16_LAYERS`).

    The classifier (120 M parameters) is never built: perceptual losses only need the conv layers.
    Random init follows torchvision's (Kaiming-normal fan-out, zero bias), seeded.
    """
    vgg = torchvision.models.vgg
    with _Seeded(seed):
        features = vgg.make_layers(vgg.cfgs["D"], batch_norm=False)
        for m in features.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_out", nonlinearity="relu")
                nn.init.zeros_(m.bias)
    if pretrained:
        _load_into(features, _subdict(load_checkpoint(VGG16), "features."), VGG16)
    return freeze(features)


@_reuse_random
def alexnet_features(pretrained: bool, seed: int = 0) -> nn.Sequential:
    """Frozen torchvision AlexNet ``features`` (the part LPIPS uses), seeded random or ImageNet."""
    with _Seeded(seed):
        features = torchvision.models.alexnet(weights=None).features
    if pretrained:
        _load_into(features, _subdict(load_checkpoint(ALEXNET), "features."), ALEXNET)
    return freeze(features)


def fid_inception_trunk(pretrained: bool, seed: int = 0) -> nn.Module:
    """pytorch-fid's patched Inception-v3 (torchvision ``Inception3``, 1008 classes, FID blocks).

    Assembled from pytorch-fid's own block classes exactly as ``pytorch_fid.inception.fid_inception_v3``
    does, minus its ``load_state_dict_from_url``. Its ``state_dict()`` has the key layout of
    ``pt_inception-2015-12-05-6726825d.pth``.
    """
    from pytorch_fid import inception as pfi

    with _Seeded(seed):
        net = torchvision.models.inception_v3(
            num_classes=1008, aux_logits=False, weights=None, init_weights=False
        )
        net.Mixed_5b = pfi.FIDInceptionA(192, pool_features=32)
        net.Mixed_5c = pfi.FIDInceptionA(256, pool_features=64)
        net.Mixed_5d = pfi.FIDInceptionA(288, pool_features=64)
        net.Mixed_6b = pfi.FIDInceptionC(768, channels_7x7=128)
        net.Mixed_6c = pfi.FIDInceptionC(768, channels_7x7=160)
        net.Mixed_6d = pfi.FIDInceptionC(768, channels_7x7=160)
        net.Mixed_6e = pfi.FIDInceptionC(768, channels_7x7=192)
        net.Mixed_7b = pfi.FIDInceptionE_1(1280)
        net.Mixed_7c = pfi.FIDInceptionE_2(2048)
        # PyTorch's default conv init shrinks activations ~√3× per layer; through Inception's ~50 conv
        # layers the pool3 features of a random net would vanish (~1e-8) and every FID would read 0.
        # Kaiming-normal (fan-in, ReLU) keeps them O(1), so random-weight FIDs still rank damage.
        for m in net.modules():
            if isinstance(m, nn.Conv2d):
                nn.init.kaiming_normal_(m.weight, mode="fan_in", nonlinearity="relu")
    if pretrained:
        _load_into(net, load_checkpoint(FID_INCEPTION), FID_INCEPTION)
    return freeze(net)


@_reuse_random
def fid_inception(pretrained: bool, seed: int = 0) -> nn.Module:
    """pytorch-fid ``InceptionV3`` returning the pool3 (2048-d) block; input B×3×H×W in [0, 1].

    The wrapper is pytorch-fid's own class (so resizing to 299 and the [0,1]→[−1,1] scaling are
    theirs); its internal trunk builder, which would download, is swapped for :func:`fid_inception_trunk`.
    """
    from pytorch_fid import inception as pfi

    trunk = fid_inception_trunk(pretrained, seed)
    with mock.patch.object(pfi, "fid_inception_v3", lambda: trunk):
        model = pfi.InceptionV3(
            output_blocks=(pfi.InceptionV3.BLOCK_INDEX_BY_DIM[2048],),
            resize_input=True,
            normalize_input=True,
            requires_grad=False,
            use_fid_inception=True,
        )
    return freeze(model)


@_reuse_random
def lpips_alex(pretrained: bool, seed: int = 0) -> nn.Module:
    """``lpips.LPIPS(net="alex", version="0.1")`` with our AlexNet trunk and the package's linear heads.

    The trunk is built random (``pnet_rand=True``: no torchvision download) and then overwritten with
    the ImageNet checkpoint when ``pretrained``. The linear heads are always the calibrated ones that
    ship in ``lpips/weights/v0.1/alex.pth`` (non-negative, so LPIPS stays ≥ 0 even on a random trunk).
    """
    import lpips

    with _Seeded(seed), warnings.catch_warnings():
        warnings.simplefilter("ignore", UserWarning)  # lpips calls tv.alexnet(pretrained=False)
        model = lpips.LPIPS(pretrained=True, net="alex", version="0.1", pnet_rand=True, verbose=False)
    if pretrained:
        # lpips' slices keep torchvision's ``features`` indices as child names ("0", "3", ...), so the
        # checkpoint's ``features.<i>.*`` keys map onto ``slice<k>.<i>.*``
        trunk = nn.Module()
        for slice_ in (
            model.net.slice1,
            model.net.slice2,
            model.net.slice3,
            model.net.slice4,
            model.net.slice5,
        ):
            for idx, layer in slice_.named_children():
                trunk.add_module(idx, layer)
        _load_into(trunk, _subdict(load_checkpoint(ALEXNET), "features."), ALEXNET)
    return freeze(model)
