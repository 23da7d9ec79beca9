"""``task=world_stats``: per-source summaries, what it logs, and a missing source skipped."""

import pytest

from sensemap_bench.tasks import world_stats
from tests.helpers.maps import HOUSEEXPO


class RecordingRun:
    def __init__(self):
        self.metrics, self.texts, self.dicts = {}, {}, {}

    def log_metrics(self, metrics, step=None):
        self.metrics.update(metrics)

    def log_text(self, text, name):
        self.texts[name] = text

    def log_dict(self, obj, name):
        self.dicts[name] = obj


@pytest.fixture
def config(compose):
    return lambda *overrides: compose("task=world_stats", *overrides)


def test_procedural_summary_is_logged_and_an_absent_source_is_skipped(tmp_path, caplog, config):
    cfg = config("~task.sources.houseexpo", "task.sources.procedural.n_plans=6",
                 f"task.sources.kth.root={tmp_path / 'nowhere'}")
    run = RecordingRun()
    summaries = world_stats.run(cfg, run)
    assert list(summaries) == ["procedural"]
    s = summaries["procedural"]
    assert s["plans"] == 6
    assert 0 < s["free_share_mean"] < 1 and 0 <= s["corridor_share_mean"] < 1
    assert s["rooms_median"] >= 2 and s["width_m_median"] > 5
    assert run.metrics["procedural.plans"] == 6
    assert "kth" in caplog.text and "skipped" in caplog.text
    table = run.texts["world_stats.md"].splitlines()
    assert table[0].startswith("| source | plans") and table[2].startswith("| procedural | 6 |")
    plans = run.dicts["world_stats.json"]["plans"]
    assert len(plans) == 6 and {p["set"] for p in plans} == {"procedural"}


def test_same_seed_same_statistics(config):
    cfg = config("~task.sources.houseexpo", "~task.sources.kth", "task.sources.procedural.n_plans=3")
    assert world_stats.run(cfg, RecordingRun()) == world_stats.run(cfg, RecordingRun())


@pytest.mark.realdata
def test_houseexpo_beside_procedural_on_real_plans(config):
    cfg = config(f"task.sources.houseexpo.root={HOUSEEXPO}", "task.sources.houseexpo.limit=20",
                 "~task.sources.kth", "task.sources.procedural.n_plans=3")
    summaries = world_stats.run(cfg, RecordingRun())
    assert summaries["houseexpo"]["plans"] == 20
    # HouseExpo houses are smaller than the procedural office/hospital floors
    assert summaries["houseexpo"]["width_m_median"] < summaries["procedural"]["width_m_median"]
