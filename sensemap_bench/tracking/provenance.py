"""What a run records about where it came from: git state, package version, Hydra choices."""

from __future__ import annotations

import contextlib
import getpass
import os
import subprocess
import sys
from importlib import metadata
from pathlib import Path

from omegaconf import DictConfig, OmegaConf


def git_state(root: Path) -> dict[str, str]:
    """Commit and dirty flag (tracked files changed) of the checkout at ``root``; "unknown" outside git."""
    def git(*args: str) -> str:
        return subprocess.run(
            ["git", *args], cwd=root, capture_output=True, text=True, timeout=10, check=False
        ).stdout.strip()

    try:
        commit = git("rev-parse", "HEAD") or "unknown"
        dirty = bool(git("status", "--porcelain", "--untracked-files=no"))
    except (OSError, subprocess.SubprocessError):
        return {"git_commit": "unknown", "git_dirty": "unknown"}
    return {"git_commit": commit, "git_dirty": str(dirty).lower()}


def code_root() -> Path | None:
    """The checkout the running code comes from (git state describes the code, not the cwd)."""
    here = Path(__file__).resolve().parents[2]
    return here if (here / ".git").exists() else None


def global_rank() -> int:
    """This process's rank in a distributed job (0 when not distributed).

    Lightning's DDP re-launches the app once per extra device (``LOCAL_RANK``/``NODE_RANK``);
    SLURM starts one task per GPU (``SLURM_PROCID`` with ``SLURM_NTASKS`` > 1); torchrun sets ``RANK``.
    """
    env = os.environ
    if int(env.get("SLURM_NTASKS", "1") or 1) > 1 and int(env.get("SLURM_PROCID", "0") or 0) > 0:
        return int(env["SLURM_PROCID"])
    for var in ("RANK", "LOCAL_RANK", "NODE_RANK", "GROUP_RANK"):
        value = env.get(var, "0") or "0"
        if value.isdigit() and int(value) > 0:
            return int(value)
    return 0


def package_version() -> str:
    """The installed sensemap-bench version, or "unknown"."""
    try:
        return metadata.version("sensemap-bench")
    except metadata.PackageNotFoundError:
        return "unknown"


def flatten(cfg: DictConfig, max_len: int = 6000) -> dict[str, str]:
    """Dotted-key view of a resolved config, as MLflow params (values cut to MLflow's length limit)."""
    out: dict[str, str] = {}

    def walk(node, prefix: str) -> None:
        if isinstance(node, dict):
            if not node and prefix:
                out[prefix] = "{}"
            for key, value in node.items():
                walk(value, f"{prefix}.{key}" if prefix else str(key))
        else:
            out[prefix] = str(node)[:max_len]

    walk(OmegaConf.to_container(cfg, resolve=True), "")
    return out


def hydra_choices() -> dict[str, str]:
    """The config group choices of the running Hydra app (hydra's own groups left out); empty outside Hydra."""
    try:
        from hydra.core.hydra_config import HydraConfig

        if HydraConfig.initialized():
            return {
                k: str(v) for k, v in HydraConfig.get().runtime.choices.items() if not k.startswith("hydra/")
            }
    except Exception:  # noqa: BLE001 - compose API without Hydra runtime
        return {}
    return {}


def entry_point() -> str:
    """How this process was started, as a user would type it (``python -m sensemap_bench``, a script)."""
    argv0 = Path(sys.argv[0]) if sys.argv and sys.argv[0] else None
    if argv0 is None or argv0.name in ("-c", ""):
        return "python"
    if argv0.name == "__main__.py":
        return f"python -m {argv0.parent.name}"
    return argv0.name


def mlflow_source_tags(commit: str) -> dict[str, str]:
    """MLflow's own source tags (the runs table's Source column, the run page's git commit).

    ``MlflowClient.create_run`` sets none of them (the fluent API would, from ``sys.argv``).
    """
    tags = {"mlflow.source.type": "LOCAL", "mlflow.source.name": entry_point()}
    if commit and commit != "unknown":
        tags["mlflow.source.git.commit"] = commit
    with contextlib.suppress(KeyError, OSError):  # no user name in this environment: leave the tag out
        tags["mlflow.user"] = getpass.getuser()
    return tags
