"""Expensive read-only test inputs built once per test run, for every pytest-xdist worker.

Each worker is its own process with its own session fixtures; a fixture that trains a model or fills
a store would run once per worker. ``built_once`` builds into the run's shared temp folder (the
parent of the workers' own ones) under a file lock: the first worker to ask builds, the others wait
and reuse it.
"""

from __future__ import annotations

import os
import shutil
from collections.abc import Callable
from pathlib import Path

from filelock import FileLock


def built_once(tmp_path_factory, name: str, build: Callable[[Path], object]) -> Path:
    """The folder ``name``, filled by ``build(folder)`` once per run (atomically: a build that fails
    leaves nothing a later caller would take as done)."""
    base = tmp_path_factory.getbasetemp()
    root = base.parent if os.environ.get("PYTEST_XDIST_WORKER") else base
    folder = root / name
    done = root / f"{name}.done"
    with FileLock(str(root / f"{name}.lock")):
        if not done.is_file():
            shutil.rmtree(folder, ignore_errors=True)
            folder.mkdir(parents=True)
            build(folder)
            done.touch()
    return folder
