"""Fixtures for the data tests: tiny fake datasets written in the layout."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.helpers.data import write_dataset


@pytest.fixture
def tiny_dataset(tmp_path: Path) -> Path:
    """Five train maps and two test maps, three samples each."""
    return write_dataset(tmp_path / "ds", {"train": ["m0", "m1", "m2", "m3", "m4"], "test": ["m5", "m6"]},
                         per_map=3)
