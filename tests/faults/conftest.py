import pytest

from sensemap_bench.tracking.testing import isolated_store, migrated_sqlite


@pytest.fixture(scope="session")
def store_template(tmp_path_factory):
    """One migrated MLflow sqlite file per session (per xdist worker), copied into every test's store."""
    return migrated_sqlite(tmp_path_factory.getbasetemp() / "template.db")


@pytest.fixture
def store(tmp_path, store_template):
    """An isolated project root with its own sqlite store (see sensemap_bench.tracking.testing)."""
    return isolated_store(tmp_path, template=store_template)
