"""Launchers as Hydra configs: local_parallel (joblib), local_submitit run for real; slurm renders sbatch."""

from __future__ import annotations

import dataclasses

import pytest
import yaml
from hydra.core.hydra_config import HydraConfig
from mlflow.tracking import MlflowClient
from omegaconf import OmegaConf

from sensemap_bench.config import conf_dir
from tests.helpers.app import TEST_SEARCHPATH, count_rows, run_app, search

LAUNCHERS = conf_dir() / "hydra" / "launcher"


def plugin_schemas():
    from hydra_plugins.hydra_joblib_launcher.config import JobLibLauncherConf
    from hydra_plugins.hydra_submitit_launcher.config import LocalQueueConf, SlurmQueueConf

    return {"joblib": JobLibLauncherConf, "submitit_local": LocalQueueConf, "submitit_slurm": SlurmQueueConf}


OURS = {"local_parallel": "joblib", "local_submitit": "submitit_local", "slurm": "submitit_slurm"}


@pytest.mark.parametrize("name", list(OURS))
def test_launcher_config_extends_and_spells_out_the_plugin_schema(name):
    """Our file extends the plugin's option by name (never shares it: Hydra's deprecated implicit schema
    match) and carries every field and the target."""
    ours = yaml.safe_load((LAUNCHERS / f"{name}.yaml").read_text())
    schema = plugin_schemas()[OURS[name]]
    assert ours.pop("defaults") == [OURS[name]]
    assert set(ours) == {f.name for f in dataclasses.fields(schema)}
    assert ours["_target_"] == schema._target_
    assert not (LAUNCHERS / f"{OURS[name]}.yaml").exists()


def composed_launcher(compose, overrides, monkeypatch, env=None):
    for key, value in (env or {}).items():
        monkeypatch.setenv(key, value)
    cfg = compose(*overrides, "hydra.job.name=sb", hydra=True)
    HydraConfig.instance().set_config(cfg)
    return OmegaConf.to_container(cfg.hydra.launcher, resolve=True)


def test_joblib_config_instantiates_the_plugin(compose, monkeypatch):
    from hydra.utils import instantiate

    params = composed_launcher(compose, ["hydra/launcher=local_parallel", "hydra.launcher.n_jobs=3"], monkeypatch)
    launcher = instantiate(params)  # (Hydra's plugin loader imports the class under its own module object)
    assert type(launcher).__qualname__ == "JoblibLauncher" and launcher.joblib["n_jobs"] == 3


def test_slurm_config_renders_the_sbatch_script(compose, monkeypatch, tmp_path):
    """Partition/account (from the environment), GPUs, time and array parallelism reach the sbatch script."""
    import submitit
    from hydra_plugins.hydra_submitit_launcher.config import BaseQueueConf

    params = composed_launcher(
        compose,
        [
            "hydra/launcher=slurm",
            "hydra.launcher.gpus_per_node=4",
            "hydra.launcher.tasks_per_node=4",
            "hydra.launcher.timeout_min=720",
        ],
        monkeypatch,
        {"SLURM_PARTITION": "gpu-a100", "SLURM_ACCOUNT": "robotics"},
    )
    # submitit refuses to build a SLURM executor where `srun` is not on PATH; none is called here
    fake = tmp_path / "bin"
    fake.mkdir()
    (fake / "srun").write_text("#!/bin/sh\nexit 97\n")
    (fake / "srun").chmod(0o755)
    monkeypatch.setenv("PATH", f"{fake}:{__import__('os').environ['PATH']}")

    # the same translation SlurmLauncher.launch does
    params.pop("_target_")
    executor = submitit.AutoExecutor(
        cluster="slurm", folder=tmp_path / "sub", slurm_max_num_timeout=params.pop("max_num_timeout")
    )
    params.pop("submitit_folder")
    base = set(OmegaConf.structured(BaseQueueConf).keys())
    executor.update_parameters(**{k if k in base else f"slurm_{k}": v for k, v in params.items()})
    executor._executor.parameters["map_count"] = 40  # a 40-job sweep
    text = executor._executor._make_submission_file_text("python -m sensemap_bench", "uid")
    for line in (
        "--partition=gpu-a100",
        "--account=robotics",
        "--gpus-per-node=4",
        "--ntasks-per-node=4",
        "--time=720",
        "--array=0-39%16",
        "--cpus-per-task=8",
        "--mem=32GB",
        "--signal=USR2@120",
    ):
        assert f"#SBATCH {line}\n" in text, text


@pytest.mark.slow
def test_joblib_four_jobs_on_two_parallel_workers_into_one_sqlite_lose_nothing(store):
    """Four jobs on two joblib workers (two writers at once, as many as the 2-core CI machine runs in
    parallel; each loky worker imports the tracking stack afresh, ~13 core-s, so four workers cost twice
    as much without testing more) write into one sqlite file: no row lost or doubled."""
    steps, names = 40, ["loss", "ssim_step", "psnr"]
    out = run_app(
        [
            "-m",
            "hydra/launcher=local_parallel",
            "hydra.launcher.n_jobs=2",
            "task=sbtest_metrics",
            f"task.steps={steps}",
            "seed=0,1,2,3",
            TEST_SEARCHPATH,
        ],
        store.env,
        store.root,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert "Joblib.Parallel(n_jobs=2" in out.stdout + out.stderr

    runs = search(store.uri)
    parent = runs[runs["tags.sensemap.role"] == "sweep"]
    kids = runs[runs["tags.mlflow.parentRunId"] == parent.run_id.iloc[0]]
    assert len(parent) == 1 and len(kids) == 4 and len(runs) == 5
    assert set(runs.status) == {"FINISHED"}
    assert sorted(kids["params.seed"]) == ["0", "1", "2", "3"]

    client = MlflowClient(store.uri)
    for _, kid in kids.iterrows():
        seed = int(kid["params.seed"])
        for i, name in enumerate(names):
            history = sorted((m.step, m.value) for m in client.get_metric_history(kid.run_id, name))
            assert history == [(s, pytest.approx(seed * 1000 + s + i / 100)) for s in range(steps)], name
        assert kid["metrics.ssim"] == pytest.approx(0.5 + 0.01 * seed)
    # and straight from the file: every metric row of every job is there, once
    db = store.root / "mlflow.db"
    assert count_rows(db, "metrics") == 4 * (steps * len(names) + 2)
    assert count_rows(db, "runs") == 5


@pytest.mark.slow
def test_submitit_local_runs_the_sweep_as_child_runs(store):
    out = run_app(
        [
            "-m",
            "hydra/launcher=local_submitit",
            "hydra.launcher.timeout_min=5",
            "task=sbtest_metrics",
            "seed=0,1",
            TEST_SEARCHPATH,
        ],
        store.env,
        store.root,
        timeout=300,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    runs = search(store.uri)
    parent = runs[runs["tags.sensemap.role"] == "sweep"].iloc[0]
    kids = runs[runs["tags.mlflow.parentRunId"] == parent.run_id]
    assert len(kids) == 2 and set(runs.status) == {"FINISHED"}
    assert sorted(kids["metrics.ssim"]) == pytest.approx([0.50, 0.51])
    # submitit ran each job as its own process and kept its logs
    logs = sorted((store.root / "multirun").glob("*/.submitit/*/*_log.out"))
    assert len(logs) == 2, logs
    logged = {
        line.split("mlflow_run=")[1].strip()
        for p in logs
        for line in p.read_text().splitlines()
        if "mlflow_run=" in line
    }
    assert logged == set(kids.run_id)
