"""The app's command line as a user meets it: help, composed config, bad options, unreachable stores."""

from __future__ import annotations

import pytest

from sensemap_bench.tracking.server import free_port
from tests.helpers.app import TEST_SEARCHPATH, count_rows, run_app

#: each test starts the app in a subprocess (imports of torch, MLflow, Hydra: seconds each): end to end
pytestmark = pytest.mark.slow


def test_help_lists_config_groups(store):
    out = run_app(["--help"], store.env, store.root)
    assert out.returncode == 0, out.stderr
    groups = out.stdout.split("== Configuration groups ==")[1].split("== Config ==")[0]
    for group in ("task", "dataset", "model", "loss", "explorer", "trainer", "tracking", "experiment"):
        assert f"\n{group}: " in groups, groups
    assert "server" in groups and "sqlite" in groups


def test_hydra_help_lists_our_launchers(store):
    out = run_app(["--hydra-help"], store.env, store.root)
    line = next(l for l in out.stdout.splitlines() if l.startswith("hydra/launcher:"))
    assert {"local_parallel", "local_submitit", "slurm", "basic"} <= set(
        line.split(":")[1].replace(",", " ").split()
    )


def test_cfg_job_prints_the_composed_config(store):
    out = run_app(
        ["--cfg", "job", "tracking=server", "tracking.uri=http://10.0.0.1:5000"], store.env, store.root
    )
    assert out.returncode == 0, out.stderr
    assert "uri: http://10.0.0.1:5000" in out.stdout and "experiment: sensemap-bench" in out.stdout
    assert "hydra:" not in out.stdout
    assert count_rows(store.root / "mlflow.db", "runs") == 0  # printing the config makes no run


@pytest.mark.parametrize(
    "override,group",
    [
        ("model=no_such_model", "model"),
        ("tracking=nowhere", "tracking"),
        ("hydra/launcher=slurmish", "hydra/launcher"),
    ],
)
def test_unknown_option_fails_with_hydra_choices(store, override, group):
    out = run_app([override], store.env, store.root)
    assert out.returncode == 1
    assert f"Could not find '{group}/{override.split('=')[1]}'" in out.stderr
    assert f"Available options in '{group}':" in out.stderr
    assert "Traceback" not in out.stderr
    assert count_rows(store.root / "mlflow.db", "runs") == 0


def closed_port_uri(scheme: str) -> str:
    return f"{scheme}://127.0.0.1:{free_port()}" + ("/mlflow" if scheme.startswith("postgresql") else "")


@pytest.mark.parametrize(
    "uri",
    [
        pytest.param(closed_port_uri("http"), id="http-refused"),
        pytest.param("http://no-such-host.invalid:5000", id="http-unresolvable"),
        pytest.param(
            closed_port_uri("postgresql+psycopg2").replace("//", "//u:secret@"), id="postgres-refused"
        ),
    ],
)
def test_unreachable_tracking_uri_is_one_line(store, uri):
    out = run_app(
        ["task=sbtest_metrics", f"tracking.uri={uri}", TEST_SEARCHPATH], store.env, store.root, timeout=60
    )
    assert out.returncode == 1
    assert "Traceback" not in out.stderr, out.stderr
    errors = [l for l in out.stderr.splitlines() if "cannot be reached" in l]
    assert len(errors) == 1, out.stderr
    assert uri.replace("u:secret@", "u:***@") in errors[0]
    assert "secret" not in errors[0]  # our message never repeats a password (Hydra echoes the command)
    assert len(out.stderr.strip().splitlines()) <= 4, out.stderr


def test_unreachable_uri_fails_a_multirun_before_any_job(store):
    uri = closed_port_uri("http")
    out = run_app(
        ["-m", "task=sbtest_metrics", "seed=0,1", f"tracking.uri={uri}", TEST_SEARCHPATH],
        store.env,
        store.root,
        timeout=60,
    )
    assert out.returncode == 1
    assert "Traceback" not in out.stderr and f"{uri!r} cannot be reached" in out.stderr, out.stderr
    assert "Launching" not in out.stdout + out.stderr


def test_hydra_full_error_shows_the_raw_traceback(store):
    out = run_app(
        ["task=sbtest_fail", "seed=1", TEST_SEARCHPATH], {**store.env, "HYDRA_FULL_ERROR": "1"}, store.root
    )
    assert out.returncode == 1
    assert "Traceback (most recent call last)" in out.stderr
    assert out.stderr.strip().splitlines()[-1] == "ValueError: sbtest deliberate failure for seed=1"
