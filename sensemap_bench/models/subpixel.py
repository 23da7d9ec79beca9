"""The sub-pixel form of a 2×2 stride-2 transposed convolution, for deployment.

Why: a ``ConvTranspose2d(k=2, s=2)`` writes each input pixel's ``C_out×2×2`` block independently, so
it equals a 1×1 convolution to ``4·C_out`` channels followed by a depth-to-space shuffle. The two forms
compute the same function (exact up to float rounding), but engines treat them differently: on CPUs
without AVX-512 (``hardware.avx512_core()`` false), OpenVINO's CPU plugin runs a transposed conv in
int8 only while ``C_in² × output pixels <= 2**26`` (:data:`OPENVINO_INT8_DECONV_LIMIT`) and otherwise
falls back to fp32 with the int8 input converted first, which is 8 of SenseMapNet's 11 at 640² and
none at 64². The 1×1 conv always runs in int8. The ReLU that follows (after the folded batch norm) is applied before the shuffle, which it
commutes with, so the shuffle moves uint8 values. The shuffle is in DCR order (output phase major, then
channel); OpenVINO fuses the view/permute/reshape into one DepthToSpace, and in DCR order that
DepthToSpace copies whole channel blocks. In CRD order (``F.pixel_shuffle``) it measured about 2.5×
slower.
"""

from __future__ import annotations

import copy

import torch
import torch.nn.functional as F
from torch import nn

from sensemap_bench.models.inference import fold_batchnorm


def convertible(m: nn.Module) -> bool:
    """Whether ``m`` is a transposed conv that the sub-pixel form reproduces exactly: kernel 2, stride 2,
    no padding, output padding or dilation, one group."""
    return (isinstance(m, nn.ConvTranspose2d) and m.kernel_size == (2, 2) and m.stride == (2, 2)
            and m.padding == (0, 0) and m.output_padding == (0, 0) and m.dilation == (1, 1) and m.groups == 1)


class SubpixelUp(nn.Module):
    """``relu?(conv1x1(x))`` to ``4·C_out`` channels, then depth-to-space ×2 (DCR): a 2×2 stride-2
    transposed conv in the form int8 engines run fast (module docstring)."""

    def __init__(self, deconv: nn.ConvTranspose2d, relu: bool) -> None:
        super().__init__()
        if not convertible(deconv):
            raise ValueError(f"SubpixelUp: {deconv} is not a 2×2 stride-2 transposed conv without padding or groups")
        c_in, c_out = deconv.in_channels, deconv.out_channels
        self.out_channels = c_out
        self.relu = relu
        self.conv = nn.Conv2d(c_in, 4 * c_out, 1, bias=True)
        with torch.no_grad():
            # transposed-conv weight (C_in, C_out, a, b) -> 1x1 row (a·2 + b)·C_out + o: phase-major (DCR)
            self.conv.weight.copy_(deconv.weight.permute(2, 3, 1, 0).reshape(4 * c_out, c_in, 1, 1))
            bias = deconv.bias if deconv.bias is not None else torch.zeros(c_out)
            self.conv.bias.copy_(bias.repeat(4))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """(N, C_in, H, W) -> (N, C_out, 2H, 2W), as the transposed conv (+ ReLU) it replaces."""
        y = self.conv(x)
        if self.relu:
            y = F.relu(y)
        n, _, h, w = y.shape
        y = y.view(n, 2, 2, self.out_channels, h, w).permute(0, 3, 4, 1, 5, 2)
        return y.reshape(n, self.out_channels, 2 * h, 2 * w)


#: OpenVINO's CPU plugin runs a transposed conv in int8 on a CPU without AVX-512 only while
#: C_in² × output pixels stays at or under this (its ``Deconvolution::canBeExecutedInInt8``)
OPENVINO_INT8_DECONV_LIMIT = 2**26


def transposed_conv_loads(model: nn.Module, size: tuple[int, int]) -> list[int]:
    """``C_in² × output pixels`` of every convertible transposed conv for a batch-1 ``size`` input,
    found by a shape-only pass of a copy on the meta device (no weights or activations allocated)."""
    meta = copy.deepcopy(model).eval().to("meta")
    loads: list[int] = []

    def record(module: nn.Module, _inputs, output: torch.Tensor) -> None:
        loads.append(module.in_channels**2 * output.shape[-2] * output.shape[-1])

    for m in meta.modules():
        if convertible(m):
            m.register_forward_hook(record)
    with torch.no_grad():
        meta(torch.zeros(1, getattr(model, "in_channels", 3), *size, device="meta"))
    return loads


def to_subpixel(model: nn.Module) -> tuple[nn.Module, int]:
    """An eval-mode, batch-norm-folded copy of ``model`` in which every convertible transposed conv is a
    :class:`SubpixelUp`, and how many were converted. Inside an ``nn.Sequential`` it takes the ReLU
    that follows it (after the folded batch norm), if any. The original is untouched."""
    model = fold_batchnorm(model)
    converted = 0
    for parent in list(model.modules()):
        children = list(parent.named_children())
        for i, (name, child) in enumerate(children):
            if not convertible(child):
                continue
            after = None
            if isinstance(parent, nn.Sequential):  # the next layer that is not a folded batch norm's Identity
                after = next((n for n, c in children[i + 1:] if not isinstance(c, nn.Identity)), None)
            relu = after is not None and isinstance(getattr(parent, after), nn.ReLU)
            setattr(parent, name, SubpixelUp(child, relu=relu))
            if relu:
                setattr(parent, after, nn.Identity())
            converted += 1
    return model, converted


__all__ = ["OPENVINO_INT8_DECONV_LIMIT", "SubpixelUp", "convertible", "to_subpixel", "transposed_conv_loads"]
