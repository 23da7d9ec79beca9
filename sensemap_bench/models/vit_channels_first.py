"""SenseMapNet's ViT branch computed channel-first, for deployment: the same function, other kernels.

Why: the transformer works on a (B, N, D) token matrix, and its linear layers become FullyConnected
nodes. On CPUs without int8 dot-product instructions (no VNNI/AMX), OpenVINO runs an int8
FullyConnected through its legacy int8 GEMM, at about 24 GMAC/s on one AVX2 core. That is under half
the ~60 GMAC/s of its int8 1×1 convolution. Kept as (B, D, gh, gw) maps, every linear layer is a
1×1 convolution over the token grid (same weights), layer norm normalises over the channel axis,
and attention multiplies (dh, N) slices without moving data. The branch then runs in int8 1×1 convs
with no transposes between. Measured on a 2-core AMD EPYC (AVX2), one thread, 640² int8 SenseMapNet:
the branch's linear layers 85 -> 30 ms. Weights are copied into 1×1 conv modules so that the exported
graph carries them as constants, which NNCF needs to quantise a conv.
"""

from __future__ import annotations

import copy

import torch
from torch import nn


def pointwise(linear: nn.Linear) -> nn.Conv2d:
    """``linear`` as a 1×1 convolution over a (B, in, H, W) map (weights copied)."""
    conv = nn.Conv2d(linear.in_features, linear.out_features, 1, bias=linear.bias is not None)
    with torch.no_grad():
        conv.weight.copy_(linear.weight[:, :, None, None])
        if linear.bias is not None:
            conv.bias.copy_(linear.bias)
    return conv


class ChannelsLayerNorm(nn.Module):
    """``nn.LayerNorm(D)`` applied at every position of a (B, D, H, W) map (over the channel axis)."""

    def __init__(self, norm: nn.LayerNorm) -> None:
        super().__init__()
        if len(norm.normalized_shape) != 1 or not norm.elementwise_affine:
            raise ValueError(f"ChannelsLayerNorm: expected an affine LayerNorm over one axis, got {norm}")
        self.eps = norm.eps
        self.weight = nn.Parameter(norm.weight.detach().clone()[None, :, None, None])
        self.bias = nn.Parameter(norm.bias.detach().clone()[None, :, None, None])

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Normalise each position's channel vector, then scale and shift."""
        centred = x - x.mean(1, keepdim=True)
        return centred / torch.sqrt(centred.pow(2).mean(1, keepdim=True) + self.eps) * self.weight + self.bias


class ChannelsFirstLayer(nn.Module):
    """A ``sensemapnet.TransformerLayer`` (pre-norm MHSA + GELU MLP) on (B, D, gh, gw) maps."""

    def __init__(self, layer: nn.Module) -> None:
        super().__init__()
        attn = layer.attn
        self.num_heads = attn.num_heads
        self.norm1, self.norm2 = ChannelsLayerNorm(layer.norm1), ChannelsLayerNorm(layer.norm2)
        self.qkv, self.proj = pointwise(attn.qkv), pointwise(attn.proj)
        self.fc1, self.act, self.fc2 = pointwise(layer.mlp[0]), copy.deepcopy(layer.mlp[1]), pointwise(layer.mlp[2])

    def attention(self, x: torch.Tensor) -> torch.Tensor:
        """softmax(QᵀK/√d) per head, with Q, K, V as (dh, N) slices of the qkv map."""
        b, d, gh, gw = x.shape
        dh = d // self.num_heads
        qkv = self.qkv(x).reshape(b, 3, self.num_heads, dh, gh * gw)
        q, k, v = qkv[:, 0], qkv[:, 1], qkv[:, 2]
        weights = torch.softmax(torch.matmul(q.transpose(-2, -1), k) * dh**-0.5, dim=-1)  # (b, heads, N, N)
        return self.proj(torch.matmul(v, weights.transpose(-2, -1)).reshape(b, d, gh, gw))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """x + MHSA(LN(x)), then x + MLP(LN(x)), as the token layer computes it."""
        x = x + self.attention(self.norm1(x))
        return x + self.fc2(self.act(self.fc1(self.norm2(x))))


def to_channels_first_vit(model: nn.Module) -> tuple[nn.Module, int]:
    """A copy of a SenseMapNet whose ViT branch runs channel-first (module docstring), and how many
    transformer layers were converted; models without that branch come back as an unchanged copy, 0."""
    from sensemap_bench.models.sensemapnet import SenseMapNet, TransformerLayer

    model = copy.deepcopy(model).eval()
    if not isinstance(model, SenseMapNet):
        return model, 0
    if not all(isinstance(layer, TransformerLayer) for layer in model.layers):
        raise ValueError("to_channels_first_vit: every layer must be a sensemapnet.TransformerLayer")
    model.layers = nn.ModuleList([ChannelsFirstLayer(layer) for layer in model.layers])
    model.part_norms = nn.ModuleList([ChannelsLayerNorm(norm) for norm in model.part_norms])
    model.channels_first_vit = True
    return model, len(model.layers)


__all__ = ["ChannelsFirstLayer", "ChannelsLayerNorm", "pointwise", "to_channels_first_vit"]
