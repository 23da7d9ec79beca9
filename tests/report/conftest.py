"""The report tests read the known MLflow store (``tests.helpers.report_store``)."""

from __future__ import annotations

import pytest


@pytest.fixture(scope="session")
def store(report_store):
    return report_store
