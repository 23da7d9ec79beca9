"""Inference-time preparation: fold eval-mode batch norm into the preceding conv, fuse conv + ReLU
into one oneDNN kernel, channels_last.

Why: on one CPU thread SenseMapNet's full-resolution 16-channel layers are memory-bound, so every
extra pass over a feature map costs about as much as the conv itself. Folding BN removes one pass
(exact up to float rounding; ONNX runtimes do the same), the fused ReLU post-op another (a 16→16
3×3 conv + ReLU at 640×640 in bf16 ran 2.2× faster fused). Both are for inference only: the fused
module falls back to the plain ops whenever autograd, a non-CPU device, ONNX export or compilation
is involved, so a prepared model still exports and runs anywhere.
"""

from __future__ import annotations

import copy
import functools

import torch
import torch.nn.functional as F
from torch import nn


@torch.no_grad()
def _fold(conv: nn.Conv2d | nn.ConvTranspose2d, bn: nn.BatchNorm2d) -> None:
    fold_into_sum(bn, [conv])


@torch.no_grad()
def fold_into_sum(bn: nn.BatchNorm2d, convs: list[nn.Conv2d | nn.ConvTranspose2d]) -> None:
    """Fold eval-mode ``bn`` into the (transposed) convs whose outputs are summed before it:
    ``bn(Σ conv_i(x_i)) = Σ (s·conv_i)(x_i) + t``, so every conv is scaled and the shift goes onto the
    first one's bias. For modules with such sums (LaMa's FFC), through their ``fold_batchnorm_``."""
    scale = bn.weight / torch.sqrt(bn.running_var + bn.eps)
    shift = bn.bias - bn.running_mean * scale
    for i, conv in enumerate(convs):
        if conv.groups != 1 or conv.out_channels != bn.num_features:
            raise ValueError(f"fold_into_sum: {conv} does not feed {bn} channel for channel")
        bias = conv.bias if conv.bias is not None else torch.zeros_like(bn.running_mean)
        # Output channels are dim 0 of a conv weight, dim 1 of a transposed conv's (groups == 1).
        shape = (-1, 1, 1, 1) if isinstance(conv, nn.Conv2d) else (1, -1, 1, 1)
        conv.weight.mul_(scale.reshape(shape))
        if i == 0 or conv.bias is not None:
            conv.bias = nn.Parameter(bias * scale + (shift if i == 0 else 0.0))


def _onednn_pointwise_available() -> bool:
    return torch.backends.mkldnn.is_available() and hasattr(torch.ops.mkldnn, "_convolution_pointwise")


@functools.lru_cache(maxsize=1)
def _onednn_bf16_available() -> bool:
    """oneDNN's bf16 convolutions need AVX-512 (BW/VL/DQ) or AVX-NE-CONVERT; on a plain AVX2 CPU the fused
    kernel refuses bf16, while the plain ops still run it (slowly)."""
    return bool(torch.ops.mkldnn._is_mkldnn_bf16_supported())


class ConvReLU(nn.Module):
    """``relu(conv(x))`` as a single oneDNN convolution with a ReLU post-op (CPU inference).

    Under CPU autocast it computes in the autocast dtype, like ``F.conv2d`` would; weights cast to
    that dtype are cached and re-cast whenever the parameters change (their version counter moves).
    """

    def __init__(self, conv: nn.Conv2d) -> None:
        super().__init__()
        if conv.padding_mode != "zeros" or isinstance(conv.padding, str):
            raise ValueError("ConvReLU: only zero padding with explicit sizes can use the oneDNN post-op")
        self.conv = conv
        self._cache: dict[torch.dtype, tuple[tuple[int, int], torch.Tensor, torch.Tensor | None]] = {}

    def _plain(self, x: torch.Tensor) -> torch.Tensor:
        return F.relu(self.conv(x))

    def _weights(self, dtype: torch.dtype) -> tuple[torch.Tensor, torch.Tensor | None]:
        w, b = self.conv.weight, self.conv.bias
        version = (w._version, b._version if b is not None else -1)
        hit = self._cache.get(dtype)
        if hit is None or hit[0] != version:
            with torch.no_grad():
                hit = (version, w.detach().to(dtype).contiguous(memory_format=torch.channels_last),
                       None if b is None else b.detach().to(dtype))
            self._cache[dtype] = hit
        return hit[1], hit[2]

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Conv + ReLU: one fused oneDNN kernel for CPU inference (no grad, not compiling, exporting or
        tracing), else the plain modules."""
        fast = (
            x.device.type == "cpu"
            and not torch.is_grad_enabled()
            and _onednn_pointwise_available()
            and not torch.compiler.is_compiling()
            and not torch.onnx.is_in_onnx_export()
            and not torch.jit.is_tracing()
        )
        if not fast:
            return self._plain(x)
        dtype = torch.get_autocast_dtype("cpu") if torch.is_autocast_enabled("cpu") else x.dtype
        if dtype not in (torch.float32, torch.bfloat16) or (dtype == torch.bfloat16 and not _onednn_bf16_available()):
            return self._plain(x)
        w, b = self._weights(dtype)
        c = self.conv
        return torch.ops.mkldnn._convolution_pointwise(
            x.to(dtype), w, b, list(c.padding), list(c.stride), list(c.dilation), c.groups, "relu", [], ""
        )


def fold_batchnorm(model: nn.Module, fuse_relu: bool = False) -> nn.Module:
    """An eval-mode copy of ``model`` with every BatchNorm2d that directly follows a (transposed) conv
    inside an ``nn.Sequential`` folded into it (replaced by Identity); with ``fuse_relu`` a
    conv (+ folded BN) + ReLU triple also becomes one ``ConvReLU``. Modules whose batch norms sit
    elsewhere fold them in their own ``fold_batchnorm_(fuse_relu)`` (called on every module that has
    one), so every model gets the same preparation. The original is untouched."""
    model = copy.deepcopy(model).eval()
    fuse_relu = fuse_relu and _onednn_pointwise_available()
    for seq in [m for m in model.modules() if isinstance(m, nn.Sequential)]:
        children = list(seq.children())
        for i in range(len(children) - 1):
            conv, bn = children[i], children[i + 1]
            if (isinstance(conv, (nn.Conv2d, nn.ConvTranspose2d)) and conv.groups == 1
                    and isinstance(bn, nn.BatchNorm2d) and bn.track_running_stats and bn.affine
                    and bn.num_features == conv.out_channels):
                _fold(conv, bn)
                seq[i + 1] = nn.Identity()
                act = children[i + 2] if i + 2 < len(children) else None
                if (fuse_relu and type(conv) is nn.Conv2d and isinstance(act, nn.ReLU)
                        and conv.padding_mode == "zeros" and not isinstance(conv.padding, str)):
                    seq[i] = ConvReLU(conv)
                    seq[i + 2] = nn.Identity()
    for m in list(model.modules()):
        hook = getattr(m, "fold_batchnorm_", None)
        if callable(hook):
            hook(fuse_relu)
    return model


def prepare_for_inference(model: nn.Module, channels_last: bool = True, fuse_relu: bool = True) -> nn.Module:
    """Eval-mode, BN-folded, conv+ReLU-fused copy in channels_last layout: the form the benchmark
    times and a robot would run in PyTorch."""
    model = fold_batchnorm(model, fuse_relu=fuse_relu)
    if channels_last:
        model = model.to(memory_format=torch.channels_last)
    return model
