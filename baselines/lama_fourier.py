"""LaMa-Fourier baseline: the Fast-Fourier-Convolution ResNet generator of LaMa (Suvorov et al., WACV
2022), configuration ``ffc_resnet_075`` ("lama-fourier"), adapted to 3 inputs and 1 output, and the
PatchGAN discriminator of its adversarial training protocol.

Generator (rebuilt from the paper's description, not copied):

* stem: reflection pad 3 + 7×7 conv 3→64, BN, ReLU (purely local);
* three stride-2 3×3 downsamplings 64→128→256→512 with reflect padding; the last one already splits
  its output into 25 % local (128) and 75 % global (384) channels;
* nine FFC residual blocks at 1/8 resolution, each two FFC-BN-ReLU layers with 75 % of the channels
  global. An FFC has four paths: local→local, local→global, global→local 3×3 convs and a
  global→global *spectral transform* (1×1 conv halving channels, a Fourier unit — real 2-D FFT with
  orthonormal scaling, 1×1 conv + BN + ReLU on the stacked real/imaginary parts, inverse FFT — and a
  1×1 conv back), which gives every block an image-wide receptive field; no local Fourier unit
  (``enable_lfu: False``);
* local and global channels concatenated, three 3×3 stride-2 transposed convs 512→256→128→64
  (BN, ReLU), reflection pad 3 + 7×7 conv 64→1.

LaMa ends with a sigmoid; here ``forward`` returns the logits (the ``MapPredictor`` contract) and
``predict_proba`` applies the sigmoid. 27.04 M parameters (paper Table 5: 27.04 M), independent of
input size. H and W must be multiples of 8 (three stride-2 levels, transposed convs restore the size).

The FFTs are written with real tensors at the module boundary (``view_as_real``) so the model exports
to ONNX (DFT operator) and runs under onnxruntime.
"""

from __future__ import annotations

import torch
from torch import nn

from sensemap_bench.models.base import MapPredictor
from sensemap_bench.models.inference import ConvReLU, fold_into_sum

Pair = tuple[torch.Tensor, torch.Tensor | None]


class FourierUnit(nn.Module):
    """Pointwise conv in the frequency domain: every output pixel depends on the whole input."""

    def __init__(self, channels: int) -> None:
        super().__init__()
        self.conv = nn.Conv2d(2 * channels, 2 * channels, kernel_size=1, bias=False)
        self.bn = nn.BatchNorm2d(2 * channels)
        self.act = nn.ReLU(inplace=True)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Convolve in the frequency domain: rFFT of ``x``, a 1x1 conv over real and imaginary parts, inverse
        FFT back to ``x``'s shape."""
        b, c, h, w = x.shape
        # rfft in fp32: bf16 FFTs are not supported on CPU and lose too much precision anyway.
        spec = torch.fft.rfftn(x.float(), dim=(-2, -1), norm="ortho")
        f = torch.view_as_real(spec)  # b, c, h, w//2+1, 2
        wf = f.shape[3]
        f = f.permute(0, 1, 4, 2, 3).reshape(b, 2 * c, h, wf)  # channels (c0 re, c0 im, c1 re, ...)
        f = self.act(self.bn(self.conv(f)))
        f = f.float().reshape(b, c, 2, h, wf).permute(0, 1, 3, 4, 2).contiguous()
        out = torch.fft.irfftn(torch.view_as_complex(f), s=(h, w), dim=(-2, -1), norm="ortho")
        return out.to(x.dtype)

    def fold_batchnorm_(self, fuse_relu: bool) -> None:
        """Inference preparation (``sensemap_bench.models.inference.fold_batchnorm``): BN into the 1×1
        conv, and with ``fuse_relu`` conv + ReLU as one ``ConvReLU`` kernel."""
        if isinstance(self.bn, nn.BatchNorm2d):
            fold_into_sum(self.bn, [self.conv])
            self.bn = nn.Identity()
        if fuse_relu and isinstance(self.conv, nn.Conv2d):
            self.conv, self.act = ConvReLU(self.conv), nn.Identity()


class SpectralTransform(nn.Module):
    """Global→global path of an FFC: 1×1 conv to half width, Fourier unit (residual), 1×1 conv back."""

    def __init__(self, c_in: int, c_out: int) -> None:
        super().__init__()
        half = c_out // 2
        self.conv1 = nn.Sequential(
            nn.Conv2d(c_in, half, kernel_size=1, bias=False), nn.BatchNorm2d(half), nn.ReLU(inplace=True)
        )
        self.fu = FourierUnit(half)
        self.conv2 = nn.Conv2d(half, c_out, kernel_size=1, bias=False)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Reduce channels, apply the global Fourier unit with a residual, and project back."""
        x = self.conv1(x)
        return self.conv2(x + self.fu(x))


class FFCBNAct(nn.Module):
    """Fast Fourier convolution on a (local, global) channel split, then BN + activation per part.

    ``ratio_in``/``ratio_out`` are the global fractions of input/output channels; paths whose input
    or output part is empty are absent (ratio 0 makes this a plain conv).
    """

    def __init__(
        self,
        c_in: int,
        c_out: int,
        kernel_size: int,
        ratio_in: float,
        ratio_out: float,
        stride: int = 1,
        padding: int = 0,
        act: bool = True,
    ) -> None:
        super().__init__()
        in_g = int(c_in * ratio_in)
        in_l = c_in - in_g
        out_g = int(c_out * ratio_out)
        out_l = c_out - out_g
        self.in_g, self.out_g = in_g, out_g

        def conv(ci: int, co: int) -> nn.Module | None:
            if ci == 0 or co == 0:
                return None
            return nn.Conv2d(ci, co, kernel_size, stride, padding, bias=False, padding_mode="reflect")

        self.l2l = conv(in_l, out_l)
        self.l2g = conv(in_l, out_g)
        self.g2l = conv(in_g, out_l)
        if in_g and out_g:
            if stride != 1:
                raise ValueError("FFCBNAct: a strided global→global path is not part of ffc_resnet_075")
            self.g2g: nn.Module | None = SpectralTransform(in_g, out_g)
        else:
            self.g2g = None
        self.bn_l = nn.BatchNorm2d(out_l) if out_l else None
        self.bn_g = nn.BatchNorm2d(out_g) if out_g else None
        self.act = nn.ReLU(inplace=True) if act else nn.Identity()

    def forward(self, x: Pair) -> Pair:
        """Mix the (local, global) pair through the four local/global paths; returns the new pair."""
        x_l, x_g = x
        out_l = out_g = None
        if self.bn_l is not None:
            out_l = self.l2l(x_l)
            if self.g2l is not None and x_g is not None:
                out_l = out_l + self.g2l(x_g)
            out_l = self.act(self.bn_l(out_l))
        if self.bn_g is not None:
            out_g = self.l2g(x_l)
            if self.g2g is not None and x_g is not None:
                out_g = out_g + self.g2g(x_g)
            out_g = self.act(self.bn_g(out_g))
        return out_l, out_g

    def fold_batchnorm_(self, fuse_relu: bool) -> None:
        """Inference preparation (``sensemap_bench.models.inference.fold_batchnorm``): each part's BN
        acts on a sum of paths (local: l2l + g2l; global: l2g + the spectral transform, whose last op
        is a 1×1 conv), so it folds into every conv of that sum. The ReLU follows the sum: no fusion."""
        if isinstance(self.bn_l, nn.BatchNorm2d):
            fold_into_sum(self.bn_l, [c for c in (self.l2l, self.g2l) if c is not None])
            self.bn_l = nn.Identity()
        if isinstance(self.bn_g, nn.BatchNorm2d):
            last = [self.g2g.conv2] if self.g2g is not None else []
            fold_into_sum(self.bn_g, [c for c in (self.l2g,) if c is not None] + last)
            self.bn_g = nn.Identity()


class FFCResBlock(nn.Module):
    """Two FFC-BN-ReLU layers with identity shortcuts on both parts."""

    def __init__(self, dim: int, ratio: float) -> None:
        super().__init__()
        self.conv1 = FFCBNAct(dim, dim, 3, ratio, ratio, padding=1)
        self.conv2 = FFCBNAct(dim, dim, 3, ratio, ratio, padding=1)

    def forward(self, x: Pair) -> Pair:
        """Two FFC layers with a residual on each half of the (local, global) pair."""
        y_l, y_g = self.conv2(self.conv1(x))
        return x[0] + y_l, x[1] + y_g


class LamaFourier(MapPredictor):
    """LaMa ``ffc_resnet_075`` generator with ``in_channels`` inputs and one logit output."""

    def __init__(
        self,
        in_channels: int = 3,
        out_channels: int = 1,
        ngf: int = 64,
        n_downsampling: int = 3,
        n_blocks: int = 9,
        ratio_global: float = 0.75,
        max_features: int = 1024,
    ) -> None:
        super().__init__()
        self.in_channels = in_channels
        self.size_multiple = 2**n_downsampling
        self.stem_pad = nn.ReflectionPad2d(3)
        self.stem_conv = FFCBNAct(in_channels, ngf, 7, 0.0, 0.0)
        downs = []
        for i in range(n_downsampling):
            c_in = min(max_features, ngf * 2**i)
            c_out = min(max_features, ngf * 2 ** (i + 1))
            r_out = ratio_global if i == n_downsampling - 1 else 0.0
            downs.append(FFCBNAct(c_in, c_out, 3, 0.0, r_out, stride=2, padding=1))
        self.downs = nn.ModuleList(downs)
        dim = min(max_features, ngf * 2**n_downsampling)
        self.blocks = nn.ModuleList([FFCResBlock(dim, ratio_global) for _ in range(n_blocks)])
        ups: list[nn.Module] = []
        for i in range(n_downsampling):
            c_in = min(max_features, ngf * 2 ** (n_downsampling - i))
            c_out = min(max_features, ngf * 2 ** (n_downsampling - i - 1))
            ups += [
                nn.ConvTranspose2d(c_in, c_out, 3, stride=2, padding=1, output_padding=1),
                nn.BatchNorm2d(c_out),
                nn.ReLU(inplace=True),
            ]
        self.ups = nn.Sequential(*ups)
        self.head = nn.Sequential(nn.ReflectionPad2d(3), nn.Conv2d(ngf, out_channels, 7))

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Map a ``(B, C, H, W)`` observation to ``(B, 1, H, W)`` occupancy logits."""
        self.check_input(x)
        h: Pair = self.stem_conv((self.stem_pad(x), None))
        for down in self.downs:
            h = down(h)
        for block in self.blocks:
            h = block(h)
        feats = torch.cat([t for t in h if t is not None], dim=1)
        return self.head(self.ups(feats))


class PatchDiscriminator(nn.Module):
    """PatchGAN discriminator of LaMa's training (pix2pixHD ``NLayerDiscriminator``, ndf 64, 4 layers).

    4×4 convs: one stride-2 conv with LeakyReLU, ``n_layers - 1`` stride-2 conv-BN-LeakyReLU,
    one stride-1 conv-BN-LeakyReLU, a stride-1 conv to one logit per patch. ``forward`` returns
    ``(logits map, [intermediate activations])``: the activations feed LaMa's feature-matching loss.
    ``in_channels`` is 1 for an occupancy-probability map, 4 to condition on the 3-channel observation.
    """

    def __init__(self, in_channels: int = 1, ndf: int = 64, n_layers: int = 4, max_features: int = 512):
        super().__init__()
        if n_layers < 1:
            raise ValueError(f"PatchDiscriminator needs n_layers >= 1, got {n_layers}")
        self.in_channels = in_channels
        k, p = 4, 2
        stages: list[nn.Module] = [
            nn.Sequential(nn.Conv2d(in_channels, ndf, k, 2, p), nn.LeakyReLU(0.2, inplace=True))
        ]
        nf = ndf
        for i in range(1, n_layers + 1):
            nf_prev, nf = nf, min(nf * 2, max_features)
            stride = 2 if i < n_layers else 1
            stages.append(
                nn.Sequential(
                    nn.Conv2d(nf_prev, nf, k, stride, p), nn.BatchNorm2d(nf), nn.LeakyReLU(0.2, inplace=True)
                )
            )
        self.stages = nn.ModuleList(stages)
        self.out = nn.Conv2d(nf, 1, k, 1, p)

    def forward(self, x: torch.Tensor) -> tuple[torch.Tensor, list[torch.Tensor]]:
        """Score a ``(B, C, H, W)`` map; returns patch logits and the per-layer features used by the feature-
        matching loss."""
        if x.ndim != 4 or x.shape[1] != self.in_channels:
            raise ValueError(
                f"PatchDiscriminator expects input B×{self.in_channels}×H×W, got {tuple(x.shape)}"
            )
        feats = []
        for stage in self.stages:
            x = stage(x)
            feats.append(x)
        return self.out(x), feats
