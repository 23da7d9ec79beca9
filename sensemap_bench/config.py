"""Where the configs live and the few OmegaConf resolvers they use.

Configs sit in ``conf/`` at the top of a checkout and are packaged into the wheel as
``sensemap_bench/conf``, so an installed package runs outside a checkout too.
"""

from __future__ import annotations

import os
from pathlib import Path

from omegaconf import OmegaConf

PACKAGE_DIR = Path(__file__).resolve().parent


def conf_dir() -> Path:
    """The packaged config folder if present (wheel install), else the checkout's ``conf/``."""
    for candidate in (PACKAGE_DIR / "conf", PACKAGE_DIR.parent / "conf"):
        if (candidate / "config.yaml").is_file():
            return candidate
    raise FileNotFoundError(f"no config.yaml under {PACKAGE_DIR / 'conf'} or {PACKAGE_DIR.parent / 'conf'}")


def project_root() -> Path:
    """The directory results are written under: $SENSEMAP_ROOT, else the original working directory.

    Hydra may change the working directory of a job, so the original one is asked from Hydra when a
    Hydra app is running.
    """
    env = os.environ.get("SENSEMAP_ROOT")
    if env:
        return Path(env).resolve()
    from hydra.core.hydra_config import HydraConfig

    if HydraConfig.initialized():
        return Path(HydraConfig.get().runtime.cwd).resolve()
    return Path.cwd().resolve()


def register_resolvers() -> None:
    """The ``sb.root`` resolver and the structured schemas the config groups name (``world/schema``)."""
    from sensemap_bench.world.config import register_schema

    if not OmegaConf.has_resolver("sb.root"):
        OmegaConf.register_new_resolver("sb.root", lambda: str(project_root()))
    register_schema()


register_resolvers()
