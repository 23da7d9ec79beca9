"""The MLflow store: URI resolution, experiment lookup, and retries on a busy sqlite file."""

from __future__ import annotations

import functools
import logging
import os
import random
import socket
import time
import urllib.parse
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

from hydra.errors import CompactHydraException

log = logging.getLogger(__name__)
T = TypeVar("T")

os.environ.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")


class TrackingUnavailable(CompactHydraException, RuntimeError):
    """The tracking URI cannot be reached; the message names the URI.

    A ``CompactHydraException``, so the app prints this one line instead of a stack trace.
    """


DEFAULT_PORTS = {"http": 80, "https": 443, "postgresql": 5432, "mysql": 3306, "mssql": 1433}


def redact(uri: str) -> str:
    """``uri`` with any password replaced by ``***`` (safe for messages and logs)."""
    parts = urllib.parse.urlsplit(uri)
    if parts.password is None:
        return uri
    netloc = parts.netloc.replace(f":{parts.password}@", ":***@", 1)
    return urllib.parse.urlunsplit(parts._replace(netloc=netloc))


def check_reachable(uri: str, timeout: float = 5.0) -> None:
    """Fail fast, in one line, when a networked store (server or database) accepts no connection.

    MLflow's HTTP client retries a refused connection for minutes and SQLAlchemy for a while too;
    a TCP probe first turns a wrong host/port into an immediate, readable error.
    """
    parts = urllib.parse.urlsplit(uri)
    scheme = parts.scheme.split("+", 1)[0]
    if scheme not in DEFAULT_PORTS:
        return
    try:
        host, port = parts.hostname, parts.port or DEFAULT_PORTS[scheme]
    except ValueError as exc:
        raise TrackingUnavailable(f"MLflow tracking URI {redact(uri)!r} is malformed: {exc}") from None
    if not host:
        raise TrackingUnavailable(f"MLflow tracking URI {redact(uri)!r} names no host")
    try:
        socket.create_connection((host, port), timeout=timeout).close()
    except OSError as exc:
        reason = exc.strerror or type(exc).__name__
        raise TrackingUnavailable(
            f"MLflow tracking URI {redact(uri)!r} cannot be reached ({host}:{port}: {reason}); "
            "start the server (make server) or set tracking.uri / MLFLOW_TRACKING_URI"
        ) from None


def resolve_tracking_uri(uri: str | None, root: str | Path) -> str:
    """Make a relative ``sqlite:///file.db`` absolute against ``root`` (Hydra may have changed cwd).

    ``sqlite:///mlflow.db`` is relative, ``sqlite:////abs/mlflow.db`` absolute (SQLAlchemy's rule).
    Anything else (http, postgresql, file) is returned unchanged.
    """
    uri = uri or "sqlite:///mlflow.db"
    prefix = "sqlite:///"
    if uri.startswith(prefix):
        path = uri[len(prefix) :]
        query = ""
        if "?" in path:
            path, query = path.split("?", 1)
            query = "?" + query
        if not path.startswith("/"):
            path = str((Path(root) / path).resolve())
        return prefix + path + query
    return uri


def sqlite_path(uri: str) -> Path | None:
    """The file of a ``sqlite:///`` URI (None for other stores and in-memory databases)."""
    if not uri.startswith("sqlite:///"):
        return None
    path = uri[len("sqlite:///") :].split("?", 1)[0]
    return Path(path) if path and path != ":memory:" else None


def check_sqlite_path(uri: str, create_dirs: bool = False) -> None:
    """One line instead of a fresh store made somewhere unintended, or SQLAlchemy's traceback.

    A missing folder is an error unless ``create_dirs`` (``tracking.create_dirs: true``): a mistyped
    ``sqlite:////nonexistent/dir/x.db`` would otherwise create folders and an empty store there. A
    store sqlite cannot write (file or folder, which holds its journal) is named as read-only.
    """
    path = sqlite_path(uri)
    if path is None:
        return
    folder = path.parent
    if not folder.is_dir():
        if not create_dirs:
            raise TrackingUnavailable(
                f"MLflow tracking URI {redact(uri)!r}: folder {folder} does not exist "
                "(a typo? set tracking.create_dirs=true to create it)"
            )
        folder.mkdir(parents=True, exist_ok=True)
    if path.exists() and not os.access(path, os.W_OK):
        raise TrackingUnavailable(f"MLflow tracking URI {redact(uri)!r}: store {path} is read-only "
                                  "(no write permission); point tracking.uri at a store you can write")
    if not os.access(folder, os.W_OK):
        raise TrackingUnavailable(f"MLflow tracking URI {redact(uri)!r}: folder {folder} of the store is "
                                  "read-only (sqlite writes its journal there); point tracking.uri elsewhere")


def is_locked_error(exc: BaseException) -> bool:
    """Whether ``exc`` says the store is busy or locked, i.e. worth retrying."""
    text = str(exc).lower()
    return "database is locked" in text or "database table is locked" in text or "busy" in text


def with_retry(fn: Callable[..., T], attempts: int = 12, base_delay: float = 0.05) -> Callable[..., T]:
    """Retry ``fn`` with jittered exponential backoff while sqlite says the database is locked."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        for attempt in range(attempts):
            try:
                return fn(*args, **kwargs)
            except Exception as exc:
                if attempt == attempts - 1 or not is_locked_error(exc):
                    raise
                delay = min(base_delay * (2**attempt) * (0.5 + random.random()), 5.0)
                log.info("store busy (%s); retry %d in %.2fs", first_line(exc), attempt + 1, delay)
                time.sleep(delay)
        raise AssertionError("unreachable")

    return wrapper


#: MLflow 3's UI opens an experiment of this kind on its runs table (untagged ones on the GenAI
#: "send your first trace" page, with the runs under "Model training").
EXPERIMENT_KIND_TAG = "mlflow.experimentKind"
EXPERIMENT_KIND = "custom_model_development"


def ensure_experiment(client, name: str, artifact_root: str | None, uri: str) -> str:
    """The id of experiment ``name``, created (with a local artifact root for sqlite) if absent, and
    tagged as model development."""
    try:
        exp = with_retry(client.get_experiment_by_name)(name)
    except Exception as exc:  # noqa: BLE001 - turn connection noise into one line
        raise TrackingUnavailable(
            f"MLflow tracking URI {redact(uri)!r} cannot be used: {first_line(exc)}"
        ) from None
    if exp is not None:
        if exp.tags.get(EXPERIMENT_KIND_TAG) != EXPERIMENT_KIND:  # a store made before the tag existed
            with_retry(client.set_experiment_tag)(exp.experiment_id, EXPERIMENT_KIND_TAG, EXPERIMENT_KIND)
        return exp.experiment_id
    location = None
    if artifact_root and uri.startswith("sqlite:"):
        Path(artifact_root).mkdir(parents=True, exist_ok=True)
        location = Path(artifact_root).resolve().as_uri()
    try:
        return with_retry(client.create_experiment)(
            name, artifact_location=location, tags={EXPERIMENT_KIND_TAG: EXPERIMENT_KIND}
        )
    except Exception as exc:  # noqa: BLE001 - a concurrent job may have created it first
        exp = with_retry(client.get_experiment_by_name)(name)
        if exp is None:
            raise TrackingUnavailable(
                f"cannot create experiment {name!r} at {redact(uri)!r}: {first_line(exc)}"
            ) from None
        return exp.experiment_id


def first_line(exc: BaseException) -> str:
    """The first line of ``exc``'s message (its type name if empty), for one-line errors."""
    text = str(exc).strip().splitlines()
    return text[0] if text else type(exc).__name__
