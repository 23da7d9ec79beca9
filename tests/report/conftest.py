"""The shared MLflow store of the report tests (contents described in ``report_store``)."""

from __future__ import annotations

import time

import pytest

from tests.helpers.report_store import Store, build_store


@pytest.fixture(scope="session")
def store(tmp_path_factory) -> Store:
    start = time.perf_counter()
    s = build_store(tmp_path_factory.mktemp("mlstore"))
    assert time.perf_counter() - start < 60
    return s
