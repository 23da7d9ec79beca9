"""A forked worker inherits the job's SIGTERM handler; it must still die of SIGTERM (pool shutdown)."""

import multiprocessing as mp
import signal
import time

from sensemap_bench.tracking.signals import Terminated, install_sigterm, restore_sigterm


def _sleep_forever():
    time.sleep(60)


def test_forked_child_dies_of_sigterm_while_parent_raises_terminated():
    previous = install_sigterm()
    try:
        child = mp.get_context("fork").Process(target=_sleep_forever)
        child.start()
        time.sleep(0.2)
        child.terminate()
        child.join(10)
        assert child.exitcode == -signal.SIGTERM
        raised = False
        try:
            signal.raise_signal(signal.SIGTERM)
        except Terminated:
            raised = True
        assert raised
    finally:
        restore_sigterm(previous)


def _blocked_with_a_second_thread(lock):
    """A pool worker's shape: main thread blocked on a queue lock, another thread (torch, numba)
    that the kernel may hand the signal to; here it is the only thread that can take it."""
    import threading

    threading.Thread(target=time.sleep, args=(60,), daemon=True).start()
    signal.pthread_sigmask(signal.SIG_BLOCK, {signal.SIGTERM})  # the main thread never gets it
    lock.acquire()
    lock.acquire()  # blocks for good


def test_forked_child_dies_of_sigterm_even_when_another_thread_takes_it():
    previous = install_sigterm()
    try:
        ctx = mp.get_context("fork")
        child = ctx.Process(target=_blocked_with_a_second_thread, args=(ctx.Lock(),))
        child.start()
        time.sleep(0.3)
        child.terminate()
        child.join(10)
        alive = child.exitcode is None
        if alive:
            child.kill()
            child.join(5)
        assert not alive and child.exitcode == -signal.SIGTERM
    finally:
        restore_sigterm(previous)
