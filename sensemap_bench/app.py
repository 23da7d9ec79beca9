"""The Hydra application: ``python -m sensemap_bench task=<name> ...``.

A task is a config (``conf/task/<name>.yaml``) whose ``run`` node instantiates to a callable
``run(cfg, tracked_run)``; the app opens the job's MLflow run around it.
"""

from __future__ import annotations

import logging

import hydra
from hydra.utils import instantiate
from omegaconf import DictConfig

from sensemap_bench.config import conf_dir, register_resolvers
from sensemap_bench.config_checks import ConfigError, check_config, check_resolvable
from sensemap_bench.tracking import tracked_run
from sensemap_bench.tracking.job_errors import JobFailed, compact_errors

log = logging.getLogger("sensemap_bench")


def run_task(cfg: DictConfig):
    """Run the configured task inside its MLflow run and return what the task returns."""
    task_fn = instantiate(cfg.task.run)
    try:
        check_resolvable(cfg)  # before the run opens: its key is the resolved config
    except ConfigError as exc:
        if compact_errors():
            raise JobFailed(f"{type(exc).__name__}: {exc} (no MLflow run was opened)") from None
        raise
    with tracked_run(cfg, task=cfg.task.name, resume=bool(cfg.task.get("resume", False))) as run:
        log.info("task=%s mlflow_run=%s", cfg.task.name, run.run_id)
        check_config(cfg)  # inside the run: a bad value ends it FAILED with a one-line reason
        return task_fn(cfg, run)


register_resolvers()


@hydra.main(version_base="1.3", config_path=str(conf_dir()), config_name="config")
def main(cfg: DictConfig):
    """Hydra entry point: run the task the composed config selects and return its result."""
    return run_task(cfg)
