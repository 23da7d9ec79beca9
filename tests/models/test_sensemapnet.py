from __future__ import annotations

import pytest
import torch

from sensemap_bench.models.sensemapnet import SenseMapNet, param_count
from tests.helpers.models import model_cfg, one_hot_batch


def _level_modules(model: SenseMapNet) -> dict[int, torch.nn.Module]:
    bottom = len(model.widths) - 1
    return {bottom: model.bottleneck, **{i: model.decoders[i] for i in range(bottom)}}


def test_four_parts_feed_four_decoder_scales():
    torch.manual_seed(0)
    # fresh (untouched init, BN running stats (0, 1)); the configured levels and depth, few channels
    model = SenseMapNet(base=4, embed_dim=24, num_heads=2, mlp_dim=48).eval()
    assert model.part_layers == (2, 4, 6, 8)
    assert model.part_levels == (2, 3, 4, 5)  # scales 1/4, 1/8, 1/16, 1/32
    x = one_hot_batch(1, 128, 128, seed=3)
    levels = _level_modules(model)
    seen: dict[int, torch.Tensor] = {}
    hooks = [m.register_forward_hook(lambda _m, _i, out, lvl=lvl: seen.__setitem__(lvl, out.clone()))
             for lvl, m in levels.items()]
    try:
        with torch.no_grad():
            skips = model.encode(x)
            parts = model.transformer_parts(x)
            assert len(parts) == 4 and all(p.shape == (1, 24, 4, 4) for p in parts)
            ref_out = model.decode(skips, parts)
            ref = dict(seen)
            torch.testing.assert_close(ref_out, model(x))
            for k, level in enumerate(model.part_levels):
                zeroed = [torch.zeros_like(p) if j == k else p for j, p in enumerate(parts)]
                out = model.decode(skips, zeroed)
                # Its own scale (1/2**level of the input) changes ...
                assert seen[level].shape[-1] == 128 >> level
                assert not torch.allclose(seen[level], ref[level]), f"part {k} does not reach level {level}"
                # ... the coarser levels, decoded before it, do not: the part enters exactly there.
                for coarser in range(level + 1, len(model.widths)):
                    torch.testing.assert_close(seen[coarser], ref[coarser], rtol=0, atol=0)
                assert (out - ref_out).abs().max() > 1e-3, f"part {k} barely reaches the output"
    finally:
        for h in hooks:
            h.remove()


def test_position_embedding_interpolates_to_any_multiple_of_32():
    torch.manual_seed(0)
    model = SenseMapNet(base=4, img_size=64).eval()
    assert model.pos_embed.shape == (1, 48, 2, 2)  # the embedding follows the base: 12 * 4
    assert model.position_embedding(2, 2) is model.pos_embed  # trained size: used as is
    resized = model.position_embedding(3, 5)
    assert resized.shape == (1, 48, 3, 5)
    with torch.no_grad():
        out = model(one_hot_batch(1, 96, 160))  # non-square, other than img_size
    assert out.shape == (1, 1, 96, 160) and torch.isfinite(out).all()


def test_param_count_depends_on_token_grid_only_through_position_embedding(configured):
    model = configured["sensemapnet"]
    cfg = model_cfg("sensemapnet")
    assert model.count_parameters_at(640, 640) == model.count_parameters() == param_count(cfg, 640)
    with torch.device("meta"):
        small = SenseMapNet(img_size=64).count_parameters()
    assert model.count_parameters_at(64, 64) == param_count(cfg, 64) == small
    assert model.count_parameters() - small == 192 * (400 - 4)
    with pytest.raises(ValueError, match="multiples of 32"):
        model.count_parameters_at(100, 64)


def test_base_sets_conv_widths_and_the_transformer_embedding(configured):
    """Paper Sec. 4.2 (source line 148): base 32 doubles the conv channels *and* the embedding; the
    channel cap (max_width 320) keeps Large's two deepest levels at 320 (Table 5's 39.35 M)."""
    small, large = configured["sensemapnet"], configured["sensemapnet_large"]
    assert small.widths == [16, 32, 64, 128, 256, 256]
    assert large.widths == [32, 64, 128, 256, 320, 320]
    assert (small.embed_dim, large.embed_dim) == (192, 384)
    assert small.layers[0].attn.num_heads == 3 and large.layers[0].attn.num_heads == 6
    assert small.layers[0].mlp[0].out_features == 1152 and large.layers[0].mlp[0].out_features == 2304
    assert large.pos_embed.shape == (1, 384, 20, 20)

    def transformer(m):
        return sum(p.numel() for n, p in m.named_parameters() if n.startswith(("patch", "pos", "layers.")))

    assert transformer(small) == 5_408_448 and transformer(large) == 20_254_080
    assert abs(large.count_parameters() / 39.35e6 - 1) <= 0.03 and large.count_parameters() == 38_759_745
    # without the cap every part would scale: 3.9x the base model, far from the paper's 2.74x
    uncapped = param_count({"_target_": "sensemap_bench.models.sensemapnet.SenseMapNetLarge", "max_width": None})
    assert uncapped / small.count_parameters() > 3.8