"""The project's config composed the way the app composes it (``conf/``, Hydra's compose API)."""

from __future__ import annotations

from hydra import compose, initialize_config_dir
from omegaconf import DictConfig

from sensemap_bench.config import conf_dir


def compose_config(*overrides: str, hydra: bool = False) -> DictConfig:
    """``config.yaml`` with ``overrides``; ``hydra=True`` keeps the ``hydra`` node (launchers, job name).

    Tests take it through the ``compose`` fixture (tests/conftest.py); scripts the tests start
    (tests/scale/ddp) import it.
    """
    with initialize_config_dir(str(conf_dir()), version_base="1.3"):
        return compose("config", overrides=list(overrides), return_hydra_config=hydra)
