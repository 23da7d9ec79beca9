"""What the training benchmark measures besides time: the FLOPs of one training step
(``torch.utils.flop_counter``), the matmul peak of this machine (the MFU denominator) and the peak of
live tensor storage (a CPU stand-in for the CUDA allocator's ``max_memory_allocated``)."""

from __future__ import annotations

import warnings
import weakref

import torch
from timing import interleaved

from sensemap_bench.train.module import split_batch, unknown_mask

DEFAULT_THREADS = torch.get_num_threads()


def step_flops(module, batch) -> float:
    """FLOPs of one training step's forward and backward (optimiser excluded), by ``flop_counter``."""
    from torch.utils.flop_counter import FlopCounterMode

    x, y = split_batch(batch)
    counter = FlopCounterMode(display=False)
    with counter:
        if hasattr(module, "discriminator"):  # LaMa: generator step, then discriminator step
            mask = unknown_mask(x)
            pred = torch.sigmoid(module.model(x))
            rec = module.reconstruction(pred, y, mask)
            fake_logits, fake_feats = module.discriminator(pred)
            with torch.no_grad():
                _, _real_feats = module.discriminator(y)
            loss = rec["recon"] + fake_logits.mean() + sum(f.mean() for f in fake_feats)
            loss.backward()
            real_in = y.detach().requires_grad_(True)
            real_logits, _ = module.discriminator(real_in)
            # R1's gradient by backward(inputs=...): FlopCounterMode's module hooks refuse autograd.grad
            # of a leaf ("A leaf node was passed to _will_engine_execute_node"); same FLOPs, and
            # create_graph on an input only (the warning about parameter cycles does not apply)
            with warnings.catch_warnings():
                warnings.filterwarnings("ignore", message="Using backward\\(\\) with create_graph=True")
                real_logits.sum().backward(create_graph=True, inputs=[real_in])
            grad = real_in.grad
            fake_d, _ = module.discriminator(pred.detach())
            (real_logits.mean() + grad.pow(2).mean() + fake_d.mean()).backward()
        else:
            module.criterion(module.model(x), y).backward()
    module.zero_grad(set_to_none=True)
    return float(counter.get_total_flops())


def matmul_peak(threads: int, size: int = 1024, repeats: int = 5) -> dict[str, float]:
    """Best GFLOP/s of a square matmul in fp32 and bf16 on ``threads`` threads (the MFU denominator)."""
    torch.set_num_threads(threads)
    a = torch.randn(size, size)
    fns = {str(dt).split(".")[-1]: (lambda x=a.to(dt): x @ x) for dt in (torch.float32, torch.bfloat16)}  # noqa: B008 - cast once, untimed
    t = interleaved(fns, repeats=repeats, warmup=1)
    torch.set_num_threads(DEFAULT_THREADS)
    return {k: 2 * size**3 / (v.best_ms / 1e3) / 1e9 for k, v in t.items()}


class LiveTensors(torch.utils._python_dispatch.TorchDispatchMode):
    """Peak bytes of live tensor storages created during the mode (a CPU stand-in for the CUDA
    allocator's ``max_memory_allocated``): each new storage is counted until it is freed."""

    def __init__(self):
        super().__init__()
        self.live = 0
        self.peak = 0
        self._seen: set[int] = set()

    def _track(self, t: torch.Tensor) -> None:
        storage = t.untyped_storage()
        key = storage.data_ptr() if t.device.type != "meta" else id(storage)
        if key in self._seen:
            return
        nbytes = storage.nbytes()
        self._seen.add(key)
        self.live += nbytes
        self.peak = max(self.peak, self.live)

        def free(key=key, nbytes=nbytes):
            self._seen.discard(key)
            self.live -= nbytes

        weakref.finalize(storage, free)

    def __torch_dispatch__(self, func, types, args=(), kwargs=None):
        out = func(*args, **(kwargs or {}))
        for t in out if isinstance(out, (tuple, list)) else (out,):
            if isinstance(t, torch.Tensor):
                self._track(t)
        return out
