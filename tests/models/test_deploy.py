"""Deployed backends (sensemap_bench/models/deploy.py) on a checkpoint trained here for a few steps.

Tolerances: torch fp32, onnxruntime fp32 and openvino fp32 run the same graph in the same precision, so
their obstacle probabilities agree to 1e-4; int8 (either backend) is an approximation: its probabilities
stay within 0.05 of fp32 on average and its obstacle/free decisions agree on at least 98 % of the pixels
where fp32 is not in doubt (|p - 0.5| > 0.1; the briefly trained model leaves many pixels near 0.5).
"""

from __future__ import annotations

import collections
import sys

import numpy as np
import onnx
import pytest
import torch
from torch import nn
from torch.utils.data import DataLoader, TensorDataset

from sensemap_bench.explore.predictor import load_predictor
from sensemap_bench.models import build_model
from sensemap_bench.models.base import MapPredictor
from sensemap_bench.models.deploy import (
    BackendError,
    DeployedModel,
    DeploySettings,
    choose_precision,
    choose_threads,
    choose_upsampling,
    choose_vit_layout,
    deploy,
    exported,
)
from tests.helpers.data import make_tiny_dataset, room_sample
from tests.helpers.shared import built_once

SIZE = 32
CFG = {"name": "sensemapnet", "_target_": "sensemap_bench.models.sensemapnet.SenseMapNet", "base": 4,
       "embed_dim": 24, "depth": 4, "num_heads": 2, "mlp_dim": 48, "img_size": SIZE}
FP32_TOL = 1e-4
INT8_MEAN_TOL = 0.05
INT8_MIN_AGREE = 0.98


def onehot(obs: np.ndarray) -> np.ndarray:
    labels = np.where(obs == 0.5, 1, np.where(obs > 0.5, 2, 0))
    return np.eye(3, dtype=np.float32)[labels].transpose(2, 0, 1)


def room_batch(n: int, seed: int) -> tuple[np.ndarray, np.ndarray]:
    rng = np.random.default_rng(seed)
    pairs = [room_sample(SIZE, rng) for _ in range(n)]
    return (np.stack([onehot(o) for _, o in pairs]), np.stack([g[None].astype(np.float32) for g, _ in pairs]))


def train_and_export(root) -> None:
    """A tiny SenseMapNet fitted for 30 Adam steps (Eq. 3 MSE; enough for a map that is not constant:
    prediction std ~0.3, 90 % of the pixels sure), saved in the Lightning checkpoint layout
    (``state_dict`` of ``model.*``), its fp32 ONNX export in the deploy cache, a dataset."""
    torch.manual_seed(0)
    x, y = (torch.from_numpy(a) for a in room_batch(32, seed=1))
    model = build_model(CFG)
    opt = torch.optim.Adam(model.parameters(), lr=1e-2)
    for step in range(30):
        i = slice(8 * (step % 4), 8 * (step % 4) + 8)
        loss = torch.mean((torch.sigmoid(model(x[i])) - y[i]) ** 2)
        opt.zero_grad()
        loss.backward()
        opt.step()
    torch.save({"state_dict": {f"model.{k}": v for k, v in model.state_dict().items()}}, root / "best.ckpt")
    exported(model.eval(), (SIZE, SIZE), root / "cache" / "deploy")
    make_tiny_dataset(root / "data", n_train=12, n_test=4, size=SIZE)


@pytest.fixture(scope="session")
def trained(tmp_path_factory):
    """(checkpoint path, dataset folder) of ``train_and_export``, made once for all workers; the deploy
    cache (``SENSEMAP_CACHE``) holds its export, so the tests here export it no more."""
    root = built_once(tmp_path_factory, "deploy", train_and_export)
    mp = pytest.MonkeyPatch()
    mp.setenv("SENSEMAP_CACHE", str(root / "cache"))
    yield root / "best.ckpt", root / "data"
    mp.undo()


def probs(pred, x: np.ndarray) -> np.ndarray:
    return np.stack([pred(c) for c in x])


@pytest.mark.slow
@pytest.mark.parametrize("backend, upsampling, vit_layout", [
    ("onnxruntime", "transposed", "tokens"), ("openvino", "transposed", "tokens"), ("openvino", "subpixel", "channels"),
    ("torch", "subpixel", "channels")])
def test_torch_and_exported_backends_agree_on_a_trained_checkpoint(trained, backend, upsampling, vit_layout):
    path, _ = trained
    x, _ = room_batch(4, seed=7)
    ref = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(
        backend="torch", precision="fp32", upsampling="transposed", vit_layout="tokens"))
    ort = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(
        backend=backend, precision="fp32", upsampling=upsampling, vit_layout=vit_layout))
    assert (ref.runtime.label, ort.runtime.label) == ("torch.fp32", f"{backend}.fp32")
    assert (ort.runtime.upsampling, ort.runtime.vit_layout) == (upsampling, vit_layout)
    p_ref, p_ort = probs(ref, x), probs(ort, x)
    assert p_ref.std() > 0.05  # trained: not a constant map
    assert np.abs(p_ort - p_ref).max() <= FP32_TOL
    # a 2x crop goes through the same resize on both backends
    big = np.repeat(np.repeat(x[0], 2, axis=1), 2, axis=2)
    assert np.abs(ort(big) - ref(big)).max() <= FP32_TOL


def quantise_ops(runtime) -> int:
    """How many quantisation nodes the runtime's int8 graph holds (ONNX QDQ or OpenVINO FakeQuantize)."""
    if runtime.backend == "onnxruntime":
        return sum(n.op_type == "QuantizeLinear" for n in onnx.load(str(runtime.path)).graph.node)
    import openvino as ov

    return sum(op.get_type_name() == "FakeQuantize" for op in ov.Core().read_model(str(runtime.path)).get_ops())


def graph_ops(runtime) -> collections.Counter:
    """How many nodes of each type the runtime's graph holds (ONNX, or OpenVINO IR op types)."""
    if runtime.path.suffix == ".onnx":
        return collections.Counter(n.op_type for n in onnx.load(str(runtime.path)).graph.node)
    import openvino as ov

    return collections.Counter(op.get_type_name() for op in ov.Core().read_model(str(runtime.path)).get_ops())


@pytest.mark.slow
@pytest.mark.parametrize("backend, upsampling, vit_layout", [
    ("onnxruntime", "transposed", "tokens"), ("openvino", "transposed", "tokens"), ("openvino", "subpixel", "channels")])
def test_int8_is_calibrated_on_training_crops_and_close_to_fp32(trained, backend, upsampling, vit_layout):
    path, data = trained
    x, _ = room_batch(4, seed=8)
    ref = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(
        backend=backend, precision="fp32", upsampling="transposed", vit_layout="tokens"))
    q = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(
        backend=backend, precision="int8", calibration_root=str(data), calibration_crops=8, upsampling=upsampling,
        vit_layout=vit_layout))
    assert q.runtime.label == f"{backend}.int8"
    assert quantise_ops(q.runtime) > 10
    ops = graph_ops(q.runtime)
    n_up = sum(isinstance(m, nn.ConvTranspose2d) for m in build_model(CFG).modules())
    assert ops["ConvTranspose"] + ops["ConvolutionBackpropData"] == (n_up if upsampling == "transposed" else 0)
    if vit_layout == "channels":  # only the two attention products a layer stay matrix products
        assert ops["MatMul"] == 2 * CFG["depth"] and ops["Gemm"] == 0
    p_ref, p_q = probs(ref, x), probs(q, x)
    assert 0 < np.abs(p_q - p_ref).mean() <= INT8_MEAN_TOL
    sure = np.abs(p_ref - 0.5) > 0.1
    print("int8 vs fp32: mean |dp|", np.abs(p_q - p_ref).mean(), "agree", ((p_q > 0.5) == (p_ref > 0.5))[sure].mean(),
          "sure share", sure.mean())
    assert sure.mean() > 0.2 and ((p_q > 0.5) == (p_ref > 0.5))[sure].mean() >= INT8_MIN_AGREE
    with pytest.raises(BackendError, match="predictor.precision=int8: no training crops"):
        load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(backend=backend, precision="int8"))


@pytest.mark.slow
def test_openvino_compiles_for_the_chosen_threads_and_precision(trained):
    import openvino as ov

    path, data = trained
    fp32 = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(backend="openvino", precision="fp32",
                                                                                threads=2)).runtime
    # f32 is asked for explicitly: left alone, the plugin would run bf16 on CPUs with bf16 instructions
    assert fp32.compiled.get_property("INFERENCE_PRECISION_HINT") == ov.Type.f32
    assert (fp32.compiled.get_property("INFERENCE_NUM_THREADS"), fp32.threads) == (2, 2)
    q = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(
        backend="openvino", precision="int8", calibration_root=str(data), calibration_crops=8)).runtime
    assert q.path.suffix == ".xml" and q.path.with_suffix(".bin").is_file()
    again = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(
        backend="openvino", precision="int8", calibration_root=str(data), calibration_crops=8)).runtime
    assert again.path == q.path and not list(q.path.parent.glob(".*"))  # cached; no scratch folder left


@pytest.mark.slow
def test_export_is_cached(trained):
    path, _ = trained
    a = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(backend="onnxruntime"))
    stamp = a.runtime.path.stat().st_mtime_ns
    b = load_predictor(checkpoint=path, model_cfg=CFG, deploy=DeploySettings(backend="onnxruntime"))
    assert b.runtime.path == a.runtime.path and b.runtime.path.stat().st_mtime_ns == stamp


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["onnxruntime", "openvino"])
def test_deployed_model_evaluates_like_the_model(trained, backend):
    from sensemap_bench.train.evaluation import EvalSettings, evaluate_predictor

    path, _ = trained
    model = build_model(CFG)
    state = torch.load(path, map_location="cpu", weights_only=False)["state_dict"]
    model.load_state_dict({k[len("model."):]: v for k, v in state.items() if k.startswith("model.")})
    x, y = room_batch(8, seed=9)
    loader = DataLoader(TensorDataset(torch.from_numpy(x), torch.from_numpy(y)), batch_size=4)
    settings = EvalSettings(pretrained=False, lpips=False, fid=False, latency_reps=1)
    ref = evaluate_predictor(model, loader, settings)
    dep = evaluate_predictor(DeployedModel(model, deploy(model, SIZE, DeploySettings(backend=backend, precision="fp32"))),
                             loader, settings)
    assert dep["params/total"] == ref["params/total"]
    for key in ("test/ssim", "test/iou_unobserved"):
        assert dep[key] == pytest.approx(ref[key], abs=1e-4), key


@pytest.mark.parametrize("backend", ["onnxruntime", "openvino"])
def test_missing_backend_package_is_a_clear_error(monkeypatch, backend):
    monkeypatch.setitem(sys.modules, backend, None)  # import fails as if not installed
    with pytest.raises(BackendError, match=rf"^predictor.backend={backend}: {backend} is not installed"):
        deploy(build_model(CFG), SIZE, DeploySettings(backend=backend))


def test_missing_nncf_is_a_clear_error_for_openvino_int8(monkeypatch):
    monkeypatch.setitem(sys.modules, "nncf", None)
    with pytest.raises(BackendError, match=r"^predictor.backend=openvino: precision int8 needs nncf"):
        deploy(build_model(CFG).eval(), SIZE, DeploySettings(backend="openvino", precision="int8"),
               calibration=room_batch(2, seed=0)[0])


@torch.library.custom_op("sensemap_test::twice", mutates_args=())
def twice(x: torch.Tensor) -> torch.Tensor:
    return 2 * x


@twice.register_fake
def _(x):
    return torch.empty_like(x)


class NotExportable(MapPredictor):
    """Calls a custom op that has no ONNX translation: runs eagerly, cannot become an ONNX graph."""

    def __init__(self):
        super().__init__()
        self.conv = nn.Conv2d(3, 1, 1)

    def forward(self, x):
        return self.conv(twice(x))


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["onnxruntime", "openvino"])
def test_model_that_does_not_export_is_a_clear_error(tmp_path, monkeypatch, backend):
    monkeypatch.setenv("SENSEMAP_CACHE", str(tmp_path))
    model = NotExportable().eval()
    deploy(model, 8, DeploySettings(backend="torch"))  # fine eagerly
    with pytest.raises(BackendError, match=rf"^predictor.backend={backend}: model NotExportable does not export"):
        deploy(model, 8, DeploySettings(backend=backend))
    assert not list(tmp_path.rglob("*.onnx"))  # nothing half-written left behind


@pytest.mark.parametrize("kw, needle", [
    ({"backend": "tensorrt"}, "predictor.backend=tensorrt: expected one of torch, onnxruntime, openvino"),
    ({"backend": "onnxruntime", "precision": "bf16"}, "predictor.backend=onnxruntime: precision bf16 is not offered"),
    ({"backend": "torch", "precision": "int8"}, "predictor.backend=torch: precision int8 is not offered"),
    ({"precision": "fp8"}, "predictor.precision=fp8: expected one of"),
    ({"threads": 0}, "predictor.threads"),
    ({"upsampling": "bilinear"}, "predictor.upsampling=bilinear: expected one of auto, transposed, subpixel"),
    ({"vit_layout": "nhwc"}, "predictor.vit_layout=nhwc: expected one of auto, tokens, channels"),
])
def test_bad_settings_name_the_field(kw, needle):
    with pytest.raises(BackendError, match=needle):
        DeploySettings(**kw)


def test_precision_and_threads_follow_capability(monkeypatch):
    import sensemap_bench.hardware as hw
    from sensemap_bench.models import deploy as dep

    for fast, want in ((True, "bf16"), (False, "fp32")):
        monkeypatch.setattr(hw, "fast_bf16", lambda fast=fast: fast)
        assert choose_precision(DeploySettings()) == want
        assert choose_precision(DeploySettings(backend="openvino")) == want
    assert choose_precision(DeploySettings(precision="fp32")) == "fp32"
    monkeypatch.setattr(dep, "INT8_AUTO", True)
    monkeypatch.setattr(dep, "int8_hardware", lambda: True)
    assert choose_precision(DeploySettings(backend="onnxruntime")) == "int8"
    monkeypatch.setattr(dep, "int8_hardware", lambda: False)
    assert choose_precision(DeploySettings(backend="onnxruntime")) == "fp32"
    over, under = (lambda: [2**26, 2**26 + 1]), (lambda: [2**26])  # the plugin's int8 limit (subpixel.py)
    for avx512, loads, want in ((False, over, "subpixel"), (False, under, "transposed"), (True, over, "transposed")):
        monkeypatch.setattr(hw, "avx512_core", lambda avx512=avx512: avx512)
        assert choose_upsampling(DeploySettings(backend="openvino"), "int8", loads) == want
    monkeypatch.setattr(hw, "avx512_core", lambda: False)
    assert choose_upsampling(DeploySettings(backend="openvino"), "fp32", over) == "transposed"
    assert choose_upsampling(DeploySettings(backend="onnxruntime"), "int8", over) == "transposed"
    assert choose_upsampling(DeploySettings(backend="openvino", upsampling="transposed"), "int8", over) == "transposed"
    assert choose_upsampling(DeploySettings(upsampling="subpixel"), "fp32") == "subpixel"
    for vnni, want in ((False, "channels"), (True, "tokens")):  # openvino int8 only (deploy docstring)
        monkeypatch.setattr(dep, "int8_hardware", lambda vnni=vnni: vnni)
        assert choose_vit_layout(DeploySettings(backend="openvino"), "int8") == want
    monkeypatch.setattr(dep, "int8_hardware", lambda: False)
    assert choose_vit_layout(DeploySettings(backend="openvino"), "fp32") == "tokens"
    assert choose_vit_layout(DeploySettings(backend="onnxruntime"), "int8") == "tokens"
    assert choose_vit_layout(DeploySettings(backend="openvino", vit_layout="tokens"), "int8") == "tokens"
    assert choose_vit_layout(DeploySettings(vit_layout="channels"), "fp32") == "channels"
    monkeypatch.setattr(dep, "usable_cores", lambda: 8)
    assert choose_threads(DeploySettings(workers=2)) == 4
    assert choose_threads(DeploySettings(workers=16)) == 1
    assert choose_threads(DeploySettings(threads=3, workers=2)) == 3


@pytest.mark.parametrize("overrides, backend", [([], "torch"), (["predictor=onnxruntime"], "onnxruntime"),
                                                (["predictor.backend=onnxruntime"], "onnxruntime"),
                                                (["predictor=openvino"], "openvino")])
def test_config_chooses_the_backend(compose, overrides, backend):
    cfg = compose("task=explore", "explorer=sensemap", *overrides)
    settings = DeploySettings.from_cfg(cfg.predictor, workers=int(cfg.task.workers))
    assert (settings.backend, settings.precision, settings.workers) == (backend, "auto", 2)
    assert (settings.upsampling, settings.vit_layout) == ("auto", "auto")
    again = DeploySettings.from_cfg(compose("task=explore", "explorer=sensemap", *overrides,
                                            "predictor.upsampling=subpixel", "predictor.vit_layout=channels").predictor)
    assert (again.upsampling, again.vit_layout) == ("subpixel", "channels")


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["onnxruntime", "openvino"])
def test_explore_workers_load_the_deployed_predictor(trained, backend):
    from sensemap_bench.tasks import explore

    path, _ = trained
    explore._init_worker({}, None, None, {"checkpoint": str(path), "model_cfg": CFG}, None,
                         DeploySettings(backend=backend, precision="fp32"))
    try:
        assert explore._STATE["predictor"].runtime.label == f"{backend}.fp32"
    finally:
        explore._STATE.clear()


@pytest.mark.slow
@pytest.mark.parametrize("backend", ["onnxruntime", "openvino"])
def test_evaluate_task_runs_the_deployed_form(trained, backend):
    from omegaconf import OmegaConf

    from sensemap_bench.data.datamodule import SenseMapDataModule
    from sensemap_bench.tasks.evaluate import deployed_model

    path, data = trained
    model = build_model(CFG)
    state = torch.load(path, map_location="cpu", weights_only=False)["state_dict"]
    model.load_state_dict({k[len("model."):]: v for k, v in state.items() if k.startswith("model.")})
    model.eval()
    cfg = OmegaConf.create({"predictor": {"backend": backend, "precision": "fp32", "threads": 1}})
    wrapped, tags = deployed_model(model, SenseMapDataModule(data, batch_size=2), cfg)
    assert tags == {"predictor_backend": backend, "predictor_precision": "fp32", "predictor_threads": 1}
    x = torch.from_numpy(room_batch(2, seed=3)[0])
    with torch.inference_mode():
        assert torch.allclose(wrapped(x), model(x), atol=1e-4)
