# SenseMapNetLarge: base 32 sets the conv widths and the transformer's embedding (paper Sec. 4.2,
# source line 148): embedding 384, 6 heads, MLP 2304; the two deepest conv levels capped at
# max_width 320 -> 38.76 M params at 640x640 (paper Table 5: 39.35 M; design: models/sensemapnet.py).
name: sensemapnet_large
_target_: sensemap_bench.models.sensemapnet.SenseMapNetLarge
in_channels: 3
out_channels: 1
base: 32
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
