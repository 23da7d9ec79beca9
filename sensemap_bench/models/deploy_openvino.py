"""The ``predictor.backend=openvino`` runtime: the exported ONNX graph compiled by OpenVINO's CPU plugin.

Why a third engine: on CPUs without int8 dot-product instructions (AVX-512 but no VNNI/AMX) the
onnxruntime int8 kernels barely beat fp32, while OpenVINO's oneDNN int8 convolutions (``vpmaddubsw``
based) still run about twice fp32's speed; SenseMapNet at 640² is ~85 % 3×3 convolutions, so int8
there is the fastest form: measured on a 2-core Xeon (AVX-512, no VNNI/AMX), one thread, 640²,
int8 ran 2.7-3.0x faster than torch fp32 eager (wall medians; 2.8x on thread CPU time), fp32 2.0x,
SSIM within 0.0002 of fp32 (benchmarks/onboard.py). On a 2-core AMD EPYC (AVX2 only), where the
plugin's int8 transposed convs and FullyConnected are slow paths, int8 in the sub-pixel and
channel-first graph forms (``predictor.upsampling`` / ``predictor.vit_layout``, chosen there by
``auto``) ran 3.0-3.1x faster than eager at one thread and 3.5-3.8x at two; as trained, 2.5-2.8x.

* fp32: ``INFERENCE_PRECISION_HINT=f32`` set explicitly (the plugin would pick bf16 on its own
  wherever the CPU has bf16 instructions), ``PERFORMANCE_HINT=LATENCY``, one stream, and
  ``INFERENCE_NUM_THREADS`` = the chosen threads (at one thread it runs on the calling thread, so
  thread CPU time measures it).
* bf16: the same with ``INFERENCE_PRECISION_HINT=bf16``; offered by ``auto`` only where
  ``hardware.fast_bf16()`` says it pays.
* int8: NNCF post-training quantisation of the fp32 graph (symmetric int8 weights and activations,
  ranges calibrated on training crops, fast bias correction), saved as OpenVINO IR next to the ONNX
  file and keyed by the crops.
"""

from __future__ import annotations

import hashlib
import logging
import os
import shutil
import tempfile
from pathlib import Path

import numpy as np

from sensemap_bench.models.deploy import BackendError, Runtime, per_item

log = logging.getLogger(__name__)

#: OpenVINO's name for each precision this backend offers (int8 graphs keep f32 for what stays float).
PRECISION_HINT = {"fp32": "f32", "bf16": "bf16", "int8": "f32"}


def import_openvino():
    """``openvino``, or a :class:`BackendError` naming the backend when it is not installed."""
    try:
        import openvino
    except ImportError as exc:
        raise BackendError(f"predictor.backend=openvino: openvino is not installed ({exc}); "
                           "pip install 'sensemap-bench[openvino]', or use predictor.backend=onnxruntime") from None
    return openvino


def import_nncf():
    """``nncf`` (int8 calibration), or a :class:`BackendError` naming the backend and precision."""
    try:
        import nncf
    except ImportError as exc:
        raise BackendError(f"predictor.backend=openvino: precision int8 needs nncf, which is not installed ({exc}); "
                           "pip install 'sensemap-bench[openvino]', or use predictor.precision=fp32") from None
    return nncf


def compile_config(precision: str, threads: int) -> dict[str, str | int]:
    """CPU plugin properties for one latency-bound stream of ``threads`` threads at ``precision``."""
    return {"PERFORMANCE_HINT": "LATENCY", "NUM_STREAMS": 1, "INFERENCE_NUM_THREADS": int(threads),
            "INFERENCE_PRECISION_HINT": PRECISION_HINT[precision]}


class OpenVinoRuntime(Runtime):
    """A compiled OpenVINO model of an ONNX (fp32/bf16) or IR (int8) file; batch items run one at a time
    (the graph is exported for batch 1, as the robot runs it)."""

    def __init__(self, path: Path, size: tuple[int, int], precision: str, threads: int):
        ov = import_openvino()
        self.backend, self.precision, self.threads, self.input_size = "openvino", precision, threads, size
        self.path = Path(path)
        core = ov.Core()
        self.compiled = core.compile_model(str(path), "CPU", compile_config(precision, threads))
        self.request = self.compiled.create_infer_request()
        self.output = self.compiled.output(0)

    def _one(self, x: np.ndarray) -> np.ndarray:
        return np.array(self.request.infer({0: x})[self.output], dtype=np.float32, copy=True)

    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Logits for the batch ``x``, one item at a time."""
        return per_item(self._one, x)


def quantised_ir(fp32_path: Path, crops: np.ndarray) -> Path:
    """NNCF int8 version of an exported ONNX graph as OpenVINO IR (``.xml`` + ``.bin``), ranges calibrated
    on ``crops`` (N, 3, H, W); cached next to the fp32 file, keyed by the crops too. The pair is written
    in a scratch folder and moved into place weights first, so a present ``.xml`` always has its ``.bin``."""
    ov = import_openvino()
    nncf = import_nncf()
    if crops.ndim != 4 or len(crops) == 0:
        raise BackendError(f"predictor.precision=int8: calibration needs (N, 3, H, W) crops, got {crops.shape}")
    crops = np.ascontiguousarray(crops, dtype=np.float32)
    digest = hashlib.sha256(crops.tobytes()).hexdigest()[:12]
    dest = fp32_path.with_name(fp32_path.name.replace("-fp32.onnx", f"-ov-int8-{digest}.xml"))
    if dest.is_file():
        return dest
    model = ov.Core().read_model(str(fp32_path))
    quantised = nncf.quantize(model, nncf.Dataset([c[None] for c in crops]), subset_size=len(crops),
                              preset=nncf.QuantizationPreset.PERFORMANCE)
    tmp = Path(tempfile.mkdtemp(prefix=f".{dest.stem}.", dir=dest.parent))
    try:
        ov.save_model(quantised, str(tmp / "model.xml"), compress_to_fp16=False)  # float parts stay fp32
        os.replace(tmp / "model.bin", dest.with_suffix(".bin"))
        os.replace(tmp / "model.xml", dest)
    finally:
        shutil.rmtree(tmp, ignore_errors=True)
    log.info("openvino int8 graph calibrated on %d crops: %s", len(crops), dest)
    return dest


__all__ = ["OpenVinoRuntime", "compile_config", "import_nncf", "import_openvino", "quantised_ir"]
