"""Stores that cannot be used as given: one line naming the store, exit 1, and no run or folder made.

A read-only store as root needs the immutable flag (permissions do not stop root); without root,
mode 0444 does it.
"""

from __future__ import annotations

import os
import shutil
import subprocess
from pathlib import Path

import pytest

from sensemap_bench.tracking.store import TrackingUnavailable, check_sqlite_path
from tests.faults.faults_helpers import APP_TIMEOUT, METRICS, failed_with, statuses
from tests.helpers.app import run_app, sqlite_uri


def make_read_only(path: Path) -> None:
    if os.geteuid() != 0:
        path.chmod(0o444)
    elif (
        shutil.which("chattr") is None
        or subprocess.run(["chattr", "+i", str(path)], check=False).returncode != 0
    ):
        pytest.fail("running as root, a read-only store needs `chattr +i` (e2fsprogs) on a filesystem that "
                    "supports it; neither works here", pytrace=False)
    with pytest.raises(PermissionError):  # the file really is read-only, for root too
        open(path, "ab").close()


def make_writable(path: Path) -> None:
    if os.geteuid() == 0:
        subprocess.run(["chattr", "-i", str(path)], check=False)
    path.chmod(0o644)


@pytest.fixture
def read_only_store(store):
    db = Path(store.uri.removeprefix("sqlite:///"))
    make_read_only(db)
    yield store, db
    make_writable(db)


def test_missing_folder_is_refused(tmp_path):
    uri = sqlite_uri(tmp_path / "no" / "such" / "dir" / "x.db")
    with pytest.raises(
        TrackingUnavailable, match="folder .*no/such/dir does not exist .*tracking.create_dirs"
    ):
        check_sqlite_path(uri)
    assert not (tmp_path / "no").exists()


def test_missing_folder_is_made_on_request(tmp_path):
    check_sqlite_path(sqlite_uri(tmp_path / "new" / "x.db"), create_dirs=True)
    assert (tmp_path / "new").is_dir()


def test_read_only_file_is_refused(read_only_store):
    store, db = read_only_store
    with pytest.raises(TrackingUnavailable, match=f"store {db} is read-only"):
        check_sqlite_path(store.uri)


@pytest.mark.slow
def test_read_only_store_through_the_app(read_only_store):
    store, db = read_only_store
    before = db.stat().st_mtime_ns
    out = run_app(METRICS, store.env, store.root, timeout=APP_TIMEOUT)
    failed_with(out, f"store {db} is read-only")
    assert db.stat().st_mtime_ns == before
    assert len(out.stderr.splitlines()) <= 4, out.stderr  # no SQLAlchemy traceback


@pytest.mark.slow
def test_mistyped_sqlite_path_through_the_app(store, tmp_path):
    missing = tmp_path / "nonexistent" / "dir"
    out = run_app(
        [*METRICS, f"tracking.uri=sqlite:///{missing}/x.db"], store.env, store.root, timeout=APP_TIMEOUT
    )
    failed_with(out, f"folder {missing} does not exist")
    assert not missing.parent.exists()
    assert statuses(store.uri) == []  # nothing went to the default store either


@pytest.mark.slow
def test_create_dirs_makes_the_store(store, tmp_path):
    folder = tmp_path / "fresh" / "dir"
    uri = f"sqlite:///{folder}/x.db"
    out = run_app(
        [*METRICS, f"tracking.uri={uri}", "tracking.create_dirs=true"],
        store.env,
        store.root,
        timeout=APP_TIMEOUT,
    )
    assert out.returncode == 0, out.stderr[-3000:]
    assert statuses(uri, "sbtest_metrics") == ["FINISHED"]
