"""The shared tracking target for real: PostgreSQL (Debian's package) + ``mlflow server`` + a multirun."""

from __future__ import annotations

import shutil
import tempfile
from pathlib import Path

import pytest
from mlflow.tracking import MlflowClient

from sensemap_bench import sysdeps
from sensemap_bench.tracking.server import MlflowServer, Postgres, free_port
from tests.helpers.app import TEST_SEARCHPATH, isolated_store, run_app, search


@pytest.fixture(scope="module")
def server():
    """PostgreSQL in a temp dir on a free loopback port, and mlflow server over it (artifacts proxied).

    Not under pytest's tmp dir: that is private to the test user, and under root PostgreSQL runs as
    the ``postgres`` user, who must reach its data directory.
    """
    missing = sysdeps.problem("postgresql")
    if missing:  # make deps's one-line instruction, never a skip
        pytest.fail(missing, pytrace=False)
    root = Path(tempfile.mkdtemp(prefix="sensemap-pg-"))
    root.chmod(0o755)
    pg = Postgres(root, free_port())
    mlflow_server = None
    try:
        pg.init()
        pg.start()
        env = {**pg.env(), "MLFLOW_SERVER_ENABLE_JOB_EXECUTION": "false"}  # no GenAI job runner: faster start
        mlflow_server = MlflowServer(
            pg.uri, root / "artifacts", free_port(), env=env, logfile=root / "mlflow-server.log"
        )
        mlflow_server.start()
        yield pg, mlflow_server
    finally:
        if mlflow_server is not None:
            mlflow_server.stop()
        pg.stop()
        shutil.rmtree(root, ignore_errors=True)


def postgres_rows(pg: Postgres, sql: str):
    import psycopg2

    conn = psycopg2.connect(
        host=pg.host,
        port=pg.port,
        user="mlflow",
        dbname="mlflow",
        password=pg.pgpass.read_text().strip().rsplit(":", 1)[1],
    )
    try:
        with conn.cursor() as cur:
            cur.execute(sql)
            return cur.fetchall()
    finally:
        conn.close()


@pytest.mark.slow
@pytest.mark.timeout(300)
def test_multirun_through_mlflow_server_on_postgres(server, tmp_path):
    pg, mlflow_server = server
    assert pg.uri.startswith("postgresql+psycopg2://mlflow@127.0.0.1:") and "pgpass" not in pg.uri
    store = isolated_store(tmp_path, uri=mlflow_server.uri)
    out = run_app(
        [
            "-m",
            "tracking=server",
            f"tracking.uri={mlflow_server.uri}",
            "hydra/launcher=local_parallel",
            "hydra.launcher.n_jobs=2",
            "task=sbtest_metrics",
            "task.steps=20",
            "seed=0,1",
            TEST_SEARCHPATH,
        ],
        store.env,
        store.root,
        timeout=240,
    )
    assert out.returncode == 0, out.stderr[-3000:]

    runs = search(mlflow_server.uri)  # read back over HTTP
    parent = runs[runs["tags.sensemap.role"] == "sweep"]
    kids = runs[runs["tags.mlflow.parentRunId"] == parent.run_id.iloc[0]]
    assert len(parent) == 1 and len(kids) == 2 and set(runs.status) == {"FINISHED"}
    assert set(kids["params.tracking.uri"]) == {mlflow_server.uri}

    # the runs live in PostgreSQL ...
    assert postgres_rows(pg, "SELECT count(*) FROM runs")[0][0] == 3
    assert postgres_rows(pg, "SELECT count(*) FROM metrics")[0][0] == 2 * (20 * 3 + 2)
    # ... and the artifacts went through the server into its local artifact root
    client = MlflowClient(mlflow_server.uri)
    for run_id in kids.run_id:
        assert client.get_run(run_id).info.artifact_uri.startswith("mlflow-artifacts:/")
        local = client.download_artifacts(run_id, "config/config.yaml", str(tmp_path))
        assert "sbtest_metrics" in Path(local).read_text()
        assert list((pg.root / "artifacts").glob(f"*/{run_id}/artifacts/config/config.yaml"))
