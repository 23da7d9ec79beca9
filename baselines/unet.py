"""UNet baseline (Ronneberger et al., 2015) for map prediction.

The paper (Table 5) gives only its size, 43.57 M parameters; the variant is not published. A plain
4-level UNet at 64 channels (two 3×3 conv-BN-ReLU per stage, 64→1024, transposed-conv upsampling)
has 31.04 M. We choose **three** 3×3 convs per *encoder* stage (two per decoder stage): the extra
conv per level is the smallest change to the standard UNet that lands on the paper's figure
(43.60 M, +0.08 %), keeps the classic widths and decoder, and deepens exactly the part that
builds context. Every choice is a constructor argument (``encoder_convs=2`` gives the plain UNet).
No position-dependent parameters: the count is the same at every input size. H and W must be
multiples of ``2**depth`` (16 by default).
"""

from __future__ import annotations

import torch
from torch import nn

from sensemap_bench.models.base import MapPredictor
from sensemap_bench.models.blocks import conv_stack


class UNet(MapPredictor):
    """Encoder–decoder with skip connections; widths ``base·2^i`` for ``i = 0..depth``."""

    def __init__(
        self,
        in_channels: int = 3,
        out_channels: int = 1,
        base: int = 64,
        depth: int = 4,
        encoder_convs: int = 3,
        decoder_convs: int = 2,
    ) -> None:
        super().__init__()
        if depth < 1:
            raise ValueError(f"UNet depth must be >= 1, got {depth}")
        self.in_channels = in_channels
        self.size_multiple = 2**depth
        widths = [base * 2**i for i in range(depth + 1)]
        self.encoders = nn.ModuleList(
            [conv_stack(in_channels if i == 0 else widths[i - 1], widths[i], encoder_convs)
             for i in range(depth + 1)]
        )
        self.pool = nn.MaxPool2d(2)
        self.ups = nn.ModuleList(
            [nn.ConvTranspose2d(widths[i + 1], widths[i], kernel_size=2, stride=2) for i in range(depth)]
        )
        self.decoders = nn.ModuleList(
            [conv_stack(2 * widths[i], widths[i], decoder_convs) for i in range(depth)]
        )
        self.head = nn.Conv2d(widths[0], out_channels, kernel_size=1)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Map a ``(B, C, H, W)`` observation to ``(B, 1, H, W)`` occupancy logits."""
        self.check_input(x)
        skips = []
        for i, enc in enumerate(self.encoders):
            x = enc(x if i == 0 else self.pool(x))
            skips.append(x)
        x = skips.pop()
        for i in reversed(range(len(self.decoders))):
            x = self.decoders[i](torch.cat([self.ups[i](x), skips[i]], dim=1))
        return self.head(x)
