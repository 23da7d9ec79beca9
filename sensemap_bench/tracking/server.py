"""A shared MLflow tracking server: ``mlflow server`` over a private PostgreSQL cluster.

``make server`` runs :func:`main`; the tests use the same functions on a temp dir and free ports.
PostgreSQL listens on loopback only and uses password auth; the password lives in a 0600
``pgpass`` file handed to the MLflow server through ``PGPASSFILE``, so it never appears in a URI,
a process list or a log. PostgreSQL refuses to run as root, so under root (CI containers) the
cluster is owned by and run as the ``postgres`` system user via ``runuser``.
"""

from __future__ import annotations

import argparse
import glob
import logging
import os
import pwd
import secrets
import shutil
import signal
import socket
import subprocess
import sys
import time
import urllib.request
from dataclasses import dataclass
from pathlib import Path

log = logging.getLogger(__name__)

PG_USER = "mlflow"
PG_DB = "mlflow"


class ServerError(RuntimeError):
    """PostgreSQL or the MLflow server could not be set up; the message says which and why."""


def free_port(host: str = "127.0.0.1") -> int:
    """A TCP port on ``host`` that is free now (the OS picks it)."""
    with socket.socket() as s:
        s.bind((host, 0))
        return s.getsockname()[1]


def pg_bin(name: str) -> str:
    """Path of a PostgreSQL server binary (Debian keeps them off PATH, in /usr/lib/postgresql/<v>/bin)."""
    found = shutil.which(name)
    if found and name != "postgres":
        return found
    candidates = sorted(glob.glob(f"/usr/lib/postgresql/*/bin/{name}"), key=lambda p: int(p.split("/")[4]))
    if candidates:
        return candidates[-1]
    if found:
        return found
    from sensemap_bench import sysdeps

    raise ServerError(
        f"PostgreSQL binary {name!r} not found on PATH or in /usr/lib/postgresql/*/bin; "
        f"{sysdeps.instruction(['postgresql'])}"
    )


def _run_as() -> list[str]:
    """Command prefix that drops root to the ``postgres`` user; empty for a normal user."""
    if os.geteuid() != 0:
        return []
    try:
        pwd.getpwnam("postgres")
    except KeyError:
        raise ServerError("running as root but there is no 'postgres' user to run PostgreSQL as") from None
    return ["runuser", "-u", "postgres", "--"]


def _chown_postgres(path: Path) -> None:
    if os.geteuid() == 0:
        entry = pwd.getpwnam("postgres")
        os.chown(path, entry.pw_uid, entry.pw_gid)


def wait_port(host: str, port: int, timeout: float, proc: subprocess.Popen | None = None) -> None:
    """Wait until ``host:port`` accepts connections; raise if ``proc`` exits first or ``timeout`` s pass."""
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise ServerError(
                f"process {proc.args[0]!r} exited with {proc.returncode} before listening on {port}"
            )
        try:
            with socket.create_connection((host, port), timeout=0.5):
                return
        except OSError:
            time.sleep(0.2)
    raise ServerError(f"nothing listening on {host}:{port} after {timeout:.0f}s")


@dataclass
class Postgres:
    """A PostgreSQL cluster in ``root/pgdata`` listening on ``127.0.0.1:port``."""

    root: Path
    port: int
    host: str = "127.0.0.1"

    @property
    def data_dir(self) -> Path:
        """The cluster's data folder."""
        return self.root / "pgdata"

    @property
    def pgpass(self) -> Path:
        """The password file clients read (``PGPASSFILE``)."""
        return self.root / "pgpass"

    @property
    def logfile(self) -> Path:
        """The server's log file."""
        return self.root / "postgres.log"

    @property
    def uri(self) -> str:
        """SQLAlchemy URI without the password (libpq reads it from ``PGPASSFILE``).

        The driver is explicit: SQLAlchemy 2.1 maps plain ``postgresql://`` to psycopg 3.
        """
        return f"postgresql+psycopg2://{PG_USER}@{self.host}:{self.port}/{PG_DB}"

    def env(self) -> dict[str, str]:
        """Environment for client tools, pointing them at the password file."""
        return {**os.environ, "PGPASSFILE": str(self.pgpass)}

    def _password(self) -> str:
        return self.pgpass.read_text().strip().rsplit(":", 1)[1]

    def init(self) -> None:
        """Create the cluster once (``initdb``); a second call on an existing cluster does nothing."""
        self.root.mkdir(parents=True, exist_ok=True)
        if os.geteuid() == 0:
            self.root.chmod(self.root.stat().st_mode | 0o711)  # postgres must reach pgdata and its log
        if (self.data_dir / "PG_VERSION").is_file():
            return
        password = secrets.token_urlsafe(24)
        self.data_dir.mkdir(mode=0o700, exist_ok=True)
        _chown_postgres(self.data_dir)
        pwfile = self.data_dir / ".initpw"
        pwfile.write_text(password + "\n")
        pwfile.chmod(0o600)
        _chown_postgres(pwfile)
        # initdb wants an empty directory: the password file sits beside it while it runs
        staged = self.root / ".initpw"
        pwfile.rename(staged)
        cmd = [
            *_run_as(),
            pg_bin("initdb"),
            "-D",
            str(self.data_dir),
            "-U",
            PG_USER,
            "--auth-local=scram-sha-256",
            "--auth-host=scram-sha-256",
            f"--pwfile={staged}",
            "-E",
            "UTF8",
            "--no-instructions",
        ]
        try:
            out = subprocess.run(cmd, capture_output=True, text=True, timeout=120, check=False)
        finally:
            staged.unlink(missing_ok=True)
        if out.returncode != 0:
            raise ServerError(f"initdb {self.data_dir} failed: {out.stderr.strip().splitlines()[-1:]}")
        self.pgpass.write_text(f"{self.host}:*:*:{PG_USER}:{password}\n")
        self.pgpass.chmod(0o600)

    def start(self, timeout: float = 60) -> None:
        """Start the server (``pg_ctl -w``) on loopback, socket in the data dir, and create the database."""
        opts = f"-c listen_addresses={self.host} -p {self.port} -c unix_socket_directories='{self.data_dir}'"
        cmd = [
            *_run_as(),
            pg_bin("pg_ctl"),
            "-D",
            str(self.data_dir),
            "-l",
            str(self.logfile),
            "-w",
            "-t",
            str(int(timeout)),
            "-o",
            opts,
            "start",
        ]
        if os.geteuid() == 0 and not self.logfile.exists():
            self.logfile.touch()
            _chown_postgres(self.logfile)
        out = subprocess.run(cmd, capture_output=True, text=True, timeout=timeout + 10, check=False)
        if out.returncode != 0:
            tail = self.logfile.read_text().strip().splitlines()[-1:] if self.logfile.exists() else []
            raise ServerError(f"PostgreSQL in {self.data_dir} did not start on port {self.port}: {tail}")
        self.create_database()

    def create_database(self) -> None:
        """Create the tracking database if it does not exist yet."""
        import psycopg2

        conn = psycopg2.connect(
            host=self.host,
            port=self.port,
            user=PG_USER,
            password=self._password(),
            dbname="postgres",
            connect_timeout=10,
        )
        conn.autocommit = True
        with conn.cursor() as cur:
            cur.execute("SELECT 1 FROM pg_database WHERE datname = %s", (PG_DB,))
            if cur.fetchone() is None:
                cur.execute(f'CREATE DATABASE "{PG_DB}"')
        conn.close()

    def stop(self) -> None:
        """Stop the server (fast shutdown) if it is running."""
        if not (self.data_dir / "postmaster.pid").exists():
            return
        subprocess.run(
            [*_run_as(), pg_bin("pg_ctl"), "-D", str(self.data_dir), "-m", "fast", "-w", "stop"],
            capture_output=True,
            text=True,
            timeout=60,
            check=False,
        )


@dataclass
class MlflowServer:
    """``mlflow server`` over ``backend_uri``, proxying artifacts to ``artifacts`` (a local folder)."""

    backend_uri: str
    artifacts: Path
    port: int
    host: str = "127.0.0.1"
    workers: int = 1
    env: dict[str, str] | None = None
    logfile: Path | None = None
    extra_args: tuple[str, ...] = ()
    proc: subprocess.Popen | None = None

    @property
    def uri(self) -> str:
        """The server's HTTP address."""
        return f"http://{self.host}:{self.port}"

    def command(self) -> list[str]:
        """The ``mlflow server`` command line for this store, artifact root and port."""
        return [
            sys.executable,
            "-m",
            "mlflow",
            "server",
            "--backend-store-uri",
            self.backend_uri,
            "--artifacts-destination",
            str(self.artifacts),
            "--host",
            self.host,
            "--port",
            str(self.port),
            "--workers",
            str(self.workers),
            *self.extra_args,
        ]

    def start(self, timeout: float = 120) -> None:
        """Start the server in its own process group and wait up to ``timeout`` s for it to listen."""
        self.artifacts.mkdir(parents=True, exist_ok=True)
        env = dict(self.env or os.environ)
        env.setdefault("MLFLOW_DISABLE_TELEMETRY", "true")
        log_path = self.logfile or Path(os.devnull)
        with open(log_path, "ab") as out:
            # own session: stop() ends the server and its workers as one process group
            self.proc = subprocess.Popen(
                self.command(), env=env, stdout=out, stderr=subprocess.STDOUT, start_new_session=True
            )
        try:
            wait_health(self.uri, timeout, self.proc)
        except ServerError:
            self.stop()
            raise

    def stop(self) -> None:
        """Stop the server and its workers (SIGTERM, then SIGKILL after 5 s)."""
        if self.proc is None or self.proc.poll() is not None:
            return
        os.killpg(self.proc.pid, signal.SIGTERM)
        try:
            self.proc.wait(timeout=5)
        except subprocess.TimeoutExpired:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(timeout=10)


def wait_health(uri: str, timeout: float, proc: subprocess.Popen | None = None) -> None:
    """Wait until ``uri/health`` answers 200 (the server is up and its store migrated)."""
    deadline = time.monotonic() + timeout
    last = ""
    while time.monotonic() < deadline:
        if proc is not None and proc.poll() is not None:
            raise ServerError(f"mlflow server for {uri} exited with code {proc.returncode} ({last})")
        try:
            with urllib.request.urlopen(f"{uri}/health", timeout=2) as resp:
                if resp.status == 200:
                    return
        except OSError as exc:
            last = str(exc)
        time.sleep(0.3)
    raise ServerError(f"mlflow server {uri} not healthy after {timeout:.0f}s ({last})")


def main(argv: list[str] | None = None) -> None:
    """Run PostgreSQL and ``mlflow server`` in the foreground until Ctrl-C, then stop both.

    Options this parser does not know go to ``mlflow server`` as they are, e.g.
    ``--allowed-hosts mlflow.lab:5000`` when serving a team on ``--host 0.0.0.0``.
    """
    parser = argparse.ArgumentParser(
        prog="python -m sensemap_bench.tracking.server",
        description=main.__doc__,
        formatter_class=argparse.RawDescriptionHelpFormatter,
    )
    parser.add_argument(
        "--root",
        type=Path,
        default=Path(".mlflow-server"),
        help="state folder: pgdata/, artifacts/, logs (default .mlflow-server)",
    )
    parser.add_argument(
        "--host", default="127.0.0.1", help="address the MLflow server binds (default loopback)"
    )
    parser.add_argument("--port", type=int, default=5000)
    parser.add_argument("--pg-port", type=int, default=5433)
    parser.add_argument("--workers", type=int, default=2)
    args, extra = parser.parse_known_args(argv)
    logging.basicConfig(level=logging.INFO, format="%(message)s")

    root = args.root.resolve()
    pg = Postgres(root, args.pg_port)
    pg.init()
    pg.start()
    server = MlflowServer(
        pg.uri,
        root / "artifacts",
        args.port,
        host=args.host,
        workers=args.workers,
        env=pg.env(),
        logfile=root / "mlflow-server.log",
        extra_args=tuple(extra),
    )
    stop = False

    def on_signal(signum, frame):
        nonlocal stop
        stop = True

    # both stop the loop below, which then stops the server and PostgreSQL (SIGINT explicitly: a
    # process started in the background by a non-interactive shell inherits it ignored)
    signal.signal(signal.SIGTERM, on_signal)
    signal.signal(signal.SIGINT, on_signal)
    try:
        server.start()
        log.info(
            "MLflow server %s (backend %s, artifacts %s); Ctrl-C stops it",
            server.uri,
            pg.uri,
            root / "artifacts",
        )
        log.info("use it: python -m sensemap_bench tracking=server tracking.uri=%s", server.uri)
        while not stop and server.proc.poll() is None:
            time.sleep(0.5)
    finally:
        server.stop()
        pg.stop()
        log.info("stopped the MLflow server and PostgreSQL (state kept in %s)", root)


if __name__ == "__main__":
    main()
