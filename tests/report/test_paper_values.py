"""The paper's values (``reports/paper_values.yaml``): complete, cited, equal to the paper's LaTeX
source, and every malformed file named with its key."""

from __future__ import annotations

from pathlib import Path

import pytest

from sensemap_bench.report import paper, query, schema
from sensemap_bench.report.tables import build_table

UI = "http://mlflow.example:5000"


REPO_VALUES = Path(__file__).resolve().parents[2] / "reports" / "paper_values.yaml"
PAPER_TEX = Path(__file__).resolve().parents[2] / ".." / "shared" / "paper" / "sensemap-paper.tex"


def test_repo_paper_values_file_is_complete_and_cited():
    values = paper.load(REPO_VALUES)
    assert values.value("table5", "sensemapnet", "ssim") == 0.78
    assert values.value("table5", "lama_fourier", "params_m") == 27.04
    assert values.value("table6", "frontier", "time_s") == 2335.56
    assert values.value("table6", "sensemap_large", "ra") == 0.90
    # every cell of Tables 4-6 is published; the one "-" (frontier RA) is "not reported", not missing
    for spec in (schema.TABLE4, schema.TABLE5, schema.TABLE6):
        for r in spec.rows:
            for c in (c for c in spec.columns if c.paper):  # our extensions (time to coverage...) are not
                if (spec.id, r.id, c.id) == ("table6", "frontier", "ra"):
                    assert values.value(spec.id, r.id, c.id) is None and values.not_reported(spec.id, r.id, c.id)
                else:
                    assert values.value(spec.id, r.id, c.id) is not None, (spec.id, r.id, c.id)
    # each value line cites its source line in the paper
    for line in REPO_VALUES.read_text().splitlines():
        if line.strip().split(":")[0] in {"ssim", "lpips", "fid", "params_m", "time_s", "coverage", "ra"}:
            assert "Table" in line and "line" in line, line
    assert values.marks()[("table5", "unet", "fid")] == "‡"
    assert values.table_footnotes("table6") == ()
    assert len(values.table_footnotes("table4")) == len(values.table_footnotes("table5")) == 1


def tex_rows(tex: str, label: str) -> dict[str, list[float]]:
    """Row name -> numbers of the tabular after ``\\label{<label>}`` in the paper's LaTeX source."""
    import re

    body = tex.split(f"\\label{{{label}}}", 1)[1].split("\\end{tabular}", 1)[0]
    rows = {}
    for line in body.split("\\\\"):
        cells = [c.strip() for c in line.replace("\\hline", "").split("&")]
        name = re.sub(r"\\emph\{(.*?)\}", r"\1", cells[0]).strip()
        nums = [float(c.replace(",", "")) for c in cells[1:] if re.fullmatch(r"[\d,]+(\.\d+)?", c)]
        if nums:
            rows[name] = nums
    return rows


@pytest.mark.realdata
def test_repo_paper_values_equal_the_paper_source():
    """Tables 4-6 of ../shared/paper/sensemap-paper.tex, cell by cell, against paper_values.yaml."""
    tex = PAPER_TEX.read_text()
    v = paper.load(REPO_VALUES)
    t4, t5, t6 = tex_rows(tex, "tab4"), tex_rows(tex, "tab5"), tex_rows(tex, "tab6")
    for name, model in (("Unet", "unet"), ("SenseMapNet", "sensemapnet")):
        got = [v.value("table4", f"{model}/{loss}", c) for loss in ("mse", "mix") for c in ("ssim", "lpips", "fid")]
        assert got == t4[name]
    for name, row in (("LaMa-Fourier", "lama_fourier"), ("Unet", "unet"), ("SenseMapNetLarge", "sensemapnet_large"),
                      ("SenseMapNet", "sensemapnet")):
        assert [v.value("table5", row, c) for c in ("params_m", "ssim", "lpips", "fid")] == t5[name]
    for name, row in (("Frontier-base", "frontier"), ("SenseMap", "sensemap"), ("SenseMapLarge", "sensemap_large")):
        got = [v.value("table6", row, c) for c in ("time_s", "coverage", "ra")]
        assert [g for g in got if g is not None] == t6[name]
    import sensemap_bench.data.dataset_stats as dstats

    d = dstats.paper_values()
    for label, key, rows in (("tab1", "table1_obs_pixels", {"Free": "free", "Uncertain": "unknown", "Obstacle": "obstacle"}),
                             ("tab2", "table2_gt_pixels", {"Free": "free", "Obstacle": "obstacle",
                                                           "Radio(free/obstacle)": "ratio_free_obstacle"}),
                             ("tab3", "table3_coverage", {"Coverage": "coverage"})):
        published = tex_rows(tex, label)
        for name, row in rows.items():
            assert [d[key][row][s] for s in ("mean", "max", "min", "std", "var")] == published[name], (label, name)


def test_footnote_naming_an_unknown_cell_is_an_error(tmp_path):
    path = tmp_path / "paper_values.yaml"
    path.write_text("footnotes:\n  - {id: x, cells: [table4.unet/mix.psnr], text: t}\n")
    with pytest.raises(ValueError, match=r"footnotes\[0\]: cell 'table4.unet/mix.psnr'"):
        paper.load(path)


def test_not_reported_is_kept_apart_from_missing(tmp_path):
    path = tmp_path / "paper_values.yaml"
    path.write_text("table6:\n  frontier: {ra: not reported, coverage: null}\n")
    v = paper.load(path)
    assert v.value("table6", "frontier", "ra") is None and v.not_reported("table6", "frontier", "ra")
    assert not v.not_reported("table6", "frontier", "coverage")
    t = build_table(schema.TABLE6, query.runs_frame([]), v, "demo", UI)
    assert t.cell("frontier", "ra").paper_note == "not reported" and t.cell("frontier", "coverage").paper_note == ""


@pytest.mark.parametrize("text,needle", [
    ("table4:\n  resnet/mse: {ssim: 1}\n", "table4.resnet/mse: unknown row"),
    ("table5:\n  unet: {psnr: 1}\n", "table5.unet.psnr: unknown column"),
    ("table6:\n  frontier: {time_s: fast}\n", "expected a number, null or 'not reported'"),
    ("- a\n- b\n", "expected a mapping"),
])
def test_bad_paper_values_name_the_key(tmp_path, text, needle):
    path = tmp_path / "paper_values.yaml"
    path.write_text(text)
    with pytest.raises(ValueError, match="paper_values.yaml") as err:
        paper.load(path)
    assert needle in str(err.value)


def test_dataset_key_of_the_same_file_is_ignored(tmp_path):
    path = tmp_path / "paper_values.yaml"
    path.write_text("dataset:\n  table1: {free: {mean: 1.0}}\ntable6:\n  sensemap: {ra: 0.88}\n")
    assert paper.load(path).value("table6", "sensemap", "ra") == 0.88
