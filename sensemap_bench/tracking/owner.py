"""Which process owns an MLflow run, whether it still lives, and a lock per job configuration.

A SIGKILLed job (OOM killer, ``kill -9``, a lost node) cannot end its run: it stays RUNNING for ever.
Every run therefore records its owner (host, pid, process start time); a later job on the same host
marks the RUNNING runs whose owner is gone KILLED, with a tag saying why. The start time (boot id and
clock ticks since boot, from ``/proc``) tells a reused pid from the original process.

Two identical resumable jobs (same config → same run key, same checkpoint folder) started together
would both adopt the same unfinished run; ``job_lock`` lets only one of them run at a time.
"""

from __future__ import annotations

import contextlib
import datetime as dt
import fcntl
import logging
import os
import socket
from collections.abc import Iterator, Mapping
from dataclasses import dataclass
from pathlib import Path

from hydra.errors import CompactHydraException

log = logging.getLogger(__name__)

TAG_HOST = "sensemap.owner.host"
TAG_PID = "sensemap.owner.pid"
TAG_STARTED = "sensemap.owner.started"
TAG_PROC_START = "sensemap.owner.proc_start"
TAG_KILLED_REASON = "sensemap.killed_reason"


class JobLocked(CompactHydraException, RuntimeError):
    """An identical job holds the lock; the message names its pid and the lock file."""


@dataclass(frozen=True)
class Owner:
    """The process that owns a run, so another process can tell whether it is still alive."""
    host: str
    pid: int
    started: str  # ISO 8601, for people
    proc_start: str  # "<boot id>/<ticks since boot>", for the liveness check ("" where /proc is absent)

    def tags(self) -> dict[str, str]:
        """The owner as run tags."""
        return {
            TAG_HOST: self.host,
            TAG_PID: str(self.pid),
            TAG_STARTED: self.started,
            TAG_PROC_START: self.proc_start,
        }


def _boot_id() -> str:
    try:
        return Path("/proc/sys/kernel/random/boot_id").read_text().strip()
    except OSError:
        return ""


def _proc_stat(pid: int) -> tuple[str, int] | None:
    """(state, start ticks since boot) of ``pid`` from ``/proc/<pid>/stat``; None if unreadable."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2 :].split()  # after "pid (comm) "; comm may hold spaces
    return fields[0], int(fields[19])


def proc_start(pid: int) -> str:
    """Boot id and start time of process ``pid``: unlike the pid, unique across reuse and reboots ("" without
    /proc)."""
    stat = _proc_stat(pid)
    boot = _boot_id()
    return f"{boot}/{stat[1]}" if stat and boot else ""


def this_process() -> Owner:
    """The owner record of the running process."""
    pid = os.getpid()
    started = dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat()
    return Owner(socket.gethostname(), pid, started, proc_start(pid))


def owner_alive(tags: Mapping[str, str]) -> bool | None:
    """True / False for a run owned by a process of this host; None when it cannot be told
    (another host, or a run from before owners were recorded)."""
    host, pid = tags.get(TAG_HOST), tags.get(TAG_PID)
    if not host or not pid or host != socket.gethostname():
        return None
    pid_n = int(pid)
    recorded = tags.get(TAG_PROC_START, "")
    if recorded and recorded.split("/", 1)[0] != _boot_id():
        return False  # the host rebooted since
    try:
        os.kill(pid_n, 0)
    except ProcessLookupError:
        return False
    except PermissionError:
        pass  # exists, another user's
    stat = _proc_stat(pid_n)
    if stat is not None and stat[0] in ("Z", "X"):
        return False  # dead, not yet reaped
    # a recorded start time that differs: the pid was reused by a later process
    return not (recorded and stat is not None and recorded != proc_start(pid_n))


def reconcile(client, experiment_ids: list[str], by_run: str) -> list[str]:
    """Mark this host's RUNNING runs whose owner is gone KILLED; returns their ids."""
    from sensemap_bench.tracking.store import with_retry

    host = socket.gethostname()
    stale = with_retry(client.search_runs)(
        experiment_ids,
        filter_string=f"attributes.status = 'RUNNING' and tags.`{TAG_HOST}` = '{host}'",
        max_results=1000,
    )
    now = dt.datetime.now(dt.timezone.utc).replace(microsecond=0).isoformat()
    ended = []
    for r in stale:
        if r.info.run_id == by_run or owner_alive(r.data.tags) is not False:
            continue
        t = r.data.tags
        reason = (
            f"owner process {t.get(TAG_PID)} on {t.get(TAG_HOST)} (started {t.get(TAG_STARTED, '?')}) "
            f"ended without closing the run (killed?); marked KILLED at {now} by run {by_run}"
        )
        with_retry(client.set_tag)(r.info.run_id, TAG_KILLED_REASON, reason)
        with_retry(client.set_terminated)(r.info.run_id, status="KILLED")
        log.warning("run %s was left RUNNING by a dead process: %s", r.info.run_id, reason)
        ended.append(r.info.run_id)
    return ended


@contextlib.contextmanager
def job_lock(folder: Path, key: str, what: str) -> Iterator[Path]:
    """Hold ``<folder>/<key>.lock`` for the job's lifetime; an identical job running: ``JobLocked``."""
    folder.mkdir(parents=True, exist_ok=True)
    path = folder / f"{key}.lock"
    with open(path, "a+") as handle:  # closing it releases the lock
        try:
            fcntl.flock(handle, fcntl.LOCK_EX | fcntl.LOCK_NB)
        except BlockingIOError:
            handle.seek(0)
            holder = handle.read().strip() or "?"
            raise JobLocked(
                f"an identical {what} job (same config, run key {key}) is running: process {holder} holds "
                f"{path}; wait for it to end, or change the config"
            ) from None
        handle.seek(0)
        handle.truncate()
        handle.write(f"{os.getpid()} on {socket.gethostname()}\n")
        handle.flush()
        yield path
