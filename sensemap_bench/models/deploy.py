"""A trained model in its deployed form: the backend, precision and thread count a robot would run it
with (``predictor.backend`` / ``predictor.precision`` / ``predictor.threads``).

Backends:

* ``torch``: ``prepare_for_inference`` (BN folded, conv + ReLU fused, channels_last) under
  ``inference_mode``; ``bf16`` is autocast. ``auto`` = bf16 where ``hardware.fast_bf16()`` says it
  pays, else fp32.
* ``onnxruntime``: the model exported to ONNX (``export.export_onnx``, batch 1, one input size) and run
  by onnxruntime's CPU provider with all graph optimisations. ``int8`` is static QDQ quantisation
  (per-channel int8 weights, uint8 activations, min/max ranges calibrated on training crops).
* ``openvino``: the same ONNX file compiled by OpenVINO's CPU plugin (``deploy_openvino``); ``int8``
  is NNCF post-training quantisation calibrated on training crops, ``bf16`` only where
  ``hardware.fast_bf16()``; ``auto`` = bf16 there, else fp32.

``predictor.upsampling``: ``transposed`` runs the 2×2 stride-2 transposed convolutions as they are,
``subpixel`` as a 1×1 conv + depth-to-space (``subpixel.to_subpixel``: the same function, another graph);
``auto`` = subpixel for openvino int8 on CPUs without AVX-512 (``hardware.avx512_core()``) when, at
the deployed input size, some transposed conv is over the plugin's int8 limit and would run in fp32
(measured on a 2-core AMD EPYC, AVX2, one thread, int8 SenseMapNet: 640² 603 -> 542 ms; at 64², where
none is over it, the extra shuffles cost 7.2 -> 7.7 ms); else transposed (on the AVX-512 Xeon, where
the plugin runs them in int8, the CRD-ordered sub-pixel form measured slower).

``predictor.vit_layout``: ``tokens`` runs SenseMapNet's transformer on B×N×D tokens as trained,
``channels`` on B×D×gh×gw maps with its linear layers as 1×1 convs (``vit_channels_first``: the same
function); ``auto`` = channels for openvino int8 on CPUs without int8 dot-product instructions, where
the plugin's int8 FullyConnected is a legacy GEMM at under half its 1×1 int8 conv speed (same AMD
machine: the branch's linear layers 85 -> 30 ms), else tokens.

``auto`` picks int8 only where :data:`INT8_AUTO` says the benchmark measured it faster *and* as good
(``benchmarks/onboard.py``); bf16 on onnxruntime is not offered (no bf16 CPU kernels for convs). On
openvino int8 is chosen explicitly (``predictor.precision=int8``): it needs calibration crops.

Exports and quantised graphs are cached on disk (``$SENSEMAP_CACHE/deploy``, keyed by the weights,
the input size, the precision and the calibration crops), so the explorer's worker processes and
repeated runs pay the export once. A backend that cannot be used fails with :class:`BackendError`,
whose message starts with the setting (``predictor.backend=openvino: ...``).
"""

from __future__ import annotations

import abc
import contextlib
import hashlib
import logging
import os
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import torch
from torch import nn

log = logging.getLogger(__name__)

BACKENDS = ("torch", "onnxruntime", "openvino")
PRECISIONS = ("auto", "fp32", "bf16", "int8")
UPSAMPLING = ("auto", "transposed", "subpixel")
VIT_LAYOUTS = ("auto", "tokens", "channels")
SUPPORTED = {"torch": ("fp32", "bf16"), "onnxruntime": ("fp32", "int8"), "openvino": ("fp32", "bf16", "int8")}
#: ``auto`` on onnxruntime picks int8 (on CPUs with int8 dot-product instructions) when this is true.
#: False: measured only on a CPU without them (2-core Xeon, AVX-512, no VNNI/AMX), where static int8
#: was 1.15x faster than fp32 at 640² but slower at 64² (benchmarks/onboard.py); ``precision=int8`` opts in.
INT8_AUTO = False
#: CPU flags with int8 dot-product instructions (where int8 GEMMs run several times fp32's speed).
INT8_FLAGS = ("avx512_vnni", "avx_vnni", "amx_int8")


class BackendError(RuntimeError):
    """The chosen backend cannot run this model here; the message names the backend."""


@dataclass(frozen=True)
class DeploySettings:
    """How the deployed model runs (``conf/predictor/``)."""

    backend: str = "torch"
    precision: str = "auto"
    #: intra-op threads; None = the usable cores shared out over ``workers`` processes
    threads: int | None = None
    workers: int = 1
    #: int8: how many training crops calibrate the activation ranges
    calibration_crops: int = 32
    #: int8 calibration source when the model comes without its run: a dataset folder (layout)
    calibration_root: str | None = None
    #: how 2×2 stride-2 transposed convolutions run: auto | transposed | subpixel (module docstring)
    upsampling: str = "auto"
    #: the layout SenseMapNet's transformer runs in: auto | tokens | channels (module docstring)
    vit_layout: str = "auto"

    def __post_init__(self):
        if self.backend not in BACKENDS:
            raise BackendError(f"predictor.backend={self.backend}: expected one of {', '.join(BACKENDS)}")
        if self.precision not in PRECISIONS:
            raise BackendError(f"predictor.precision={self.precision}: expected one of {', '.join(PRECISIONS)}")
        if self.precision not in ("auto", *SUPPORTED[self.backend]):
            raise BackendError(f"predictor.backend={self.backend}: precision {self.precision} is not offered "
                               f"(choose from auto, {', '.join(SUPPORTED[self.backend])})")
        if self.upsampling not in UPSAMPLING:
            raise BackendError(f"predictor.upsampling={self.upsampling}: expected one of {', '.join(UPSAMPLING)}")
        if self.vit_layout not in VIT_LAYOUTS:
            raise BackendError(f"predictor.vit_layout={self.vit_layout}: expected one of {', '.join(VIT_LAYOUTS)}")
        if self.threads is not None and int(self.threads) < 1:
            raise BackendError(f"predictor.threads: expected >= 1 or null, got {self.threads}")

    @staticmethod
    def from_cfg(cfg, workers: int = 1) -> DeploySettings:
        """From a ``predictor`` config node (None: the defaults)."""
        if cfg is None:
            return DeploySettings(workers=workers)
        get = cfg.get
        threads = get("threads")
        return DeploySettings(backend=str(get("backend", "torch")), precision=str(get("precision", "auto")),
                              threads=None if threads is None else int(threads), workers=int(workers),
                              calibration_crops=int(get("calibration_crops", 32)),
                              calibration_root=None if get("calibration_root") is None else str(get("calibration_root")),
                              upsampling=str(get("upsampling", "auto")), vit_layout=str(get("vit_layout", "auto")))


def usable_cores() -> int:
    try:
        return len(os.sched_getaffinity(0))
    except AttributeError:  # not Linux
        return os.cpu_count() or 1


def choose_threads(settings: DeploySettings) -> int:
    """Explicit threads, else this machine's cores shared out over the parallel workers (>= 1)."""
    if settings.threads:
        return int(settings.threads)
    return max(1, usable_cores() // max(1, int(settings.workers)))


def int8_hardware() -> bool:
    from sensemap_bench.hardware import cpu_flags

    return bool(set(INT8_FLAGS) & cpu_flags())


def choose_precision(settings: DeploySettings) -> str:
    """``auto`` resolved by capability (module docstring); an explicit choice is kept."""
    if settings.precision != "auto":
        return settings.precision
    if settings.backend in ("torch", "openvino"):
        from sensemap_bench.hardware import fast_bf16

        return "bf16" if fast_bf16() else "fp32"
    return "int8" if INT8_AUTO and int8_hardware() else "fp32"


def choose_upsampling(settings: DeploySettings, precision: str, loads: Callable[[], list[int]] = list) -> str:
    """``auto`` resolved by capability for the resolved ``precision`` (module docstring), with
    ``loads()`` the ``C_in² × output pixels`` of the model's transposed convs at the deployed size
    (``subpixel.transposed_conv_loads``, asked only when it decides); an explicit choice is kept."""
    if settings.upsampling != "auto":
        return settings.upsampling
    from sensemap_bench.hardware import avx512_core
    from sensemap_bench.models.subpixel import OPENVINO_INT8_DECONV_LIMIT

    if settings.backend != "openvino" or precision != "int8" or avx512_core():
        return "transposed"
    return "subpixel" if max(loads(), default=0) > OPENVINO_INT8_DECONV_LIMIT else "transposed"


def choose_vit_layout(settings: DeploySettings, precision: str) -> str:
    """``auto`` resolved by capability for the resolved ``precision`` (module docstring); an explicit
    choice is kept."""
    if settings.vit_layout != "auto":
        return settings.vit_layout
    return "channels" if settings.backend == "openvino" and precision == "int8" and not int8_hardware() else "tokens"


# --------------------------------------------------------------------------- runtimes


class Runtime(abc.ABC):
    """Deployed model: ``runtime(x)`` with x a float32 (B, 3, H, W) one-hot batch returns float32
    (B, 1, H, W) logits. ``backend``, ``precision`` and ``threads`` say what it is."""

    backend: str
    precision: str
    threads: int
    input_size: tuple[int, int]
    #: the form the transposed convolutions run in (``DeploySettings.upsampling``, resolved)
    upsampling: str = "transposed"
    #: the layout SenseMapNet's transformer runs in (``DeploySettings.vit_layout``, resolved)
    vit_layout: str = "tokens"

    @abc.abstractmethod
    def __call__(self, x: np.ndarray) -> np.ndarray:
        """Logits for the batch ``x``."""

    @property
    def label(self) -> str:
        """``backend.precision``, the name this runtime has in benchmark keys."""
        return f"{self.backend}.{self.precision}"


class TorchRuntime(Runtime):
    def __init__(self, model: nn.Module, size: tuple[int, int], precision: str, threads: int, device: str = "cpu"):
        from sensemap_bench.models.inference import prepare_for_inference

        self.backend, self.precision, self.threads, self.input_size = "torch", precision, threads, size
        torch.set_num_threads(threads)
        self.device = torch.device(device)
        self.model = prepare_for_inference(model.to(self.device).eval())

    def __call__(self, x: np.ndarray) -> np.ndarray:
        t = torch.from_numpy(np.ascontiguousarray(x, dtype=np.float32)).to(self.device)
        t = t.contiguous(memory_format=torch.channels_last)
        with torch.inference_mode(), torch.autocast(self.device.type, dtype=torch.bfloat16,
                                                    enabled=self.precision == "bf16"):
            return self.model(t).float().cpu().numpy()


class OnnxRuntime(Runtime):
    """onnxruntime CPU session of the exported (and, for int8, quantised) graph; batch items run one
    at a time (the graph is exported for batch 1, as the robot runs it)."""

    def __init__(self, path: Path, size: tuple[int, int], precision: str, threads: int):
        ort = import_onnxruntime()
        self.backend, self.precision, self.threads, self.input_size = "onnxruntime", precision, threads, size
        self.path = Path(path)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = threads
        opts.inter_op_num_threads = 1
        opts.execution_mode = ort.ExecutionMode.ORT_SEQUENTIAL
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        opts.log_severity_level = 3
        self.session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        self.input_name = self.session.get_inputs()[0].name

    def __call__(self, x: np.ndarray) -> np.ndarray:
        return per_item(lambda xi: self.session.run(None, {self.input_name: xi})[0], x)


def per_item(one: Callable[[np.ndarray], np.ndarray], x: np.ndarray) -> np.ndarray:
    """``one`` (a batch-1 graph) over the items of the float32 batch ``x``, outputs stacked."""
    x = np.ascontiguousarray(x, dtype=np.float32)
    if x.shape[0] == 1:
        return one(x)
    return np.concatenate([one(x[i:i + 1]) for i in range(len(x))])


def import_onnxruntime():
    try:
        import onnxruntime
    except ImportError as exc:
        raise BackendError(f"predictor.backend=onnxruntime: onnxruntime is not installed ({exc}); "
                           "pip install onnxruntime, or use predictor.backend=torch") from None
    return onnxruntime


# --------------------------------------------------------------------------- export + quantisation


def cache_root() -> Path:
    return Path(os.environ.get("SENSEMAP_CACHE", Path.home() / ".cache" / "sensemap_bench")) / "deploy"


def weights_digest(model: nn.Module) -> str:
    """Content hash of the model's class and weights (names, shapes, bytes)."""
    h = hashlib.sha256(f"{type(model).__module__}.{type(model).__qualname__}".encode())
    for name, t in model.state_dict().items():
        h.update(name.encode())
        h.update(str(tuple(t.shape)).encode())
        h.update(t.detach().cpu().contiguous().numpy().tobytes())
    return h.hexdigest()[:20]


def _atomic(dest: Path, write: Callable[[Path], None]) -> Path:
    dest.parent.mkdir(parents=True, exist_ok=True)
    tmp = dest.with_name(f".{dest.stem}.{os.getpid()}.tmp.onnx")
    try:
        write(tmp)
        os.replace(tmp, dest)
    finally:
        tmp.unlink(missing_ok=True)
    return dest


def exported(model: nn.Module, size: tuple[int, int], folder: Path | None = None,
             backend: str = "onnxruntime") -> Path:
    """The fp32 ONNX file of ``model`` at ``size`` (cached); a model that does not export is a
    :class:`BackendError` naming ``backend`` (the one that wanted the file) and the model."""
    from sensemap_bench.models.export import OPSET, export_onnx

    folder = folder or cache_root()
    dest = folder / f"{weights_digest(model)}-{size[0]}x{size[1]}-op{OPSET}-fp32.onnx"
    if dest.is_file():
        return dest
    name = type(model).__name__
    try:
        _atomic(dest, lambda p: export_onnx(model, p, size))
    except BackendError:
        raise
    except Exception as exc:  # noqa: BLE001 - any exporter failure: one line naming backend and model
        first = next((ln.strip() for ln in str(exc).splitlines() if ln.strip()), type(exc).__name__)
        raise BackendError(f"predictor.backend={backend}: model {name} does not export to ONNX at "
                           f"{size[0]}x{size[1]} ({type(exc).__name__}: {first[:300]})") from None
    log.info("exported %s at %dx%d to %s", name, size[0], size[1], dest)
    return dest


@contextlib.contextmanager
def _quiet_root_logger():
    root = logging.getLogger()
    level = root.level
    root.setLevel(logging.ERROR)
    try:
        yield
    finally:
        root.setLevel(level)


class _Crops:
    """onnxruntime's calibration reader protocol over an array of crops (one batch-1 feed each)."""

    def __init__(self, name: str, crops: np.ndarray):
        self._feeds = iter([{name: np.ascontiguousarray(c[None], dtype=np.float32)} for c in crops])

    def get_next(self):
        return next(self._feeds, None)


def quantised(fp32_path: Path, crops: np.ndarray) -> Path:
    """Static int8 QDQ version of an exported graph, ranges calibrated (min/max) on ``crops``
    (N, 3, H, W); cached next to the fp32 file, keyed by the crops too."""
    import_onnxruntime()
    from onnxruntime.quantization import CalibrationDataReader, QuantFormat, QuantType, quantize_static
    from onnxruntime.quantization.shape_inference import quant_pre_process

    if crops.ndim != 4 or len(crops) == 0:
        raise BackendError(f"predictor.precision=int8: calibration needs (N, 3, H, W) crops, got {crops.shape}")
    digest = hashlib.sha256(np.ascontiguousarray(crops, dtype=np.float32).tobytes()).hexdigest()[:12]
    dest = fp32_path.with_name(fp32_path.name.replace("-fp32.onnx", f"-int8-{digest}.onnx"))
    if dest.is_file():
        return dest
    reader_cls = type("CropReader", (_Crops, CalibrationDataReader), {})
    pre = fp32_path.with_name(fp32_path.name.replace(".onnx", ".pre.onnx"))
    if not pre.is_file():
        _atomic(pre, lambda p: quant_pre_process(str(fp32_path), str(p)))
    with _quiet_root_logger():  # the quantiser warns once per tensor on the root logger
        _atomic(dest, lambda p: quantize_static(
            str(pre), str(p), reader_cls("observation", crops), quant_format=QuantFormat.QDQ,
            activation_type=QuantType.QUInt8, weight_type=QuantType.QInt8, per_channel=True,
            op_types_to_quantize=QUANTISED_OPS))
    log.info("int8 graph calibrated on %d crops: %s", len(crops), dest)
    return dest


#: The ops whose int8 kernels pay: convolutions and the transformer's matmuls (others stay fp32).
QUANTISED_OPS = ["Conv", "ConvTranspose", "MatMul", "Gemm", "Concat", "MaxPool", "Relu"]


def calibration_crops(root: str | Path, n: int, size: tuple[int, int], seed: int = 0) -> np.ndarray:
    """``n`` training crops of a dataset folder, seeded choice, resized to ``size`` (nearest: one-hot)."""
    from sensemap_bench.data.datamodule import SenseMapDataset

    root = Path(root)
    try:
        ds = SenseMapDataset(root, "train", resize=size[0] if size[0] == size[1] else None)
    except Exception as exc:  # noqa: BLE001 - missing folder / bad layout: one line naming it
        raise BackendError(f"predictor.precision=int8: no training crops to calibrate on in {root} ({exc})") from None
    if len(ds) == 0:
        raise BackendError(f"predictor.precision=int8: {root} has no training crops to calibrate on")
    idx = np.random.default_rng(seed).permutation(len(ds))[: max(1, int(n))]
    crops = np.stack([ds[int(i)][0].numpy() for i in idx])
    if crops.shape[-2:] != tuple(size):
        raise BackendError(f"predictor.precision=int8: {root} crops are {crops.shape[-2:]}, the model runs at {size}")
    return crops


def run_calibration(run_cfg, size: int, settings: DeploySettings | None) -> Callable[[], np.ndarray] | None:
    """Training crops of a run's own dataset (its resolved config), read only when int8 needs them."""
    if run_cfg is None or settings is None or choose_precision(settings) != "int8":
        return None

    def crops() -> np.ndarray:
        from omegaconf import OmegaConf

        from sensemap_bench.tasks.train import dataset_root

        root = dataset_root(OmegaConf.create(run_cfg))
        return calibration_crops(root, settings.calibration_crops, (int(size), int(size)))

    return crops


def deploy(model: nn.Module, size: int | tuple[int, int], settings: DeploySettings,
           calibration: np.ndarray | Callable[[], np.ndarray] | None = None, device: str = "cpu") -> Runtime:
    """The deployed form of ``model`` at input ``size`` (module docstring). ``calibration``: crops
    (or a callable giving them) for int8; else ``settings.calibration_root`` is read."""
    size = (size, size) if isinstance(size, int) else tuple(int(s) for s in size)
    precision = choose_precision(settings)
    threads = choose_threads(settings)
    from sensemap_bench.models.subpixel import transposed_conv_loads

    upsampling = choose_upsampling(settings, precision, lambda: transposed_conv_loads(model, size))
    vit_layout = choose_vit_layout(settings, precision)
    form = _graph_form(model, upsampling, vit_layout)
    runtime = _runtime(form, size, settings, precision, threads, calibration, device)
    runtime.upsampling, runtime.vit_layout = upsampling, vit_layout
    return runtime


def _graph_form(model: nn.Module, upsampling: str, vit_layout: str) -> nn.Module:
    """``model`` rewritten into the chosen forms (each computes the same function as the model)."""
    if vit_layout == "channels":
        from sensemap_bench.models.vit_channels_first import to_channels_first_vit

        model, layers = to_channels_first_vit(model)
        log.info("vit_layout=channels: %d transformer layers on channel-first maps", layers)
    if upsampling == "subpixel":
        from sensemap_bench.models.subpixel import to_subpixel

        model, converted = to_subpixel(model)
        log.info("upsampling=subpixel: %d transposed convolutions as 1x1 conv + depth-to-space", converted)
    return model


def _runtime(model: nn.Module, size: tuple[int, int], settings: DeploySettings, precision: str, threads: int,
             calibration: np.ndarray | Callable[[], np.ndarray] | None, device: str) -> Runtime:
    if settings.backend == "torch":
        return TorchRuntime(model, size, precision, threads, device)
    if str(device) != "cpu":
        raise BackendError(f"predictor.backend={settings.backend}: runs on the CPU only, got device {device}")
    if settings.backend == "openvino":
        from sensemap_bench.models import deploy_openvino as dov

        dov.import_openvino()
        if precision == "int8":
            dov.import_nncf()
        path = exported(model, size, backend="openvino")
        if precision == "int8":
            path = dov.quantised_ir(path, _int8_crops(settings, size, calibration))
        return dov.OpenVinoRuntime(path, size, precision, threads)
    import_onnxruntime()
    path = exported(model, size)
    if precision == "int8":
        path = quantised(path, _int8_crops(settings, size, calibration))
    return OnnxRuntime(path, size, precision, threads)


def _int8_crops(settings: DeploySettings, size: tuple[int, int],
                calibration: np.ndarray | Callable[[], np.ndarray] | None) -> np.ndarray:
    """The calibration crops int8 needs: given (or given by a callable), else read from
    ``settings.calibration_root``."""
    crops = calibration() if callable(calibration) else calibration
    if crops is None:
        if settings.calibration_root is None:
            raise BackendError("predictor.precision=int8: no training crops to calibrate on (load the model "
                               "by run id, or set predictor.calibration_root to a dataset folder)")
        crops = calibration_crops(settings.calibration_root, settings.calibration_crops, size)
    return np.asarray(crops, dtype=np.float32)[: settings.calibration_crops]


class DeployedModel(nn.Module):
    """A :class:`Runtime` behind the ``nn.Module`` interface ``task=evaluate`` uses: tensors in, logits
    out; the source model is kept (not run) so parameter counts stay right."""

    def __init__(self, model: nn.Module, runtime: Runtime):
        super().__init__()
        self.source = model
        self.runtime = runtime

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        """Run the deployed runtime on ``x`` (on the CPU, as fp32 numpy) and return its logits as a tensor."""
        return torch.from_numpy(self.runtime(x.detach().cpu().float().numpy()))


__all__ = ["BACKENDS", "UPSAMPLING", "VIT_LAYOUTS", "BackendError", "DeploySettings", "DeployedModel", "Runtime",
           "calibration_crops", "choose_precision", "choose_threads", "choose_upsampling", "choose_vit_layout", "deploy",
           "exported", "quantised"]
