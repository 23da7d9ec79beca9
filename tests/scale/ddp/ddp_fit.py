"""A tiny DDP fit driven by ``trainer=ddp`` (composed from conf/), inside the harness's tracked run,
on the Trainer the train task builds (``tasks.train.build_trainer``: strategy, nodes and sync BN
come from the config, with the task's checkpoint and MLflow callbacks).

Run as a script (Lightning re-launches the script once per extra device, with LOCAL_RANK set):
    python ddp_fit.py <out_dir> <tracking_uri>
Each rank writes rank<N>.json: world size, backend, the run id it logged to, a digest of its weights.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import lightning as L
import torch
from torch.utils.data import DataLoader, TensorDataset

from sensemap_bench.tasks.train import build_trainer
from sensemap_bench.tracking.run import tracked_run
from tests.helpers.config import compose_config


class Tiny(L.LightningModule):
    def __init__(self, run):
        super().__init__()
        self.net = torch.nn.Sequential(
            torch.nn.Conv2d(3, 4, 3, padding=1),
            torch.nn.BatchNorm2d(4),
            torch.nn.ReLU(),
            torch.nn.Conv2d(4, 1, 1),
        )
        self.run = run

    def training_step(self, batch, _):
        x, y = batch
        loss = torch.nn.functional.binary_cross_entropy_with_logits(self.net(x), y)
        self.run.log_metrics({"loss": float(loss)}, step=int(self.global_step))
        return loss

    def configure_optimizers(self):
        return torch.optim.SGD(self.parameters(), lr=0.1)


def main(out: Path, uri: str) -> None:
    cfg = compose_config(
        "trainer=ddp",
        "trainer.accelerator=cpu",
        "trainer.precision=32-true",
        "trainer.sync_batchnorm=false",
        "trainer.max_epochs=2",
        "trainer.deterministic=true",
        "task.name=ddp_check",
        f"tracking.uri={uri}",
        f"tracking.artifact_root={out / 'art'}",
    )
    g = torch.Generator().manual_seed(0)
    x = torch.rand(32, 3, 8, 8, generator=g)
    y = (x[:, :1] > 0.5).float()
    with tracked_run(cfg, task="ddp_check") as run:
        L.seed_everything(0, verbose=False)
        model = Tiny(run)
        trainer = build_trainer(cfg, run, out / "checkpoints", protocol="supervised")
        trainer.fit(model, DataLoader(TensorDataset(x, y), batch_size=4))
        digest = hashlib.sha256(
            b"".join(p.detach().numpy().tobytes() for p in model.parameters())
        ).hexdigest()
        backend = torch.distributed.get_backend() if torch.distributed.is_initialized() else None
        (out / f"rank{trainer.global_rank}.json").write_text(
            json.dumps(
                {
                    "rank": trainer.global_rank,
                    "world_size": trainer.world_size,
                    "backend": backend,
                    "strategy": type(trainer.strategy).__name__,
                    "run_id": run.run_id,
                    "steps": int(trainer.global_step),
                    "weights": digest,
                    "sync_batchnorm": isinstance(model.net[1], torch.nn.SyncBatchNorm),
                    "num_nodes": trainer.num_nodes,
                    "best_checkpoint": (out / "checkpoints" / "best.ckpt").is_file(),
                }
            )
        )


if __name__ == "__main__":
    main(Path(sys.argv[1]), sys.argv[2])
