"""A warm start for the app processes of the end-to-end tests (``run_app`` and ``start_app`` in
``tests.helpers.app``).

Every ``python -m sensemap_bench`` begins by importing torch, Lightning, torchmetrics and MLflow:
about 20 s of CPU on two cores, more than most test jobs then need. This server (one per test
process) imports them once and forks one process per app run. That process is like a fresh one: its
own working directory, environment, ``sys.path`` (from ``PYTHONPATH``), arguments, stdout/stderr,
process group (a signal to it reaches the app and its pool workers), torch threads from
``OMP_NUM_THREADS``; it runs ``sensemap_bench`` as ``__main__`` and exits with the app's exit
status after the atexit handlers. The server also builds the seeded random backbones of seed 0 (what
``pretrained: false`` jobs build, ``metrics.backbones``), on one torch thread. Beyond imports that is
all it ever ran: no OpenMP pool and no other thread exist when it forks, so forking it is safe.
``SENSEMAP_TEST_COLD=1`` starts every app cold instead.
"""

from __future__ import annotations

import atexit
import contextlib
import io
import os
import signal
import subprocess
import sys
import time
from multiprocessing.connection import Client, Listener
from pathlib import Path

PRELOAD = ("torch", "lightning", "torchmetrics", "mlflow", "mlflow.tracking", "pandas", "matplotlib",
           "sensemap_bench.app", "sensemap_bench.tasks.train",
           # the sqlite store every run opens (it brings SQLAlchemy, Alembic's migrations, MLflow's models
           # and tracing): ~2 s per app run
           "mlflow.store.tracking.sqlalchemy_store", "alembic.command", "sqlalchemy.dialects.sqlite")
#: thread settings the server must not fix for its children (each child applies its own)
THREAD_VARS = ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS")


def _streams(req: dict) -> None:
    null = os.open(os.devnull, os.O_RDONLY)
    os.dup2(null, 0)
    out = os.open(req["stdout"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(out, 1)
    err = out
    if req["stderr"] != req["stdout"]:
        err = os.open(req["stderr"], os.O_WRONLY | os.O_CREAT | os.O_TRUNC, 0o644)
    os.dup2(err, 2)
    unbuffered = bool(os.environ.get("PYTHONUNBUFFERED"))
    for fd, name in ((1, "stdout"), (2, "stderr")):
        raw = io.FileIO(fd, "w", closefd=False)
        stream = io.TextIOWrapper(raw if unbuffered else io.BufferedWriter(raw), encoding="utf-8",
                                  errors="backslashreplace" if fd == 2 else "strict",
                                  write_through=unbuffered or fd == 2, line_buffering=fd == 2)
        setattr(sys, name, stream)
        setattr(sys, f"__{name}__", stream)


def _child(req: dict) -> None:
    """In the forked process: become the requested app process, run the app, exit with its status."""
    os.setpgid(0, 0)
    os.chdir(req["cwd"])
    os.environ.clear()
    os.environ.update(req["env"])
    _streams(req)
    extra = [p for p in os.environ.get("PYTHONPATH", "").split(os.pathsep) if p]
    sys.path[:] = [req["cwd"], *extra, *[p for p in sys.path if p not in extra and p not in ("", ".")]]
    import torch

    torch.set_num_threads(int(os.environ.get("OMP_NUM_THREADS") or _DEFAULT_THREADS))
    import runpy

    import sensemap_bench

    sys.argv = [str(Path(sensemap_bench.__file__).with_name("__main__.py")), *req["args"]]
    code = 0
    try:
        runpy.run_module("sensemap_bench", run_name="__main__", alter_sys=True)
    except SystemExit as stop:  # what the interpreter makes of sys.exit(arg)
        if stop.code is None or isinstance(stop.code, int):
            code = stop.code or 0
        else:
            print(stop.code, file=sys.stderr)
            code = 1
    except BaseException:  # noqa: BLE001 - uncaught: the traceback and exit status 1, as python prints them
        sys.excepthook(*sys.exc_info())
        code = 1
    _exit(code)


def _exit(code: int) -> None:
    """Shut down as the interpreter does (non-daemon threads joined and their exit hooks run, e.g. an
    executor telling its workers to stop; then atexit handlers: MLflow, logging, pools; flushed
    streams) but skip tearing down the thousands of preloaded modules (seconds, nothing of the app's)."""
    import threading

    threading._shutdown()
    atexit._run_exitfuncs()
    for stream in (sys.stdout, sys.stderr):
        stream.flush()
    os._exit(code)


def _parse_configs() -> None:
    """Fill the suite's YAML parse cache (``tests.helpers.yaml_cache``) with every project config, so no
    app process parses one again (keyed by path, size and mtime: a file a test edits is read afresh)."""
    from omegaconf import OmegaConf

    from sensemap_bench.config import conf_dir
    from tests.helpers import yaml_cache

    yaml_cache.install()
    for path in sorted(Path(conf_dir()).rglob("*.yaml")):
        OmegaConf.load(path)


#: torch's own thread count in the server before ``_prebuild_backbones`` set one (what a fresh app gets)
_DEFAULT_THREADS = 1


def _prebuild_backbones() -> None:
    """Build the seeded random VGG16, LPIPS-AlexNet and FID Inception of seed 0 into the process cache
    of ``metrics.backbones``, so every forked training or evaluation job copies them (0.2 s) instead of
    initialising them (3.3 s of CPU a job). One torch thread: no OpenMP thread pool before the fork."""
    global _DEFAULT_THREADS
    import torch

    from sensemap_bench.metrics import backbones

    _DEFAULT_THREADS = torch.get_num_threads()
    torch.set_num_threads(1)
    for build in (backbones.vgg16_features, backbones.lpips_alex, backbones.fid_inception):
        build(False, 0)


def serve(name: str, authkey: bytes) -> None:
    """Import ``PRELOAD``, then serve requests on the abstract socket ``name``: for each, a forked
    waiter forks the app process, reports its pid, then its exit status, and ends."""
    import ctypes
    import importlib

    ctypes.CDLL(None).prctl(1, signal.SIGTERM)  # PR_SET_PDEATHSIG: end with the test process
    for module in PRELOAD:
        importlib.import_module(module)
    _parse_configs()
    _prebuild_backbones()
    signal.signal(signal.SIGCHLD, signal.SIG_IGN)  # waiters are reaped by the kernel
    with Listener("\0" + name, authkey=authkey) as listener:  # abstract socket: no file to unlink
        while True:
            conn = listener.accept()
            try:
                req = conn.recv()
            except EOFError:  # a client checking that the server is up (``WarmApp.alive``)
                conn.close()
                continue
            if req is None:
                return
            if os.fork() == 0:  # the waiter
                listener._listener._socket.close()
                signal.signal(signal.SIGCHLD, signal.SIG_DFL)
                pid = os.fork()
                if pid == 0:
                    conn.close()
                    _child(req)
                # set on both sides, so no signal reaches the group before it exists; the child's own
                # call may win the race (then this one fails with EACCES/ESRCH, and the group is set)
                with contextlib.suppress(OSError):
                    os.setpgid(pid, pid)
                conn.send(pid)
                _, status = os.waitpid(pid, 0)
                conn.send(os.waitstatus_to_exitcode(status))
                os._exit(0)
            conn.close()


class WarmProcess:
    """The ``subprocess.Popen`` surface the tests use (pid, poll, wait, returncode) for a forked app."""

    def __init__(self, conn, args) -> None:
        self._conn = conn
        self.args = args
        self.pid: int = conn.recv()
        self.returncode: int | None = None

    def poll(self) -> int | None:
        if self.returncode is None and self._conn.poll(0):
            self.returncode = self._conn.recv()
            self._conn.close()
        return self.returncode

    def wait(self, timeout: float | None = None) -> int:
        if self.returncode is None:
            if not self._conn.poll(timeout):
                raise subprocess.TimeoutExpired(self.args, timeout)
            self.poll()
        return self.returncode


REPO = Path(__file__).resolve().parents[2]


def with_repo_on_path(env: dict[str, str]) -> dict[str, str]:
    """``env`` with the checkout first on ``PYTHONPATH``, so a helper process can import ``tests``."""
    return {**env, "PYTHONPATH": os.pathsep.join(p for p in (str(REPO), env.get("PYTHONPATH")) if p)}


#: ``name:authkey-hex`` of a server another process (the xdist controller) started for this run
SHARED_ENV = "SENSEMAP_WARM_SERVER"


class WarmApp:
    """Client of one server: started here on first use, or the run's shared one (``attach``)."""

    def __init__(self, attach: str | None = None) -> None:
        self.proc = None
        if attach:
            self.name, key = attach.split(":")
            self.authkey = bytes.fromhex(key)
            return
        self.authkey = os.urandom(16)
        self.name = f"sensemap-warm-{os.getpid()}-{self.authkey.hex()[:8]}"
        env = with_repo_on_path({k: v for k, v in os.environ.items() if k not in THREAD_VARS})
        self.proc = subprocess.Popen(
            [sys.executable, "-c", ("import sys; from tests.helpers.warm import serve; "
             "serve(sys.argv[1], bytes.fromhex(sys.argv[2]))"), self.name, self.authkey.hex()],
            env=env, stdin=subprocess.DEVNULL, stdout=subprocess.DEVNULL, start_new_session=True,
        )
        atexit.register(self.close)

    @property
    def address(self) -> str:
        """What :data:`SHARED_ENV` holds for clients in other processes."""
        return f"{self.name}:{self.authkey.hex()}"

    def alive(self) -> bool:
        """Whether the server still runs (a shared one: whether it still accepts a connection)."""
        if self.proc is not None:
            return self.proc.poll() is None
        try:
            Client("\0" + self.name, authkey=self.authkey).close()
        except OSError:
            return False
        return True

    def _connect(self, timeout: float = 300):
        deadline = time.monotonic() + timeout
        while True:
            try:
                return Client("\0" + self.name, authkey=self.authkey)
            except (FileNotFoundError, ConnectionRefusedError):
                ended = self.proc is not None and self.proc.poll() is not None
                if ended or time.monotonic() > deadline:
                    code = self.proc.returncode if self.proc is not None else "shared"
                    raise RuntimeError(f"the warm app server exited ({code})") from None
                time.sleep(0.1)

    def start(self, args, env: dict[str, str], cwd: Path, stdout: Path, stderr: Path | None = None
              ) -> WarmProcess:
        """The app started with ``args``, stdout and stderr to the files (one file: ``stderr`` None)."""
        conn = self._connect()
        conn.send({"args": list(args), "env": dict(env), "cwd": str(cwd), "stdout": str(stdout),
                   "stderr": str(stderr or stdout)})
        return WarmProcess(conn, ["sensemap_bench", *args])

    def run(self, args, env: dict[str, str], cwd: Path, timeout: float) -> subprocess.CompletedProcess:
        """Like ``subprocess.run(app_command(args), capture_output=True, text=True, timeout=...)``."""
        import tempfile

        with tempfile.TemporaryDirectory(prefix="warm-") as tmp:
            out, err = Path(tmp) / "stdout", Path(tmp) / "stderr"
            proc = self.start(args, env, cwd, out, err)
            try:
                code = proc.wait(timeout)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait()
                raise subprocess.TimeoutExpired(proc.args, timeout, out.read_text(errors="replace"),
                                                err.read_text(errors="replace")) from None
            return subprocess.CompletedProcess(proc.args, code, out.read_text(errors="replace"),
                                               err.read_text(errors="replace"))

    def close(self) -> None:
        """Stop the server this client started (a shared one is its starter's to stop)."""
        if self.proc is not None and self.proc.poll() is None:
            try:
                with Client("\0" + self.name, authkey=self.authkey) as conn:
                    conn.send(None)
                self.proc.wait(timeout=10)
            except Exception:  # noqa: BLE001 - a server that will not stop is killed
                self.proc.kill()


_SERVER: WarmApp | None = None


def warm_app() -> WarmApp | None:
    """This process's server: the run's shared one (:data:`SHARED_ENV`) while it is up, else one of its
    own; None under ``SENSEMAP_TEST_COLD=1``."""
    global _SERVER
    if os.environ.get("SENSEMAP_TEST_COLD") == "1":
        return None
    if _SERVER is None or not _SERVER.alive():
        shared = os.environ.get(SHARED_ENV)
        _SERVER = WarmApp(shared) if shared and _SERVER is None else WarmApp()
    return _SERVER
