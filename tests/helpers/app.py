"""End-to-end tests of the app and its stores: run ``python -m sensemap_bench`` in a subprocess
against an isolated root and store (the ``store`` fixture), and read the store back."""

from __future__ import annotations

import os
import shutil
import signal
import subprocess
import sys
import time
from collections.abc import Iterable, Iterator, Sequence
from contextlib import contextmanager
from dataclasses import dataclass
from pathlib import Path

REPO = Path(__file__).resolve().parents[2]


def sqlite_uri(path: Path) -> str:
    """The MLflow tracking URI of the sqlite file at ``path``."""
    return f"sqlite:///{Path(path).resolve()}"


def app_env(
    root: Path, uri: str | None = None, pythonpath: Iterable[Path] = (), **extra: str
) -> dict[str, str]:
    """Environment for one app subprocess: results under ``root``, store ``uri``, no telemetry."""
    env = {k: v for k, v in os.environ.items() if not k.startswith(("MLFLOW_", "SENSEMAP_"))}
    env.pop("HYDRA_FULL_ERROR", None)  # errors as users see them
    # no job runner in test UIs/servers (GenAI scorer jobs): halves their start-up on 2 cores
    env.update(
        MLFLOW_DISABLE_TELEMETRY="true",
        MLFLOW_SERVER_ENABLE_JOB_EXECUTION="false",
        SENSEMAP_ROOT=str(root),
        PYTHONUNBUFFERED="1",
    )
    if uri:
        env["MLFLOW_TRACKING_URI"] = uri
    paths = [str(p) for p in pythonpath] + [str(REPO)]
    if os.environ.get("PYTHONPATH"):
        paths.append(os.environ["PYTHONPATH"])
    env["PYTHONPATH"] = os.pathsep.join(paths)
    env.update(extra)
    return env


def app_command(args: Sequence[str]) -> list[str]:
    """The command line that runs the app with ``args`` in this interpreter."""
    return [sys.executable, "-m", "sensemap_bench", *args]


def run_app(
    args: Sequence[str], env: dict[str, str], cwd: Path, timeout: float = 180
) -> subprocess.CompletedProcess:
    """Run the app to completion in a process of its own, forked warm (``tests.helpers.warm``: the
    imports are paid once per test process); stdout and stderr captured as text."""
    from tests.helpers.warm import warm_app

    server = warm_app()
    if server is not None:
        return server.run(args, env, cwd, timeout)
    return subprocess.run(
        app_command(args), env=env, cwd=cwd, capture_output=True, text=True, timeout=timeout, check=False
    )


@dataclass
class AppRun:
    """A finished app run kept on disk beside what it wrote (fixtures shared by several tests)."""

    root: Path
    returncode: int
    stdout: str
    stderr: str

    @staticmethod
    def save(proc: subprocess.CompletedProcess, root: Path) -> None:
        import json

        (root / "app-run.json").write_text(json.dumps([proc.returncode, proc.stdout, proc.stderr]))

    @classmethod
    def load(cls, root: Path) -> AppRun:
        import json

        return cls(root, *json.loads((root / "app-run.json").read_text()))


@dataclass
class Started:
    """An app process in its own process group (so a signal reaches Hydra and its workers); ``proc``
    is a ``subprocess.Popen`` or its warm equivalent (``tests.helpers.warm.WarmProcess``)."""

    proc: subprocess.Popen
    log: Path
    err_log: Path | None = None

    def signal(self, signum: int) -> None:
        """Send ``signum`` to the app's whole process group."""
        os.killpg(self.proc.pid, signum)

    def wait(self, timeout: float) -> int:
        """Wait up to ``timeout`` s for the app to exit and return its exit code; kill its group and re-raise
        on timeout."""
        try:
            return self.proc.wait(timeout=timeout)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)
            raise

    def output(self) -> str:
        """The app's combined stdout and stderr so far."""
        return self.log.read_text(errors="replace")

    def errors(self) -> str:
        """What it wrote to stderr (``output()`` when both went to one log)."""
        return (self.err_log or self.log).read_text(errors="replace")


def start_app(
    args: Sequence[str], env: dict[str, str], cwd: Path, log: Path, err_log: Path | None = None
) -> Started:
    """The app started in the background (warm, see ``run_app``): stdout and stderr into ``log`` (stderr
    into ``err_log`` when given)."""
    from tests.helpers.warm import warm_app

    server = warm_app()
    if server is not None:
        return Started(server.start(args, env, cwd, log, err_log), log, err_log)
    with open(log, "wb") as out, open(err_log or os.devnull, "wb") as err:
        proc = subprocess.Popen(
            app_command(args),
            env=env,
            cwd=cwd,
            stdout=out,
            stderr=err if err_log else subprocess.STDOUT,
            start_new_session=True,
        )
    return Started(proc, log, err_log)


def wait_for_file(path: Path, timeout: float, proc: subprocess.Popen | None = None) -> None:
    """Wait until ``path`` exists and is non-empty; fail if ``proc`` exits first or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if path.exists() and path.stat().st_size:
            return
        if proc is not None and proc.poll() is not None:
            raise AssertionError(f"app exited with {proc.returncode} before writing {path}")
        time.sleep(0.05)
    raise AssertionError(f"{path} not written within {timeout}s")


def search(uri: str, experiment: str = "sensemap-bench"):
    """All runs of ``experiment`` as a DataFrame via ``mlflow.search_runs`` (the public read path)."""
    import mlflow

    mlflow.set_tracking_uri(uri)
    return mlflow.search_runs(experiment_names=[experiment], max_results=50000)


# tiny test-only tasks (tests/tracking/fixtures): task=sbtest_metrics|sbtest_fail|sbtest_wait
TEST_FIXTURES = REPO / "tests" / "tracking" / "fixtures"
TEST_SEARCHPATH = f"hydra.searchpath=[file://{TEST_FIXTURES / 'conf'}]"


@dataclass
class Store:
    """An isolated project root with its own store, and the environment an app run there needs."""

    root: Path
    uri: str
    env: dict[str, str]


def isolated_store(tmp: Path, uri: str | None = None, template: Path | None = None) -> Store:
    """A fresh root under ``tmp``; its sqlite store starts as a copy of ``template`` when given
    (creating MLflow's schema costs seconds per store, copying a migrated file does not)."""
    root = Path(tmp) / "proj"
    root.mkdir(parents=True, exist_ok=True)
    if uri is None:
        db = root / "mlflow.db"
        if template is not None:
            shutil.copyfile(template, db)
        uri = sqlite_uri(db)
    return Store(root, uri, app_env(root, uri, pythonpath=[TEST_FIXTURES]))


def migrated_sqlite(path: Path) -> Path:
    """An empty sqlite store with MLflow's current schema at ``path`` (a template for many stores);
    made once and copied when ``path`` exists already (e.g. shared by several test folders)."""
    import mlflow
    from mlflow.tracking import MlflowClient

    path = Path(path).with_name(f"{path.stem}-mlflow{mlflow.__version__}{path.suffix}")
    if not path.is_file():
        tmp = path.with_name(f".{path.name}.{os.getpid()}")
        MlflowClient(sqlite_uri(tmp)).search_experiments()
        os.replace(tmp, path)
    return path


def count_rows(db: Path, table: str) -> int:
    """Number of rows of ``table`` in the sqlite database ``db``."""
    import sqlite3

    with sqlite3.connect(db) as conn:
        return conn.execute(f"SELECT count(*) FROM {table}").fetchone()[0]


@contextmanager
def start_ui(store: Store, port: int, log: Path, timeout: float = 120) -> Iterator[str]:
    """``make ui`` over ``store`` on ``127.0.0.1:port``; yields the base URL, stops the UI after.

    ``-o`` tells make the venv stamp is up to date, so the target runs as is in any checkout.
    """
    from sensemap_bench.tracking.server import wait_health

    venv = Path(sys.executable).parents[1]  # the venv running the tests
    cmd = [
        "make",
        "-s",
        "-C",
        str(REPO),
        "-o",
        f"{venv}/.installed",
        "ui",
        "HOST=127.0.0.1",
        f"PORT={port}",
        f"STORE={store.uri}",
        f"VENV={venv}",
        "UI_OPTS=--workers 1",
    ]
    with open(log, "wb") as out:
        proc = subprocess.Popen(
            cmd, env=store.env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
        )
    base = f"http://127.0.0.1:{port}"
    try:
        wait_health(base, timeout, proc)
        yield base
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGTERM)
            try:
                proc.wait(timeout=20)
            except subprocess.TimeoutExpired:
                os.killpg(proc.pid, signal.SIGKILL)
                proc.wait(timeout=10)
