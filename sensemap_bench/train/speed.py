"""The trainer's speed switches (``task.threads``, ``trainer.precision: auto``,
``task.channels_last``, ``optimizer.fused``, ``datamodule.cache``), resolved per machine.

Why each exists (measured with ``benchmarks/training.py`` and ``torch.profiler``; see the issue-14
section of ``train/README.md``):

* **threads** — on a CPU shared with other jobs, two intra-op threads on two busy cores spin and wait
  for each other: one SenseMapNet + hybrid step took 43 s of wall (9 s CPU) with 2 threads and 7.8 s
  (1.9 s CPU) with 1 thread at load 17. ``auto`` uses the cores the load average leaves free (at
  least 1, at most all): both threads on an idle machine, one on a busy one. Changes only the order
  of float reductions.
* **precision auto** — ``bf16-mixed`` where ``hardware.fast_bf16()`` says bf16 is fast (AMX /
  avx512_bf16, confirmed by a measured probe), else ``32-true`` (emulated bf16 is ~3× slower).
  Changes numerics: a switch, tested against fp32 within a tolerance.
* **channels_last auto** — only with bf16 (oneDNN's blocked bf16 kernels want NHWC; in fp32 it
  measured no faster here).
* **fused Adam** — one kernel per step instead of ~10 foreach ops over every parameter (Adam was
  10 % of a SenseMapNet step and 13 % of a UNet step; fused: 5-6× less). Same update up to rounding.
* **cache_decoded** — each sample's PNGs are decoded once and kept (identical tensors).
"""

from __future__ import annotations

import logging
import os

import torch

log = logging.getLogger(__name__)

AUTO = "auto"


def free_cores(load: float | None = None, cores: int | None = None) -> int:
    """Cores not busy with other processes, by the 1-minute load average: in [1, cores]."""
    cores = cores or os.cpu_count() or 1
    load = os.getloadavg()[0] if load is None else load
    return max(1, min(cores, cores - int(round(load))))  # noqa: RUF046 - numpy<2 rounds to float


def resolve_threads(value) -> int | None:
    """``task.threads``: ``auto`` → :func:`free_cores`; an int → that; null → torch's default."""
    if value is None:
        return None
    if str(value) == AUTO:
        return free_cores()
    n = int(value)
    if n < 1:
        raise ValueError(f"task.threads must be auto, null or >= 1, got {value!r}")
    return n


def apply_threads(value) -> int:
    """Set torch's intra-op threads from ``task.threads``; returns the count in use."""
    n = resolve_threads(value)
    if n is not None:
        torch.set_num_threads(n)
    return torch.get_num_threads()


def resolve_precision(value: str, accelerator: str = "cpu") -> str:
    """``trainer.precision``: ``auto`` → ``bf16-mixed`` on a CPU with fast bf16, else ``32-true``."""
    if str(value) != AUTO:
        return str(value)
    if accelerator != "cpu":
        return "bf16-mixed"
    from sensemap_bench.hardware import fast_bf16

    return "bf16-mixed" if fast_bf16() else "32-true"


def resolve_channels_last(value, precision: str) -> bool:
    """``task.channels_last``: ``auto`` → with bf16 only; true/false as given."""
    if str(value) == AUTO:
        return precision.startswith("bf16")
    return bool(value)
