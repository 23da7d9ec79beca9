"""claims.json and the Claims section from the known store (report_store): every rule, a claim that
holds, one that fails, ones that cannot be judged, and the 95 % intervals where a claim is a mean."""

from __future__ import annotations

import json
import math
from pathlib import Path

import pytest

from sensemap_bench.report import claims, query, schema
from sensemap_bench.report.build import ReportSettings, build_report
from tests.helpers.report_store import EXPERIMENT, TRAIN

REPO_PAPER = Path(__file__).resolve().parents[2] / "reports" / "paper_values.yaml"


def by_id(items):
    return {c["id"] if isinstance(c, dict) else c.id: c for c in items}


@pytest.fixture(scope="module")
def judged(store, tmp_path_factory):
    out = tmp_path_factory.mktemp("claims")
    settings = ReportSettings(store.uri, EXPERIMENT, "demo", out, paper_values=REPO_PAPER, qualitative=False)
    report, folder = build_report(settings)
    return report, json.loads((folder / "claims.json").read_text()), (folder / "report.md").read_text()


def test_claims_json_lists_every_claim_with_its_verdict(judged):
    _, data, _ = judged
    c = by_id(data["claims"])
    assert set(c) == {"params.lama_fourier", "params.unet", "params.sensemapnet_large", "params.sensemapnet",
                      "table4.hybrid_beats_mse.unet", "table4.hybrid_beats_mse.sensemapnet",
                      "table5.sensemapnet_vs_unet", "table5.sensemapnet_beats_lama_ssim",
                      "table5.sensemapnet_beats_lama_fid", "lightweight.fastest_inference",
                      "table6.sensemap_faster", "table6.large_at_least_as_fast"}
    for claim in data["claims"]:
        assert claim["holds"] in (True, False, None) and claim["reason"] and claim["rule"]
    # parameter counts equal the paper's (store values): exact, within ±3 %
    assert all(c[f"params.{m}"]["holds"] is True for m in ("unet", "sensemapnet", "sensemapnet_large",
                                                            "lama_fourier"))
    # sensemapnet/mse row is the evaluate re-test (0.67) < mix 0.72: holds; unet/mse has no run: null
    assert c["table4.hybrid_beats_mse.sensemapnet"]["holds"] is True
    assert c["table4.hybrid_beats_mse.unet"]["holds"] is None
    assert "no usable run of unet/mse" in c["table4.hybrid_beats_mse.unet"]["reason"]
    # 0.72 ≥ 0.61 and 14.36 / 43.57 = 0.330 ≤ 1.03 / 3
    assert c["table5.sensemapnet_vs_unet"]["holds"] is True and "0.330" in c["table5.sensemapnet_vs_unet"]["ours"]
    assert c["table5.sensemapnet_beats_lama_ssim"]["holds"] is True
    # LaMa's FID was computed with random backbones: not comparable, not judged
    fid = c["table5.sensemapnet_beats_lama_fid"]
    assert fid["holds"] is None and "random" in fid["reason"]
    # latency not measured in this report run: not judged, and it says why
    assert c["lightweight.fastest_inference"]["holds"] is None
    assert "not measured" in c["lightweight.fastest_inference"]["reason"]
    # Table 6: 1 − 1200/2000 = 40 % ≥ 40 % at coverage 0.89, RA 0.87: holds; large 1300 s > 1200 s: fails
    assert c["table6.sensemap_faster"]["holds"] is True
    assert c["table6.large_at_least_as_fast"]["holds"] is False
    assert data["summary"] == {"holds": 8, "fails": 1, "not_judged": 3, "total": 12}


def test_claims_section_tops_the_report(judged):
    _, _, md = judged
    assert md.index("## Claims") < md.index("## Table 4")
    assert "| SenseMapLarge explores at least as fast as SenseMap (Table 6) |" in md
    assert "8 hold, 1 fail, 3 not judged" in md
    assert "Training samples seen per model:" in md.split("## Claims")[0]


def test_intervals_counts_and_too_few_samples(store, tmp_path):
    """With per-map SSIM spread and episode std in the store's frame, claims carry n and a 95 % interval;
    the 2-episode Table 6 runs are flagged as not conclusive."""
    frame = query.load_runs(store.uri, EXPERIMENT, "demo")
    for key in ("sensemapnet/mix", "unet/mix", "lama_fourier/lama"):
        rows = frame["run_id"] == store.ids[key]
        frame.loc[rows, f"metrics.{claims.M_SSIM_STD}"] = 0.05
        frame.loc[rows, f"metrics.{claims.M_N_SAMPLES}"] = 400.0
    for key in ("frontier", "sensemap", "sensemap_large"):
        frame.loc[frame["run_id"] == store.ids[key], f"metrics.{claims.M_TIME_STD}"] = 300.0
    settings = ReportSettings(store.uri, EXPERIMENT, "demo", tmp_path, paper_values=REPO_PAPER, qualitative=False)
    report, _ = build_report(settings, frame)
    c = by_id(report.claims)
    smn_unet = c["table5.sensemapnet_vs_unet"]
    half = claims.Z95 * math.sqrt(2 * 0.05**2 / 400)
    d = TRAIN[("sensemapnet", "mix")][0] - TRAIN[("unet", "mix")][0]
    assert smn_unet.interval == pytest.approx((d - half, d + half))
    assert smn_unet.conclusive is True and "400" in smn_unet.n
    faster = c["table6.sensemap_faster"]
    lo, hi = faster.interval
    assert lo < 0.40 < hi and faster.conclusive is False
    assert faster.holds is True and "too few samples" in faster.reason and "2 and 2 episodes" in faster.n


def test_latency_rule_from_measurements_in_one_run(store):
    frame = query.load_runs(store.uri, EXPERIMENT, "demo")
    from sensemap_bench.report.paper import load
    from sensemap_bench.report.tables import build_table

    tables = {s.id: build_table(s, frame, load(REPO_PAPER), "demo") for s in schema.TABLES}
    fast = claims.Latency({"lama_fourier": 9.0, "unet": 7.0, "sensemapnet_large": 5.0, "sensemapnet": 2.0}, 64, 5)
    slow = claims.Latency({"lama_fourier": 9.0, "unet": 1.0, "sensemapnet_large": 5.0, "sensemapnet": 2.0}, 64, 5)
    assert by_id(claims.judge(tables, frame, fast))["lightweight.fastest_inference"].holds is True
    lost = by_id(claims.judge(tables, frame, slow))["lightweight.fastest_inference"]
    assert lost.holds is False and "fastest: unet" in lost.reason
    partial = claims.Latency({"sensemapnet": 2.0}, 64, 5)
    assert by_id(claims.judge(tables, frame, partial))["lightweight.fastest_inference"].holds is None


def test_interval_helpers():
    assert claims.mean_interval(1.0, 0.5, 100) == pytest.approx((1 - 0.098, 1 + 0.098), abs=1e-3)
    assert claims.mean_interval(1.0, None, 100) is None and claims.mean_interval(1.0, 0.5, 1) is None
    lo, hi = claims.reduction_interval(50.0, 10.0, 25, 100.0, 10.0, 25)
    assert lo < 0.5 < hi and (hi - lo) / 2 == pytest.approx(
        claims.Z95 * 0.5 * math.sqrt(10**2 / (25 * 50**2) + 10**2 / (25 * 100**2)))
    assert claims.sample_sd(3.0, 4) == pytest.approx(3.0 * math.sqrt(4 / 3))
    assert claims.conclusive((0.1, 0.2), 0.0) is True and claims.conclusive((-0.1, 0.2), 0.0) is False


@pytest.mark.slow
def test_measured_latency_covers_the_four_models():
    lat = claims.measure_latency(32, repeats=1, warmup=0)
    assert set(lat.ms) == set(claims.LATENCY_MODELS) and all(v > 0 for v in lat.ms.values())
