"""How a failed job reads on the terminal: one line naming the error, the traceback kept in the run.

Kept apart from the run lifecycle (``tracking/run.py``) because the app's config checks raise the
same one-line error before any run exists.
"""

from __future__ import annotations

import os
import re
from pathlib import Path

from hydra.errors import CompactHydraException, InstantiationException


class JobFailed(CompactHydraException):
    """A job's error as the app prints it: one line (type and message); the traceback is the run's
    ``error/traceback.txt`` artifact. Raised from the original exception (``__cause__``)."""


def compact_errors() -> bool:
    """True inside a job of the Hydra app (not the compose API, not ``HYDRA_FULL_ERROR=1``)."""
    if os.environ.get("HYDRA_FULL_ERROR") == "1":
        return False
    try:
        from hydra.core.hydra_config import HydraConfig

        return HydraConfig.initialized() and Path(str(HydraConfig.get().runtime.output_dir)).is_dir()
    except Exception:  # noqa: BLE001 - no Hydra runtime: leave exceptions alone
        return False


def error_line(exc: Exception) -> str:
    """``<type>: <message>`` of the error a user should read. Hydra's ``instantiate`` wraps a
    constructor's own error (the one naming the file or field) in a three-line
    ``InstantiationException``; that one is shown instead, with the config node it was building."""
    where = ""
    while isinstance(exc, InstantiationException) and isinstance(exc.__cause__, Exception):
        key = re.search(r"full_key: (\S+)", str(exc))
        where = f" (building {key.group(1)})" if key else where
        exc = exc.__cause__
    return f"{type(exc).__name__}: {exc}{where}"
