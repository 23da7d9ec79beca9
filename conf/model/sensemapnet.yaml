# SenseMapNet (paper's model): conv UNet + ViT branch, base 16 -> 14.44 M params at 640x640 (paper
# Table 5: 14.36 M). The base sets the conv widths and the transformer's embedding (source line 148).
name: sensemapnet
_target_: sensemap_bench.models.sensemapnet.SenseMapNet
in_channels: 3
out_channels: 1
base: 16
width_mults: [1, 2, 4, 8, 16, 16]
convs_per_level: 2
# null = derived from base: embedding 12*base, heads embedding/64, MLP 6*embedding
embed_dim: null
depth: 8
num_heads: null
mlp_dim: null
img_size: 640
# conv widths stop at this many channels (only Large's two deepest levels reach it)
max_width: 320
