"""Errors raised in worker processes reach the parent as themselves, whatever their type.

A pool sends a worker's exception to the parent pickled. An exception that cannot make that trip (a
third-party type whose constructor takes other arguments than it stores) breaks the pool instead:
the parent sees ``BrokenProcessPool`` without the file or field the worker's message named.
"""

from __future__ import annotations

import functools
import pickle
from collections.abc import Callable
from typing import TypeVar

T = TypeVar("T")


class WorkerError(RuntimeError):
    """A worker's exception that could not be pickled, as its type name and message."""


def portable(exc: BaseException) -> BaseException:
    """``exc`` itself if it survives pickling, else a ``WorkerError`` carrying its type and message."""
    try:
        pickle.loads(pickle.dumps(exc))
        return exc
    except Exception:  # noqa: BLE001 - any pickling failure
        return WorkerError(f"{type(exc).__name__}: {exc}")


def portable_errors(fn: Callable[..., T]) -> Callable[..., T]:
    """Wrap a pool task so that what it raises reaches the parent (see ``portable``)."""

    @functools.wraps(fn)
    def wrapper(*args, **kwargs):
        try:
            return fn(*args, **kwargs)
        except Exception as exc:
            carried = portable(exc)
            if carried is exc:
                raise
            raise carried from None

    return wrapper
