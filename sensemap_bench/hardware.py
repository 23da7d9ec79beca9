"""What this CPU is good at, so that precision and memory format are chosen by capability.

Why: machines of one kind differ between sessions. Where the CPU has AMX or avx512_bf16, a bf16
matmul runs several times faster than fp32; where it has neither, bf16 is emulated and runs at about a
third of fp32. Nothing may assume one: ``fast_bf16()`` reads the CPU flags and confirms them with a
short measured probe (a square matmul in both precisions), cached per machine, torch version and
thread count under ``$SENSEMAP_CACHE`` (default ``~/.cache/sensemap_bench``).
"""

from __future__ import annotations

import contextlib
import functools
import hashlib
import json
import os
import platform
import time
from dataclasses import asdict, dataclass
from pathlib import Path

BF16_FLAGS = ("amx_bf16", "avx512_bf16")
#: the AVX-512 subset oneDNN calls ``avx512_core``; below it, OpenVINO's CPU plugin runs large transposed
#: convolutions in fp32 even in an int8 graph (``models/subpixel.py``)
AVX512_CORE_FLAGS = ("avx512f", "avx512bw", "avx512vl", "avx512dq")
_RECORDED_FLAGS = ("avx2", "avx512f", "avx512bw", "avx512vl", "avx512dq", "avx512_bf16", "avx512_vnni", "avx_vnni",
                   "amx_tile", "amx_bf16", "amx_int8", "fma")


def _cpuinfo_field(name: str) -> str | None:
    """The first ``name : value`` of ``/proc/cpuinfo`` (None where the file or the field is absent)."""
    with contextlib.suppress(OSError):
        for line in Path("/proc/cpuinfo").read_text().splitlines():
            if line.startswith(name):
                return line.split(":", 1)[1].strip()
    return None


def cpu_model() -> str:
    """The CPU's model name (``/proc/cpuinfo``), or ``platform.processor()`` elsewhere."""
    return _cpuinfo_field("model name") or platform.processor() or platform.machine()


@functools.lru_cache(maxsize=1)
def cpu_flags() -> frozenset[str]:
    """Every flag the kernel reports for this CPU (empty where ``/proc/cpuinfo`` is absent)."""
    return frozenset((_cpuinfo_field("flags") or "").split())


def avx512_core() -> bool:
    """True where the CPU has every flag of :data:`AVX512_CORE_FLAGS`."""
    return set(AVX512_CORE_FLAGS) <= cpu_flags()


def cpu_summary() -> dict:
    """What a benchmark JSON records about the machine: model, cores, the flags that decide precision,
    load, torch version and threads."""
    import torch

    return {
        "cpu_model": cpu_model(),
        "cpu_count": os.cpu_count(),
        "cpu_flags": sorted(f for f in _RECORDED_FLAGS if f in cpu_flags()),
        "torch_version": torch.__version__,
        "torch_threads": torch.get_num_threads(),
        "loadavg_1m": round(os.getloadavg()[0], 2),
    }


@dataclass(frozen=True)
class Bf16Probe:
    """Measured matmul speed of bf16 against fp32 on this machine."""

    flags: tuple[str, ...]  # the bf16-capable flags this CPU has
    fp32_ms: float
    bf16_ms: float

    @property
    def speedup(self) -> float:
        """fp32 time over bf16 time: above 1 means bf16 is faster here."""
        return self.fp32_ms / self.bf16_ms

    @property
    def fast(self) -> bool:
        """bf16 pays only where the hardware has it *and* it measures at least 1.2x faster."""
        return bool(self.flags) and self.speedup >= 1.2


def _measure(size: int = 512, repeats: int = 5) -> tuple[float, float]:
    import torch

    a = torch.randn(size, size)
    out = {}
    for dtype in (torch.float32, torch.bfloat16):
        x = a.to(dtype)
        x @ x
        best = float("inf")
        for _ in range(repeats):
            t0 = time.perf_counter()
            x @ x
            best = min(best, time.perf_counter() - t0)
        out[dtype] = best * 1e3
    return out[torch.float32], out[torch.bfloat16]


def _cache_file() -> Path:
    import torch

    key = json.dumps([cpu_model(), sorted(cpu_flags() & set(_RECORDED_FLAGS)), torch.__version__,
                      torch.get_num_threads()])
    root = Path(os.environ.get("SENSEMAP_CACHE", Path.home() / ".cache" / "sensemap_bench"))
    return root / f"bf16-probe-{hashlib.sha256(key.encode()).hexdigest()[:16]}.json"


@functools.lru_cache(maxsize=1)
def bf16_probe() -> Bf16Probe:
    """The probe for this machine, measured once and cached (a corrupt cache file is re-measured)."""
    flags = tuple(f for f in BF16_FLAGS if f in cpu_flags())
    path = _cache_file()
    with contextlib.suppress(OSError, ValueError, TypeError, KeyError):  # absent or corrupt: measure again
        data = json.loads(path.read_text())
        return Bf16Probe(flags=tuple(data["flags"]), fp32_ms=float(data["fp32_ms"]), bf16_ms=float(data["bf16_ms"]))
    fp32_ms, bf16_ms = _measure() if flags else (1.0, float("inf"))
    probe = Bf16Probe(flags=flags, fp32_ms=fp32_ms, bf16_ms=bf16_ms)
    with contextlib.suppress(OSError):  # an unwritable cache only costs a re-measurement next time
        path.parent.mkdir(parents=True, exist_ok=True)
        tmp = path.with_suffix(f".{os.getpid()}.tmp")
        tmp.write_text(json.dumps(asdict(probe)))
        os.replace(tmp, path)
    return probe


def fast_bf16() -> bool:
    """True where bf16 autocast should be the default on this CPU."""
    return bf16_probe().fast
