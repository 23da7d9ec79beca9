"""``make demo`` ends by saying where its results are and how to open the MLflow UI on them."""

from sensemap_bench import demo


def test_demo_prints_report_paths_and_the_ui_command(tmp_path, monkeypatch, capsys):
    monkeypatch.setenv("SENSEMAP_ROOT", str(tmp_path))
    reports = tmp_path / "reports" / "demo"
    reports.mkdir(parents=True)
    for name in ("report.html", "report.md", "fig7_coverage.png"):
        (reports / name).write_text("x")
    demo.print_results()
    out = capsys.readouterr().out
    assert f"report:  {reports / 'report.html'}" in out
    assert str(reports / "report.md") in out and str(reports / "fig7_coverage.png") in out
    assert f"--backend-store-uri sqlite:///{tmp_path / 'mlflow.db'}" in out and "make ui" in out


def test_dry_run_lists_every_step_and_runs_nothing(capsys):
    assert demo.main(["--dry-run"]) == 0
    out = capsys.readouterr().out
    assert out.count("$ -m sensemap_bench") == len(demo.STEPS) and "== results" not in out


def test_every_demo_step_composes(compose):
    """Each step's overrides are valid for the config (a renamed key would fail only deep into a demo);
    the training sweeps run two single-thread jobs at once on the joblib launcher."""
    for title, step in demo.STEPS:
        args = [a.split(",")[0] for a in step if a != "-m"]  # each sweep's first job
        cfg = compose(*args, hydra=True)
        assert cfg.scale == "demo", title
        if "task=train" in args:
            assert cfg.task.threads == 1
            assert cfg.hydra.launcher.n_jobs == 2 and "joblib" in cfg.hydra.launcher._target_
        if "task=explore" in args:  # Table 6 explores with the deployed ONNX predictor
            assert cfg.predictor.backend == "onnxruntime"
