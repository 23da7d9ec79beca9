"""Suite-wide rules, so that every test (and every test added later) runs safely under pytest-xdist.

``make test`` runs the suite over the cores (``-n auto``): each worker is a separate process and tests
run in any order, several at once. A test is xdist-safe when it
- writes only under ``tmp_path`` / ``tmp_path_factory`` (per worker; never into the checkout, ``~`` or
  a fixed ``/tmp`` name) and points the app there (``SENSEMAP_ROOT``, ``tracking.uri``, ``paths.*``);
- takes ports from ``sensemap_bench.tracking.server.free_port()`` (the kernel's free port), never a
  fixed number;
- builds what is expensive once per worker in a ``scope="session"`` fixture (e.g. ``store_template``);
- needs a system package through ``sensemap_bench.sysdeps.problem(...)`` + ``pytest.fail`` (``make
  deps``'s instruction), never a skip.
This file also gives each worker its share of the cores (threads of torch, BLAS and numba), orders the
tests (end-to-end modules first), and in the xdist controller fills numba's kernel cache and starts the
run's one warm app server before the workers exist.
"""

from __future__ import annotations

import os
import subprocess
import sys

import pytest


def _worker_threads() -> int | None:
    """Cores per xdist worker (None outside xdist): N workers on C cores get C // N threads each."""
    workers = int(os.environ.get("PYTEST_XDIST_WORKER_COUNT", "0") or 0)
    if not os.environ.get("PYTEST_XDIST_WORKER") or workers < 1:
        return None
    return max(1, (os.cpu_count() or 1) // workers)


THREADS = _worker_threads()
if THREADS is not None:
    # before torch/numba are imported; inherited by the app subprocesses the tests start
    for var in ("OMP_NUM_THREADS", "MKL_NUM_THREADS", "OPENBLAS_NUM_THREADS", "NUMBA_NUM_THREADS"):
        os.environ.setdefault(var, str(THREADS))


def pytest_configure(config):
    from tests.helpers import yaml_cache

    yaml_cache.install()
    if config.getoption("numprocesses", None) and not hasattr(config, "workerinput"):
        compiling = _compile_numba_kernels()
        if _may_select_slow_tests(config):  # every app job is a slow test (the marker says so)
            _share_one_warm_server()
        if compiling.wait() != 0:
            print(f"tests.helpers.numba_cache failed (exit {compiling.returncode}): the workers compile "
                  "the numba kernels themselves", file=sys.stderr)
    if THREADS is not None:
        import torch

        torch.set_num_threads(THREADS)


def pytest_collection_modifyitems(config, items):
    """Modules with end-to-end (``slow``) tests first, the rest after, each in its usual order.

    ``make test`` hands tests out with xdist's ``load`` scheduler: chunks from the front of this list to
    whichever worker runs low. Long tests first and short ones last is the classic longest-first rule:
    the run ends on short tests, so no core waits long for the other. In file order the last were the
    2×2 sweep and a SIGKILL-resume training (53 s), and one core sat idle for 38 s of a 556 s run.
    Whole modules move, so a module fixture is built once."""
    slow_modules = {item.module.__name__ for item in items if item.get_closest_marker("slow")}
    items.sort(key=lambda item: item.module.__name__ not in slow_modules)


def pytest_runtest_setup(item):
    """A ``realdata`` test without ``../shared`` fails at once, saying what is missing and how to run the
    rest, not deep inside with a missing-file error (CI always has the folder; a clone alone does not)."""
    if not item.get_closest_marker("realdata"):
        return
    from tests.helpers.maps import SHARED_DATA  # imported here: only realdata tests need the world stack

    if not SHARED_DATA.is_dir():
        pytest.fail(f"{item.nodeid} reads the real floor plans and the paper in {SHARED_DATA.parent}, which is "
                    "absent: put the shared folder beside the checkout (../shared/data, ../shared/paper), or run "
                    "pytest -m 'not realdata'", pytrace=False)


def _may_select_slow_tests(config) -> bool:
    """Whether ``-m`` leaves any ``slow`` test selected (``make test-fast``'s ``not slow`` does not)."""
    markexpr = config.getoption("markexpr", "") or ""
    if not markexpr:
        return True
    from _pytest.mark.expression import Expression

    expression = Expression.compile(markexpr)
    return any(expression.evaluate(lambda name, others=others, **_: name == "slow" or others)
               for others in (False, True))


def _compile_numba_kernels() -> subprocess.Popen:
    """Fill numba's on-disk cache before the xdist workers start (``tests.helpers.numba_cache``: on a
    fresh clone every worker and app process compiled the same kernels at once); runs beside the warm
    server's start-up, and the controller waits for it."""
    from tests.helpers.warm import REPO, with_repo_on_path

    return subprocess.Popen([sys.executable, "-m", "tests.helpers.numba_cache"], cwd=REPO,
                            env=with_repo_on_path(dict(os.environ)), stdin=subprocess.DEVNULL)


def _share_one_warm_server() -> None:
    """The xdist controller starts the run's warm app server (``tests.helpers.warm``) before the workers
    exist, so they inherit its address and fork their app processes from it: one server importing the
    stack (~15 s of CPU) instead of one per worker, and it starts while the workers collect."""
    from tests.helpers import warm

    if os.environ.get("SENSEMAP_TEST_COLD") != "1" and warm.SHARED_ENV not in os.environ:
        os.environ[warm.SHARED_ENV] = warm.warm_app().address


@pytest.fixture(autouse=True)
def worker_keeps_its_threads():
    """Code under test may set torch's thread count for its process (a deployed predictor, ``task.threads``,
    an explore worker); restore the worker's share afterwards. Left at 2 threads while the other worker
    is busy, torch's OpenMP threads wait on each other: measured, the next test's 30 training steps and
    ONNX export took 74 s of CPU instead of 20."""
    import sys

    torch = sys.modules.get("torch")
    before = torch.get_num_threads() if torch is not None else THREADS
    yield
    torch = sys.modules.get("torch")
    if torch is not None and before is not None and torch.get_num_threads() != before:
        torch.set_num_threads(before)


@pytest.fixture(autouse=True)
def no_hydra_state_between_tests():
    """A test that runs the Hydra app in-process leaves HydraConfig (choices, output dir) set in its
    worker; clear it so the next test there sees the state a fresh process has."""
    yield
    from hydra.core.global_hydra import GlobalHydra
    from hydra.core.hydra_config import HydraConfig

    HydraConfig.instance().cfg = None
    GlobalHydra.instance().clear()


@pytest.fixture(scope="session")
def compose():
    """``compose(*overrides, hydra=False)``: the project's config as the app composes it, with overrides
    (``hydra=True`` keeps the ``hydra`` node). The one way tests compose configs."""
    from tests.helpers.config import compose_config

    return compose_config


@pytest.fixture(scope="session")
def store_template(tmp_path_factory):
    """One migrated MLflow sqlite file for the run (all xdist workers), copied into every test's store."""
    from tests.helpers.app import migrated_sqlite  # imported after the thread settings above
    from tests.helpers.shared import built_once

    folder = built_once(tmp_path_factory, "store-template", lambda root: migrated_sqlite(root / "template.db"))
    return migrated_sqlite(folder / "template.db")


@pytest.fixture
def store(tmp_path, store_template):
    """An isolated project root with its own sqlite store (see tests.helpers.app)."""
    from tests.helpers.app import isolated_store

    return isolated_store(tmp_path, template=store_template)


@pytest.fixture(scope="session")
def report_store(tmp_path_factory, store_template):
    """The MLflow store of known runs the report tests build reports from (tests.helpers.report_store),
    made once for all workers."""
    from tests.helpers.report_store import shared_store

    return shared_store(tmp_path_factory, store_template)


@pytest.fixture(scope="session")
def made_report(tmp_path_factory, report_store):
    """What ``make report`` runs with the demo preset (``task=report experiment=demo``), in a subprocess
    on the known store, once for all workers: the project root it wrote ``reports/`` under, and the
    run's exit code and output (``AppRun``)."""
    from tests.helpers.app import AppRun, app_env, run_app
    from tests.helpers.shared import built_once

    def run(root):
        AppRun.save(run_app(["task=report", "experiment=demo"], app_env(root, report_store.uri), root,
                            timeout=300), root)

    return AppRun.load(built_once(tmp_path_factory, "made-report", run))
