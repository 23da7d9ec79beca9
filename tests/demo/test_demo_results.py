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
