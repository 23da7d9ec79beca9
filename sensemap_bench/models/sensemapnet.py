"""SenseMapNet: the paper's dual-branch map predictor (a conv UNet and a ViT branch feeding its decoder).

The paper publishes no code; this is our reconstruction, sized to its Table 5 (14.36 M at base 16,
39.35 M at base 32, at 640×640 input). The base value sets both the conv channels and the
transformer's embedding dimension (paper Sec. 4.2, source line 148), so ``base`` alone scales the
model: embedding ``12·base`` (192 / 384), 64-dimensional heads (3 / 6), MLP ``6·embedding``
(1152 / 2304): the ViT branch keeps its shape and grows ~4× with its width, as the conv layers do.

Design choice for the size (the paper gives the totals only): scaling everything with ``base``
would make Large 3.9× the base model (56.4 M), while the paper's ratio is 39.35/14.36 = 2.74. What
closes the gap is a channel cap, ``max_width`` = 320: the conv widths ``base·mults`` stop at 320
channels, which only the two deepest levels of Large reach (512 → 320 at 1/16 and 1/32; base 16
tops out at 256 and is untouched). The deep levels are where most parameters sit (a 3×3 conv at 512
channels is 2.4 M) and where the maps are smallest (20×20 at 640 px), so the cap costs little
capacity per pixel while the transformer, which sees those scales globally, doubles in width.
Ours: 14.44 M (+0.6 %) and 38.76 M (−1.5 %); the ViT branch (patch embedding, position embeddings,
layers) is 5.41 M and 20.25 M.

Design (all constructor arguments):

* **Conv branch** — a UNet with six levels, widths ``min(base·(1, 2, 4, 8, 16, 16), max_width)``
  at scales 1, 1/2 … 1/32; two 3×3 conv-BN-ReLU per level, max-pool down, 2×2 transposed-conv up.
* **ViT branch** — the input is cut into non-overlapping 32×32 patches (the patch equals the
  bottleneck stride, 400 tokens at 640×640), linearly projected to the embedding (192 at base 16),
  given learned position embeddings and passed through 8 pre-norm Transformer layers (3 heads,
  MLP 1152 at base 16; attention by ``F.scaled_dot_product_attention``).
* **Four parts** — as in UNETR, the token states after layers 2, 4, 6, 8 (each layer-normed) are the
  four equal parts. Reshaped to a 1/32 feature map, the deepest part enters the bottleneck through a
  3×3 conv-BN-ReLU (mixing neighbouring tokens); the others are raised by their own stacks of
  1, 2, 3 transposed convs (2×2 stride 2, BN,
  ReLU; each lands on the width of the level it reaches) to 1/16, 1/8 and 1/4. At each of those four
  levels the part is concatenated with the conv skip connection and the upsampled decoder state; the
  1/2 and full-resolution levels get the global context through the decoder path.
* **Head** — 1×1 conv to one logit per cell.

Sizes: H and W must be multiples of 32 (``size_multiple``). The position embedding is a learned grid
for ``img_size`` (640 → 20×20 tokens, part of the parameter count); other sizes bicubically
interpolate it to their token grid at run time (as ViT fine-tuning at a new resolution does), so one
checkpoint serves every multiple of 32. ``param_count(cfg, size)`` counts parameters for a given
``img_size`` on the meta device, without allocating weights or activations.
"""

from __future__ import annotations

from collections.abc import Mapping, Sequence
from typing import Any

import torch
import torch.nn.functional as F
from torch import nn

from sensemap_bench.models.base import MapPredictor
from sensemap_bench.models.blocks import ConvBNReLU, UpConv, conv_stack


class Attention(nn.Module):
    """Multi-head self-attention; ``fused`` picks ``F.scaled_dot_product_attention`` (fast path, one
    kernel) over the explicit softmax(QKᵀ/√d)V, which is kept for the benchmark's ablation."""

    fused: bool = True

    def __init__(self, dim: int, num_heads: int) -> None:
        super().__init__()
        if dim % num_heads:
            raise ValueError(f"embed_dim {dim} must be divisible by num_heads {num_heads}")
        self.num_heads = num_heads
        self.qkv = nn.Linear(dim, 3 * dim)
        self.proj = nn.Linear(dim, dim)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        b, n, d = x.shape
        qkv = self.qkv(x).reshape(b, n, 3, self.num_heads, d // self.num_heads).permute(2, 0, 3, 1, 4)
        q, k, v = qkv[0], qkv[1], qkv[2]
        if self.fused:
            out = F.scaled_dot_product_attention(q, k, v)
        else:
            out = torch.softmax(q @ k.transpose(-2, -1) * q.shape[-1] ** -0.5, dim=-1) @ v
        return self.proj(out.transpose(1, 2).reshape(b, n, d))


class TransformerLayer(nn.Module):
    """Pre-norm ViT encoder layer: x + MHSA(LN(x)), then x + MLP(LN(x)) with GELU."""

    def __init__(self, dim: int, num_heads: int, mlp_dim: int) -> None:
        super().__init__()
        self.norm1 = nn.LayerNorm(dim)
        self.attn = Attention(dim, num_heads)
        self.norm2 = nn.LayerNorm(dim)
        self.mlp = nn.Sequential(nn.Linear(dim, mlp_dim), nn.GELU(), nn.Linear(mlp_dim, dim))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        x = x + self.attn(self.norm1(x))
        return x + self.mlp(self.norm2(x))


#: The ViT branch's sizes per unit of ``base`` (base 16: embedding 192, 3 heads, MLP 1152).
EMBED_PER_BASE = 12
HEAD_DIM = 64
MLP_RATIO = 6


class SenseMapNet(MapPredictor):
    """Dual-branch UNet + ViT map predictor; ``base`` scales the conv widths and the embedding (16 here,
    32 for Large). ``embed_dim``/``num_heads``/``mlp_dim`` ``None`` = derived from ``base``
    (12·base, embed/64, 6·embed); ``max_width`` caps the conv widths (``None``: no cap)."""

    #: the ViT branch's layers work on B×D×gh×gw maps (set by ``vit_channels_first.to_channels_first_vit``)
    channels_first_vit: bool = False

    def __init__(
        self,
        in_channels: int = 3,
        out_channels: int = 1,
        base: int = 16,
        width_mults: Sequence[int] = (1, 2, 4, 8, 16, 16),
        convs_per_level: int = 2,
        embed_dim: int | None = None,
        depth: int = 8,
        num_heads: int | None = None,
        mlp_dim: int | None = None,
        img_size: int = 640,
        max_width: int | None = 320,
    ) -> None:
        super().__init__()
        embed_dim = int(embed_dim or EMBED_PER_BASE * base)
        num_heads = int(num_heads or max(1, embed_dim // HEAD_DIM))
        mlp_dim = int(mlp_dim or MLP_RATIO * embed_dim)
        self.embed_dim = embed_dim
        n_levels = len(width_mults)
        if n_levels < 5:
            raise ValueError(f"SenseMapNet needs >= 5 conv levels (4 transformer scales), got {n_levels}")
        if depth % 4:
            raise ValueError(f"SenseMapNet depth must split into four equal parts, got {depth}")
        self.in_channels = in_channels
        self.patch_size = 2 ** (n_levels - 1)
        self.size_multiple = self.patch_size
        if img_size % self.patch_size:
            raise ValueError(f"SenseMapNet img_size must be a multiple of {self.patch_size}, got {img_size}")
        self.img_size = img_size
        w = [min(base * m, max_width) if max_width else base * m for m in width_mults]
        self.widths = w
        bottom = n_levels - 1

        # Conv encoder.
        self.encoders = nn.ModuleList(
            [conv_stack(in_channels if i == 0 else w[i - 1], w[i], convs_per_level) for i in range(n_levels)]
        )
        self.pool = nn.MaxPool2d(2)

        # ViT branch.
        grid = img_size // self.patch_size
        self.patch_embed = nn.Conv2d(in_channels, embed_dim, self.patch_size, stride=self.patch_size)
        self.pos_embed = nn.Parameter(torch.zeros(1, embed_dim, grid, grid))
        nn.init.trunc_normal_(self.pos_embed, std=0.02)
        self.layers = nn.ModuleList([TransformerLayer(embed_dim, num_heads, mlp_dim) for _ in range(depth)])
        #: 1-based transformer layers whose outputs are the four parts, shallow to deep.
        self.part_layers = tuple(depth // 4 * k for k in range(1, 5))
        #: conv level each part feeds (same order): the deepest part goes to the bottleneck.
        self.part_levels = tuple(range(bottom - 3, bottom + 1))
        self.part_norms = nn.ModuleList([nn.LayerNorm(embed_dim) for _ in range(4)])
        projs = []
        for level in self.part_levels:
            n_up = bottom - level
            if n_up == 0:
                projs.append(ConvBNReLU(embed_dim, w[level], kernel_size=3))
            else:
                ch = [embed_dim] + [w[bottom - j] for j in range(1, n_up + 1)]
                projs.append(nn.Sequential(*[UpConv(ch[j], ch[j + 1]) for j in range(n_up)]))
        self.part_projs = nn.ModuleList(projs)

        # Conv decoder: level i concatenates [upsampled decoder state, skip, (transformer part)].
        self.bottleneck = conv_stack(2 * w[bottom], w[bottom], convs_per_level)
        self.ups = nn.ModuleList([UpConv(w[i + 1], w[i]) for i in range(bottom)])
        self.decoders = nn.ModuleList(
            [conv_stack((3 if i in self.part_levels else 2) * w[i], w[i], convs_per_level) for i in range(bottom)]
        )
        self.head = nn.Conv2d(w[0], out_channels, kernel_size=1)
        for m in self.modules():
            if m is not self.patch_embed:  # a linear projection: PyTorch's default suits it
                _init_weights(m)

    def count_parameters_at(self, h: int, w: int) -> int:
        """Count with the position-embedding grid an H×W ``img_size`` would have (one D-vector per token)."""
        if h % self.patch_size or w % self.patch_size:
            raise ValueError(f"SenseMapNet needs H and W to be multiples of {self.patch_size}, got {h}×{w}")
        tokens = (h // self.patch_size) * (w // self.patch_size)
        return self.count_parameters() - self.pos_embed.numel() + self.pos_embed.shape[1] * tokens

    # -- branches -----------------------------------------------------------------------------------
    def encode(self, x: torch.Tensor) -> list[torch.Tensor]:
        """Conv-branch features at every level (scale 1, 1/2, …, 1/32)."""
        skips = []
        for i, enc in enumerate(self.encoders):
            x = enc(x if i == 0 else self.pool(x))
            skips.append(x)
        return skips

    def position_embedding(self, gh: int, gw: int) -> torch.Tensor:
        """Position embeddings for a gh×gw token grid: the learned grid, bicubically resized if needed."""
        pos = self.pos_embed
        if pos.shape[-2:] != (gh, gw):
            pos = F.interpolate(pos, size=(gh, gw), mode="bicubic", align_corners=False)
        return pos

    def transformer_parts(self, x: torch.Tensor) -> list[torch.Tensor]:
        """The four parts as B×D×H/32×W/32 maps (after layers 2, 4, 6, 8), shallow to deep. The layers
        see B×N×D tokens, or B×D×gh×gw maps where ``channels_first_vit`` (a deployed form,
        ``vit_channels_first.py``)."""
        t = self.patch_embed(x)
        b, d, gh, gw = t.shape
        t = t + self.position_embedding(gh, gw).to(t.dtype)
        if not self.channels_first_vit:
            t = t.flatten(2).transpose(1, 2)
        parts = []
        k = 0
        for i, layer in enumerate(self.layers, start=1):
            t = layer(t)
            if i == self.part_layers[k]:
                p = self.part_norms[k](t)
                parts.append(p if self.channels_first_vit else p.transpose(1, 2).reshape(b, d, gh, gw))
                k += 1
        return parts

    def decode(self, skips: list[torch.Tensor], parts: list[torch.Tensor]) -> torch.Tensor:
        """Decode the UNet ``skips``, concatenating the projected ViT ``parts`` at their levels; returns the
        logits."""
        context = {lvl: proj(p) for lvl, proj, p in zip(self.part_levels, self.part_projs, parts)}
        bottom = len(skips) - 1
        y = self.bottleneck(torch.cat([skips[bottom], context[bottom]], dim=1))
        for i in reversed(range(bottom)):
            feats = [self.ups[i](y), skips[i]]
            if i in context:
                feats.append(context[i])
            y = self.decoders[i](torch.cat(feats, dim=1))
        return self.head(y)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Map a ``(B, C, H, W)`` observation to ``(B, 1, H, W)`` occupancy logits."""
        self.check_input(x)
        return self.decode(self.encode(x), self.transformer_parts(x))


def _init_weights(m: nn.Module) -> None:
    """He init for the ReLU convs (PyTorch's default shrinks activations ~3× per layer, so at init the
    deep parts would barely reach the output through ~14 conv levels); ViT's truncated normal for the
    transformer's linear layers."""
    if isinstance(m, (nn.Conv2d, nn.ConvTranspose2d)):
        nn.init.kaiming_normal_(m.weight, mode="fan_in", nonlinearity="relu")
        if m.bias is not None:
            nn.init.zeros_(m.bias)
    elif isinstance(m, nn.Linear):
        nn.init.trunc_normal_(m.weight, std=0.02)
        nn.init.zeros_(m.bias)


class SenseMapNetLarge(SenseMapNet):
    """SenseMapNet at base 32 (paper: 39.35 M parameters): conv widths and embedding both doubled,
    the two deepest levels capped at ``max_width`` (see the module docstring)."""

    def __init__(self, base: int = 32, **kwargs: Any) -> None:
        super().__init__(base=base, **kwargs)


def param_count(cfg: Mapping[str, Any], size: int = 640) -> int:
    """Parameter count of the SenseMapNet described by ``cfg`` (constructor kwargs, optionally with
    ``_target_``/``name``) built for ``size``×``size`` input; uses the meta device, so no memory."""
    from hydra.utils import get_class

    cfg = dict(cfg)
    kwargs = {k: v for k, v in cfg.items() if k not in ("_target_", "name")}
    cls = get_class(cfg["_target_"]) if "_target_" in cfg else SenseMapNet
    if not (isinstance(cls, type) and issubclass(cls, SenseMapNet)):
        raise TypeError(f"param_count: _target_ {cfg['_target_']} is not a SenseMapNet class")
    with torch.device("meta"):
        model = cls(**{**kwargs, "img_size": size})
    return model.count_parameters()


__all__ = ["SenseMapNet", "SenseMapNetLarge", "param_count"]
