# How a trained model runs for the explorer (task=explore) and task=evaluate; the deployed form is what
# both time (sensemap_bench/models/deploy.py). `predictor=onnxruntime` or `predictor.backend=onnxruntime`
# (likewise openvino).
#
# Which trained model the SenseMap explorers plan with (explorer.predictor reads these three): here, at
# the top, so that one sweep over explorers can set them, `-m explorer=frontier,sensemap,sensemap_safe
# predictor.oracle=true` (Hydra composes a multirun's first config with the default explorer, frontier,
# which has no predictor node; frontier ignores them). `explorer.predictor.<key>=` still works for one run.
# an MLflow training run id, or a checkpoint file; both null = the newest fitting training run
run_id: null
checkpoint: null
# true: the ground truth as the model (perfect predictor; an upper bound)
oracle: false
backend: torch
# auto | fp32 | bf16 (torch, openvino) | int8 (onnxruntime: static QDQ; openvino: NNCF; both calibrated
# on training crops); auto: bf16 on torch/openvino where hardware.fast_bf16() says it pays, else fp32
# (int8 by auto only where deploy.INT8_AUTO records it measured faster and as good, which no CPU measured
# here has earned; on openvino never, since it needs calibration crops: openvino int8, the fastest form
# on a CPU without VNNI, is chosen explicitly, its quality price is benchmarks/onboard.py `ssim_delta`)
precision: auto
# intra-op threads; null = the usable cores shared out over the parallel workers
threads: null
# int8: training crops that calibrate the activation ranges, and where to read them when the model comes
# without its run (a dataset folder); by run id they come from the run's own dataset
calibration_crops: 32
calibration_root: null
# how the 2x2 stride-2 transposed convolutions run: transposed (as trained) | subpixel (1x1 conv +
# depth-to-space, the same function) | auto: subpixel for openvino int8 on CPUs without AVX-512 when, at
# the input size, OpenVINO would run some of them in fp32 (640: yes, 64: no); else transposed
# (sensemap_bench/models/subpixel.py)
upsampling: auto
# the layout SenseMapNet's transformer runs in: tokens (as trained) | channels (linear layers as 1x1 convs
# on the token grid, the same function) | auto: channels for openvino int8 on CPUs without VNNI/AMX, where
# OpenVINO's int8 linear layers are a slow legacy GEMM; else tokens (sensemap_bench/models/vit_channels_first.py)
vit_layout: auto
