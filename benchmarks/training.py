"""Training throughput per model and table loss: the tuned trainer against the plain fp32 eager one.

    python benchmarks/training.py [--quick] [--cases unet_mix,sensemapnet_mix] [--batch 8]
                                  [--memory | --no-memory] [--override model.base=16 ...]

For each model with the loss of its table row (UNet and SenseMapNet with ``mse`` and ``mix``,
SenseMapNetLarge with ``mix``, LaMa-Fourier with LaMa's protocol) at the demo's input size (128-px
crops read at 64 px, as ``experiment=demo`` loads them), two Lightning fits of the real training
module over PNGs on disk are timed in one interleaved run (``timing.interleaved``: the same warm-up
and repeats, A B A B, so load from other processes hits both alike):

* tuned: the trainer's defaults (``task.threads: auto``, ``precision: auto``, ``channels_last:
  auto``, ``optimizer.fused: true``, ``cache_decoded: true``; see ``sensemap_bench/train/speed.py``):
  ``train_samples_per_s.<model>_<loss>``;
* reference, plain fp32 eager: every switch off (torch's default threads, ``32-true``, NCHW, foreach
  Adam, a PNG decode per sample): ``train_samples_per_s_fp32_eager.<model>_<loss>``;
* ``train_speedup.<model>_<loss>`` = their ratio (medians over the repeats);
  ``train_speedup_same_threads.<model>_<loss>`` = the same pair with the plain path on the tuned
  path's thread count (what the kernels and the loader alone give);
* ``mfu.<model>_<loss>`` = FLOP/s achieved by the tuned path (FLOPs of one step counted with
  ``torch.utils.flop_counter``) over the best matmul peak (fp32 or bf16) measured in the same run.

``paper_hours.<model>`` projects the paper's schedule (300 epochs over the 75 % training share of
23,049 samples at 640×640) with each model's own table loss, from its tuned demo-size rate
extrapolated by pixels (``paper_rate_source``; one 640-px step takes minutes on this CPU).

Memory (``--memory``, default on): peak RSS of one training step per model with its table loss, at
the demo size and at 640 px, batch 1 and the trainer's batch, each in its own child process
(``memory_mb.train.<model>_<loss>.<size>px_b<batch>.rss``, ``ru_maxrss``) plus the peak of live
tensor storage counted by a dispatch-mode tracker (``.tensors``; torch has no CPU allocator
statistics, ``torch.cuda.memory_stats`` is CUDA-only). Configurations whose step would take too long
on this CPU run on the meta device: tensor peak only, RSS null with the reason.

Writes ``reports/bench/training.json`` with ``sensemap_bench.hardware.cpu_summary()`` (CPU flags)
and the load average at start and end.
"""

from __future__ import annotations

import argparse
import json
import logging
import os
import subprocess
import sys
import tempfile
import time
import warnings
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))
sys.path.insert(0, str(ROOT / "benchmarks"))

import lightning as L
import numpy as np
import torch
from hydra import compose, initialize_config_dir
from timing import interleaved, peak_rss_mb, settings, write_json
from torch.utils.data import DataLoader
from train_measures import LiveTensors, matmul_peak, step_flops

from sensemap_bench.config import conf_dir
from sensemap_bench.data import layout
from sensemap_bench.data.datamodule import SenseMapDataset
from sensemap_bench.hardware import cpu_summary
from sensemap_bench.tasks.train import build_module
from sensemap_bench.train import speed
from sensemap_bench.train.module import split_batch, unknown_mask

CASES = ("unet_mse", "unet_mix", "sensemapnet_mse", "sensemapnet_mix", "sensemapnet_large_mix", "lama_fourier_lama")
#: each model's table loss (Tables 4-5: hybrid for the supervised models; LaMa its own protocol)
TABLE_LOSS = {"unet": "mix", "sensemapnet": "mix", "sensemapnet_large": "mix", "lama_fourier": "lama"}
PAPER = {"epochs": 300, "samples": 23049, "train_share": 0.75, "size": 640}
PLAIN = ["task.threads=null", "trainer.precision=32-true", "task.channels_last=false",
         "optimizer.fused=false", "datamodule.cache=false"]
DEFAULT_THREADS = torch.get_num_threads()
DEMO_CROP, DEMO_SIZE = 128, 64  # experiment=demo: 128-px crops, loader.resize 64


def split_case(case: str) -> tuple[str, str]:
    """Split a case name such as ``sensemapnet_mix`` into (model, loss)."""
    model, loss = case.rsplit("_", 1)
    return model, loss


def model_cfg(model: str, loss: str, extra: list[str]):
    """The composed demo config for ``model`` trained with ``loss``, plus ``extra`` overrides."""
    overrides = ["experiment=demo", f"model={model}", "pretrained=false", *extra]
    if loss != "lama":
        overrides.append(f"loss={loss}")
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=overrides)


def synthetic_dataset(root: Path, n: int, size: int, seed: int = 0) -> list[str]:
    """``n`` train pairs of walled rooms seen from the centre, as PNGs in the layout (decode cost as real)."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[:size, :size]
    names = []
    for i in range(n):
        gt = np.ones((size, size), np.uint8)
        a, b = rng.integers(1, size // 6, 2)
        gt[a : size - b, b : size - a] = 0
        gt[rng.integers(size // 4, 3 * size // 4), b : size - a] = 1
        seen = (yy - size / 2) ** 2 + (xx - size / 2) ** 2 <= (rng.uniform(0.2, 0.45) * size) ** 2
        obs = np.where(seen, gt.astype(np.float32), np.float32(0.5))
        name = f"{i:05d}.png"
        layout.write_pair(root, "train", name, layout.encode_obs(obs), layout.encode_gt(gt))
        names.append(name)
    return names


class Timer(L.Callback):
    """Wall time of the batches after ``warmup`` (from the start of batch ``warmup`` to the end of the last)."""

    def __init__(self, warmup: int):
        self.warmup, self.t0, self.t1, self.batches = warmup, None, None, 0

    def on_train_batch_start(self, trainer, pl_module, batch, batch_idx):
        """Start the clock once the warm-up batches are done."""
        if batch_idx == self.warmup:
            self.t0 = time.perf_counter()

    def on_train_batch_end(self, trainer, pl_module, outputs, batch, batch_idx):
        """Record the batch time after warm-up."""
        if batch_idx >= self.warmup:
            self.t1 = time.perf_counter()
            self.batches += 1


class TrainPath:
    """One configured trainer path: each call is a Lightning fit of ``warm + batches`` batches over
    the PNG dataset and records the samples/s of the timed batches."""

    def __init__(self, cfg, root: Path, names: list[str], batch: int, batches: int, warm: int,
                 threads: int | None = None):
        t, dm = cfg.trainer, cfg.datamodule
        torch.manual_seed(0)  # the same initial weights for every path
        self.module, self.tags = build_module(cfg)
        self.precision = speed.resolve_precision(t.precision)
        if speed.resolve_channels_last(cfg.task.channels_last, self.precision):
            self.module.to(memory_format=torch.channels_last)
        self.threads = threads or speed.resolve_threads(cfg.task.threads) or DEFAULT_THREADS
        data = SenseMapDataset(root, "train", names=names, resize=DEMO_SIZE, cache=bool(dm.cache))
        self.loader = DataLoader(data, batch_size=batch, shuffle=True, num_workers=int(dm.num_workers),
                                 drop_last=True, generator=torch.Generator().manual_seed(0))
        self.batch, self.batches, self.warm = batch, batches, warm
        self.deterministic = bool(t.deterministic)
        self.rates: list[float] = []

    def __call__(self) -> float:
        """One Lightning fit of warm-up + timed batches; returns the timed batches' samples/s (also kept in ``rates``)."""
        torch.set_num_threads(self.threads)
        timer = Timer(self.warm)
        trainer = L.Trainer(
            max_epochs=1, limit_train_batches=self.warm + self.batches, limit_val_batches=0, logger=False,
            enable_checkpointing=False, enable_progress_bar=False, enable_model_summary=False,
            callbacks=[timer], accelerator="cpu", devices=1, precision=self.precision,
            deterministic=self.deterministic,
        )  # fmt: skip
        trainer.fit(self.module, self.loader)
        torch.set_num_threads(DEFAULT_THREADS)
        rate = timer.batches * self.batch / (timer.t1 - timer.t0)
        self.rates.append(rate)
        return rate


def memory_child(case: str, size: int, batch: int, meta: bool) -> dict:
    """One tuned training step (forward, backward, optimiser; LaMa: its generator step) at
    ``size``/``batch``: peak RSS and the live-tensor peak. On ``meta``: no compute, tensor peak only."""
    model, loss = split_case(case)
    extra = [f"model.img_size={size}"] if "sensemapnet" in model else []
    cfg = model_cfg(model, loss, extra)
    speed.apply_threads(cfg.task.threads)
    device = torch.device("meta" if meta else "cpu")
    torch.manual_seed(0)
    module, _ = build_module(cfg)
    module.to(device)
    x = torch.zeros(batch, 3, size, size, device=device)
    if not meta:
        x[:, 1] = 1.0
        x[:, :, : size // 2] = 0.0
        x[:, 0, : size // 2] = 1.0
    y = (torch.rand(batch, 1, size, size) > 0.7).float().to(device)
    params = [p for p in module.parameters() if p.requires_grad]
    opt = torch.optim.Adam(params, lr=1e-3, fused=bool(cfg.optimizer.fused) and not meta)
    rss0 = peak_rss_mb()
    tracker = LiveTensors()
    with tracker:
        xx, yy = split_batch((x, y))
        if hasattr(module, "discriminator"):
            pred = torch.sigmoid(module.model(xx))
            rec = module.reconstruction(pred, yy, unknown_mask(xx))
            fake_logits, fake_feats = module.discriminator(pred)
            (rec["recon"] + fake_logits.mean() + sum(f.mean() for f in fake_feats)).backward()
        else:
            module.criterion(module.model(xx), yy).backward()
        if not meta:
            opt.step()
    return {"rss": None if meta else round(peak_rss_mb(), 1), "rss_before_step": None if meta else round(rss0, 1),
            "tensors": round(tracker.peak / 2**20, 1), "device": device.type}


def measure_memory(cases: list[str], batch: int, meta_640: bool, timeout: int) -> dict[str, object]:
    """Peak memory of one training step of each case, at the demo and the paper's size and batch 1 and
    ``batch`` (the 640 px ones on the meta device when ``meta_640``), each in a fresh process with ``timeout`` s."""
    out: dict[str, object] = {}
    for case in cases:
        for size in (DEMO_SIZE, PAPER["size"]):
            for b in (1, batch):
                meta = size == PAPER["size"] and meta_640
                key = f"memory_mb.train.{case}.{size}px_b{b}"
                cmd = [sys.executable, __file__, "--memory-child", f"{case},{size},{b},{int(meta)}"]
                try:
                    res = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout, check=True)
                    vals = json.loads(res.stdout.strip().splitlines()[-1])
                except (subprocess.SubprocessError, ValueError, IndexError) as exc:
                    out[f"{key}.error"] = f"{type(exc).__name__}: {str(exc)[:200]}"
                    continue
                out[f"{key}.rss"] = vals["rss"]
                out[f"{key}.tensors"] = vals["tensors"]
                if meta:
                    out[f"{key}.rss_note"] = ("not run: one step at 640 px takes minutes here; tensor peak "
                                              "counted on the meta device")
                print(f"  {key}: rss {vals['rss']} MiB, tensors {vals['tensors']} MiB ({vals['device']})",
                      flush=True)
    return out


# ---- main -----------------------------------------------------------------------------------------
def paper_hours(rate_640: float) -> float:
    """Hours the paper's training schedule would take at ``rate_640`` samples/s at 640 px."""
    return PAPER["epochs"] * PAPER["samples"] * PAPER["train_share"] / rate_640 / 3600.0


def bench_case(case: str, root: Path, names: list[str], batch: int, batches: int, repeats: int,
               warm_fits: int, extra: list[str]) -> dict:
    """Samples/s of one case's tuned and plain fp32-eager fits, interleaved, on the dataset at ``root``;
    returns the medians with threads, precision, FLOPs per sample and settings."""
    model, loss = split_case(case)
    tuned_cfg = model_cfg(model, loss, [f"datamodule.batch_size={batch}", *extra])
    plain_cfg = model_cfg(model, loss, [f"datamodule.batch_size={batch}", *PLAIN, *extra])
    tuned = TrainPath(tuned_cfg, root, names, batch, batches, warm=1)
    plain = TrainPath(plain_cfg, root, names, batch, batches, warm=1)
    same = TrainPath(plain_cfg, root, names, batch, batches, warm=1, threads=tuned.threads)
    fns = {"tuned": tuned, "plain": plain} if tuned.threads == plain.threads else {
        "tuned": tuned, "plain": plain, "plain_same_threads": same}
    timings = interleaved(fns, repeats=repeats, warmup=warm_fits)  # every fit also has 1 untimed batch
    med = {k: float(np.median(f.rates[warm_fits:])) for k, f in fns.items()}
    x, y = next(iter(tuned.loader))
    flops = step_flops(tuned.module, (x, y)) / x.shape[0]
    return {"tuned": med["tuned"], "plain": med["plain"], "same": med.get("plain_same_threads", med["plain"]),
            "threads": tuned.threads, "plain_threads": plain.threads, "precision": tuned.precision,
            "flops_per_sample": flops, "params": sum(p.numel() for p in tuned.module.model.parameters()),
            "protocol": tuned.tags["protocol"], "settings": settings(timings)}


def main() -> None:
    """Run the training benchmark from the command line and write its JSON."""
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--quick", action="store_true",
                    help="2 interleaved fits per path of 1 untimed + 1 timed batch (else 1 warm-up + 4 fits of 1 + 3)")
    ap.add_argument("--cases", default=",".join(CASES))
    ap.add_argument("--batch", type=int, default=None, help="batch size (default: the demo trainer's, 8)")
    ap.add_argument("--memory", action=argparse.BooleanOptionalAction, default=True)
    ap.add_argument("--override", action="append", default=[], help="extra Hydra override (repeatable)")
    ap.add_argument("--out", default=str(ROOT / "reports" / "bench" / "training.json"))
    ap.add_argument("--repeats", type=int, default=None, help="timed fits per path (default 2 quick, 4 full)")
    ap.add_argument("--merge", action="store_true", help="keep the other cases' keys of an existing --out JSON")
    ap.add_argument("--memory-only", action="store_true",
                    help="only the memory figures, merged into an existing --out JSON")
    ap.add_argument("--memory-child", default=None, help=argparse.SUPPRESS)
    args = ap.parse_args()
    logging.basicConfig(level=logging.WARNING)
    for name in ("lightning", "lightning.pytorch", "lightning.fabric"):
        logging.getLogger(name).setLevel(logging.ERROR)
    warnings.filterwarnings("ignore")
    if args.memory_child:
        case, size, b, meta = args.memory_child.split(",")
        print(json.dumps(memory_child(case, int(size), int(b), bool(int(meta)))))
        return
    cases = [c for c in args.cases.split(",") if c]
    batch = args.batch or int(model_cfg("sensemapnet", "mse", []).datamodule.batch_size)
    out = Path(args.out)
    if args.memory_only:
        flat = json.loads(out.read_text()) if out.is_file() else {"hardware": cpu_summary()}
        flat.update(measure_memory(cases, batch, meta_640=True, timeout=900))
        save(out, flat)
        print(f"wrote {out}")
        return
    batches, repeats, warm_fits = (1, 2, 0) if args.quick else (3, 4, 1)
    repeats = args.repeats or repeats
    load_start = os.getloadavg()
    threads = speed.resolve_threads(model_cfg("sensemapnet", "mse", []).task.threads) or DEFAULT_THREADS
    peak = matmul_peak(threads)
    best_peak = max(peak.values())
    flat: dict[str, object] = {
        "input_size": DEMO_SIZE, "crop_size": DEMO_CROP, "batch": batch, "timed_batches_per_fit": batches,
        "fits_per_path": repeats, "warmup_fits_per_path": warm_fits, "untimed_batches_per_fit": 1,
        "device": "cpu", "overrides": " ".join(args.override),
        "reference_kind": "plain_fp32_eager_lightning_fit (trainer switches off, torch default threads)",
        "load_avg_at_start": [round(v, 2) for v in load_start], "hardware": cpu_summary(),
        "matmul_peak_gflops.fp32": round(peak["float32"], 1), "matmul_peak_gflops.bf16": round(peak["bfloat16"], 1),
        "matmul_peak_threads": threads,
        "note": ("CPU only. Both paths in one interleaved run (timing.interleaved); medians over the timed fits. "
                 "paper_hours = 300 epochs x 17,287 training samples at 640x640, validation excluded."),
    }  # fmt: skip
    if args.merge and out.is_file():
        flat = {**json.loads(out.read_text()), **{k: v for k, v in flat.items() if not k.startswith(("matmul", "load"))}}
    with tempfile.TemporaryDirectory(prefix="bench-training-") as tmp:
        names = synthetic_dataset(Path(tmp), (1 + batches) * batch, DEMO_CROP)
        for case in cases:
            t0 = time.perf_counter()
            r = bench_case(case, Path(tmp), names, batch, batches, repeats, warm_fits, args.override)
            print(f"{case:<24} tuned {r['tuned']:7.2f}/s  plain {r['plain']:7.2f}/s  x{r['tuned'] / r['plain']:.2f}"
                  f"  (same threads x{r['tuned'] / r['same']:.2f}; {r['threads']} vs {r['plain_threads']} threads, "
                  f"load {os.getloadavg()[0]:.1f}, {time.perf_counter() - t0:.0f} s)", flush=True)
            flat.update(case_keys(case, r, best_peak))
            flat[f"seconds.{case}"] = round(time.perf_counter() - t0, 1)
            save(out, flat)  # after every case: a long run stopped early keeps what it measured
    if args.memory:
        flat.update(measure_memory(cases, batch, meta_640=True, timeout=900))
    save(out, flat)
    print(f"wrote {out}")


def case_keys(case: str, r: dict, best_peak: float) -> dict[str, object]:
    """Flatten one case's results ``r`` into the JSON keys the issue names; memory is reported relative to
    ``best_peak``."""
    model, loss = split_case(case)
    flat: dict[str, object] = {
        f"train_samples_per_s.{case}": round(r["tuned"], 3),
        f"train_samples_per_s_fp32_eager.{case}": round(r["plain"], 3),
        f"train_speedup.{case}": round(r["tuned"] / r["plain"], 3),
        f"train_speedup_same_threads.{case}": round(r["tuned"] / r["same"], 3),
        # the reference: the same Lightning fit, fp32, eager, foreach Adam, torch's default threads
        f"train_speedup_ref_kind.{case}": "lightning_fit_fp32_eager",
        f"threads.{case}": {"tuned": r["threads"], "fp32_eager": r["plain_threads"]},
        f"precision.{case}": r["precision"],
        f"gflop_per_sample.{case}": round(r["flops_per_sample"] / 1e9, 3),
        f"mfu.{case}": round(r["flops_per_sample"] * r["tuned"] / 1e9 / best_peak, 4),
        f"params.{model}": r["params"],
        f"repeats.{case}": r["settings"]["repeats"],
        f"warmup.{case}": r["settings"]["warmup"],
    }
    if TABLE_LOSS[model] == loss:
        rate_640 = r["tuned"] / (PAPER["size"] / DEMO_SIZE) ** 2
        flat[f"paper_samples_per_s.{model}"] = round(rate_640, 5)
        flat[f"paper_hours.{model}"] = round(paper_hours(rate_640), 1)
        flat[f"paper_rate_source.{model}"] = f"tuned_{case}_at_{DEMO_SIZE}px_extrapolated_by_pixels"
    return flat


def save(out: Path, flat: dict) -> None:
    """Write the flat result JSON with the load average at the end of the run."""
    write_json(out, {**flat, "load_avg_at_end": [round(v, 2) for v in os.getloadavg()]}, indent=2)


if __name__ == "__main__":
    main()
