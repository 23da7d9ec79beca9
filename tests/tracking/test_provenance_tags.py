"""Run tags: the user's ``+tags.*`` reach MLflow, and cannot overwrite the harness's own."""

from omegaconf import OmegaConf

from sensemap_bench.tracking.run import log_provenance


class RecordingRun:
    def __init__(self):
        self.tags, self.params, self.texts = {}, {}, {}

    def set_tags(self, tags):
        self.tags.update(tags)

    def log_params(self, params):
        self.params.update(params)

    def log_text(self, text, name):
        self.texts[name] = text


def test_user_tags_are_added_and_harness_tags_win():
    cfg = OmegaConf.create({"scale": "demo", "seed": 1, "tags": {"purpose": "explorer", "task": "forged", "n": 3}})
    run = RecordingRun()
    log_provenance(run, cfg, "train", {"model": "unet"}, key="k1", sweep_id=None, overrides=["+tags.purpose=explorer"])
    assert run.tags["purpose"] == "explorer" and run.tags["n"] == "3"
    assert run.tags["task"] == "train" and run.tags["model"] == "unet" and run.tags["scale"] == "demo"
    assert run.params["tags.purpose"] == "explorer"
    assert "+tags.purpose=explorer" in run.texts["config/overrides.yaml"]


def test_no_tags_node_is_fine():
    run = RecordingRun()
    log_provenance(run, OmegaConf.create({"seed": 0}), "stats", {}, key="k2", sweep_id="s", overrides=[])
    assert run.tags["task"] == "stats" and run.tags["sweep_id"] == "s" and "purpose" not in run.tags
