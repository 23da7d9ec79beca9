"""Test-split results as logged: a non-finite score is written, named and fails the run, never dropped."""

from __future__ import annotations

import json
import math

import pytest

from sensemap_bench.train.evaluation import NonFiniteMetrics, log_results, single_map_latency_ms


class RecordingRun:
    def __init__(self):
        self.metrics, self.tags, self.files = {}, {}, {}

    def log_metrics(self, metrics, step=None):
        self.metrics.update(metrics)

    def set_tags(self, tags):
        self.tags.update(tags)

    def log_dict(self, data, artifact):
        self.files[artifact] = json.dumps(data, default=str)


def test_finite_results_are_logged_as_metrics_and_json():
    run = RecordingRun()
    log_results(run, {"test/ssim": 0.5, "test/fid": 12.0})
    assert run.metrics == {"test/ssim": 0.5, "test/fid": 12.0} and "nonfinite_metrics" not in run.tags
    assert json.loads(run.files["metrics/test.json"]) == {"test/ssim": 0.5, "test/fid": 12.0}


def test_a_non_finite_result_is_kept_named_and_fails():
    run = RecordingRun()
    with pytest.raises(NonFiniteMetrics, match=r"non-finite test/fid=nan, test/lpips=inf \(kept in artifact "
                                               r"metrics/test.json\)"):
        log_results(run, {"test/ssim": 0.5, "test/fid": math.nan, "test/lpips": math.inf})
    assert run.metrics == {"test/ssim": 0.5}
    assert run.tags["nonfinite_metrics"] == "test/fid,test/lpips"
    assert "NaN" in run.files["metrics/test.json"]


def test_latency_not_measured_is_absent_not_nan():
    import torch

    assert single_map_latency_ms(torch.nn.Identity(), (3, 8, 8), 0, torch.device("cpu")) is None
