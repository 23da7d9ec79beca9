"""Atomic checkpoint files, the kept predecessor, and the fallback when the newest is corrupt."""

from __future__ import annotations

import logging

import pytest
import torch

from sensemap_bench.train import checkpoints as ck


def fake_ckpt(epoch: int) -> dict:
    return {
        "state_dict": {"model.w": torch.full((2,), float(epoch))},
        "epoch": epoch,
        "global_step": 10 * (epoch + 1),
        "loops": {},
        "optimizer_states": [],
    }


def test_atomic_save_rotates_previous_and_leaves_no_temp_files(tmp_path):
    path = tmp_path / "run" / ck.LAST
    ck.atomic_torch_save(fake_ckpt(0), path)
    ck.atomic_torch_save(fake_ckpt(1), path)
    assert ck.read_checkpoint(path)["epoch"] == 1
    assert ck.read_checkpoint(ck.previous_path(path))["epoch"] == 0
    assert sorted(p.name for p in path.parent.iterdir()) == ["last.ckpt", "last.prev.ckpt"]
    assert path.stat().st_mode & 0o044, "checkpoints are readable like ordinary files"


def test_resume_point_is_last_when_readable(tmp_path):
    ck.atomic_torch_save(fake_ckpt(0), tmp_path / ck.LAST)
    ck.atomic_torch_save(fake_ckpt(1), tmp_path / ck.LAST)
    point = ck.find_resume_checkpoint(tmp_path)
    assert point == ck.ResumePoint(tmp_path / ck.LAST, 1, 20)


def test_no_checkpoint_means_fresh_start(tmp_path):
    assert ck.find_resume_checkpoint(tmp_path) is None


def test_corrupt_last_falls_back_to_previous_with_a_clear_error(tmp_path, caplog):
    ck.atomic_torch_save(fake_ckpt(2), tmp_path / ck.LAST)
    ck.atomic_torch_save(fake_ckpt(3), tmp_path / ck.LAST)
    data = (tmp_path / ck.LAST).read_bytes()
    (tmp_path / ck.LAST).write_bytes(data[: len(data) // 2])  # torn file
    with caplog.at_level(logging.ERROR, logger="sensemap_bench.train.checkpoints"):
        point = ck.find_resume_checkpoint(tmp_path)
    assert point.epoch == 2
    assert point.path == tmp_path / ck.LAST, "the good predecessor becomes last.ckpt again"
    assert ck.read_checkpoint(tmp_path / ck.LAST)["epoch"] == 2
    assert (tmp_path / "last.corrupt.ckpt").exists()
    messages = " ".join(r.getMessage() for r in caplog.records)
    assert "last.ckpt" in messages and "unreadable checkpoint" in messages and "falling back" in messages


def test_every_candidate_corrupt_raises_naming_the_files(tmp_path):
    (tmp_path / ck.LAST).write_bytes(b"garbage")
    (tmp_path / "last.prev.ckpt").write_bytes(b"more garbage")
    with pytest.raises(ck.CheckpointError, match=r"last\.ckpt.*last\.prev\.ckpt"):
        ck.find_resume_checkpoint(tmp_path)


def test_incomplete_checkpoint_dict_is_rejected(tmp_path):
    torch.save({"state_dict": {}}, tmp_path / "x.ckpt")
    with pytest.raises(ck.CheckpointError, match="not a full training checkpoint.*epoch"):
        ck.read_checkpoint(tmp_path / "x.ckpt")


def test_clear_checkpoints_only_removes_ckpt_files(tmp_path):
    ck.atomic_torch_save(fake_ckpt(0), tmp_path / ck.BEST)
    (tmp_path / "notes.txt").write_text("keep")
    ck.clear_checkpoints(tmp_path)
    assert [p.name for p in tmp_path.iterdir()] == ["notes.txt"]


def test_checkpoint_dir_is_keyed_by_run_key(tmp_path):
    assert ck.checkpoint_dir(tmp_path, "abc123") == tmp_path / "outputs" / "checkpoints" / "abc123"


def test_weights_only_export_keeps_the_weights_and_drops_the_optimiser(tmp_path):
    full = fake_ckpt(3)
    full["state_dict"] = {"model.w": torch.arange(1000, dtype=torch.float32)}
    full["optimizer_states"] = [{"state": {0: {"exp_avg": torch.zeros(1000), "exp_avg_sq": torch.zeros(1000)}}}]
    ck.atomic_torch_save(full, tmp_path / ck.BEST)
    out = ck.export_weights(tmp_path / ck.BEST, tmp_path / "export" / ck.BEST)
    slim = torch.load(out, weights_only=False)
    assert slim["weights_only"] is True and slim["epoch"] == 3
    assert "optimizer_states" not in slim and "loops" not in slim
    assert out.stat().st_size < 0.6 * (tmp_path / ck.BEST).stat().st_size
    torch.testing.assert_close(ck.load_model_weights(out)["model.w"], full["state_dict"]["model.w"])
    with pytest.raises(ck.CheckpointError, match="not a full training checkpoint"):
        ck.read_checkpoint(out)  # cannot be resumed from, and says so


def test_load_model_weights_names_a_file_without_weights(tmp_path):
    torch.save({"epoch": 1}, tmp_path / "w.ckpt")
    with pytest.raises(ck.CheckpointError, match=r"w\.ckpt.*no 'state_dict'"):
        ck.load_model_weights(tmp_path / "w.ckpt")
    (tmp_path / "t.ckpt").write_bytes(b"PK\x03\x04 torn")
    with pytest.raises(ck.CheckpointError, match=r"t\.ckpt: unreadable"):
        ck.load_model_weights(tmp_path / "t.ckpt")
