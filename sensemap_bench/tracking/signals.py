"""Signals during a tracked job: SIGTERM (e.g. SLURM pre-emption) raises ``Terminated`` in the main
thread, Ctrl-C raises ``KeyboardInterrupt`` once, and both are remembered, so the run lifecycle
(``tracking.run``) ends the run KILLED rather than FAILED. Forked workers get the default action."""

from __future__ import annotations

import os
import signal


class Terminated(BaseException):
    """Raised in the main thread on SIGTERM (e.g. SLURM pre-emption) so the run ends KILLED."""


#: Signals received since the current job's run opened. Lightning turns a KeyboardInterrupt into
#: ``SystemExit(1)``, so the exception alone cannot tell an interrupted job from a failed one.
_RECEIVED: list[int] = []


def clear_received() -> None:
    """Forget the signals of an earlier job (a new run opens)."""
    _RECEIVED.clear()


def install_sigterm():
    """Make SIGTERM raise ``Terminated`` in this process (forked children keep the default action); returns
    the previous handler, None off the main thread."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None

    owner = os.getpid()

    def handler(signum, frame):
        if os.getpid() != owner:
            # a forked worker (multiprocessing pool) inherited this handler: die as SIGTERM means,
            # so Pool.terminate() can reap it instead of unwinding a worker loop
            signal.signal(signum, signal.SIG_DFL)
            os.kill(os.getpid(), signum)
            return
        _RECEIVED.append(signum)
        raise Terminated(f"signal {signum}")

    global _FORK_HOOKED
    if not _FORK_HOOKED:
        # A forked child gets the default action at once: the handler above only runs when the
        # kernel hands SIGTERM to the child's main thread, and a pool worker blocked on its task
        # queue while a torch/numba thread takes the signal would never exit (Pool.terminate hangs).
        os.register_at_fork(after_in_child=_default_sigterm_in_child)
        _FORK_HOOKED = True
    previous = signal.signal(signal.SIGTERM, handler)
    _HANDLERS.add(handler)
    return previous


_FORK_HOOKED = False
_HANDLERS: set = set()


def _default_sigterm_in_child() -> None:
    if signal.getsignal(signal.SIGTERM) in _HANDLERS:
        signal.signal(signal.SIGTERM, signal.SIG_DFL)


def restore_sigterm(previous) -> None:
    """Put back the SIGTERM handler ``previous`` (None: leave it)."""
    if previous is not None:
        signal.signal(signal.SIGTERM, previous)


def install_sigint():
    """Ctrl-C raises ``KeyboardInterrupt`` as usual, and is remembered (see ``_RECEIVED``); further
    Ctrl-Cs while the job winds down are ignored, so its run still gets its status."""
    import threading

    if threading.current_thread() is not threading.main_thread():
        return None
    owner = os.getpid()

    def handler(signum, frame):
        if os.getpid() != owner:  # a forked worker: the parent stops it
            return
        if _RECEIVED:
            return
        _RECEIVED.append(signum)
        raise KeyboardInterrupt

    return signal.signal(signal.SIGINT, handler)


def restore_sigint(previous) -> None:
    """Put back the SIGINT handler ``previous`` (None: leave it)."""
    if previous is not None:
        signal.signal(signal.SIGINT, previous)


def interrupt_signal(exc: BaseException) -> int | None:
    """The signal that ended the job (SIGINT, SIGTERM), or None for an ordinary failure."""
    if _RECEIVED:
        return _RECEIVED[0]
    if isinstance(exc, KeyboardInterrupt):
        return signal.SIGINT
    if isinstance(exc, Terminated):
        return signal.SIGTERM
    return None
