"""Every exception type of ours survives pickling (what a process pool does with a worker's error),
and a pool failure reports the worker's own error, file name included."""

from __future__ import annotations

import importlib
import inspect
import pickle
import pkgutil

import pytest

import baselines
import sensemap_bench
from sensemap_bench.data import dataset_stats, layout
from sensemap_bench.workers import WorkerError, portable
from tests.helpers.data import make_tiny_dataset


def our_exception_types() -> list[type[BaseException]]:
    found = {}
    for package in (sensemap_bench, baselines):
        for info in pkgutil.walk_packages(package.__path__, package.__name__ + "."):
            module = importlib.import_module(info.name)
            for _, obj in inspect.getmembers(module, inspect.isclass):
                if issubclass(obj, BaseException) and obj.__module__ == info.name:
                    found[f"{obj.__module__}.{obj.__qualname__}"] = obj
    return [found[k] for k in sorted(found)]


def example(cls: type[BaseException]) -> BaseException:
    """An instance made through the type's own constructor: one string per required parameter."""
    params = [
        p
        for p in inspect.signature(cls.__init__).parameters.values()
        if p.name != "self"
        and p.default is p.empty
        and p.kind in (p.POSITIONAL_ONLY, p.POSITIONAL_OR_KEYWORD)
    ]
    args = [f"/data/{p.name}.png" for p in params] or ["/data/x.png: something is wrong"]
    return cls(*args)


TYPES = our_exception_types()


def test_the_types_are_found():
    names = {t.__name__ for t in TYPES}
    assert {
        "LayoutError",
        "FloorPlanError",
        "ConfigError",
        "TrackingUnavailable",
        "JobLocked",
        "CheckpointError",
        "Terminated",
        "WorkerError",
    } <= names


@pytest.mark.parametrize("cls", TYPES, ids=[t.__name__ for t in TYPES])
def test_pickle_round_trip(cls):
    exc = example(cls)
    back = pickle.loads(pickle.dumps(exc))
    assert type(back) is cls and str(back) == str(exc) and "/data/" in str(back)


def test_layout_error_keeps_its_fields():
    back = pickle.loads(pickle.dumps(layout.LayoutError("/x/y.png", "truncated PNG")))
    assert (back.path.as_posix(), back.fault, str(back)) == (
        "/x/y.png",
        "truncated PNG",
        "/x/y.png: truncated PNG",
    )


class Unpicklable(Exception):
    def __init__(self, path, fault):
        super().__init__(f"{path}: {fault}")


def test_an_unpicklable_foreign_error_travels_as_its_message():
    carried = portable(Unpicklable("/a/b.png", "bad"))
    assert isinstance(carried, WorkerError) and str(carried) == "Unpicklable: /a/b.png: bad"


def test_corrupt_png_met_in_a_worker_names_the_file(tmp_path):
    """task=stats counts in 2 processes: the worker's LayoutError, not BrokenProcessPool."""
    root = make_tiny_dataset(tmp_path / "ds", n_train=12, n_test=12)
    bad = layout.obs_path(root, "test", "test0009.png")
    bad.write_bytes(bad.read_bytes()[:60])
    with pytest.raises(layout.LayoutError) as err:
        dataset_stats.collect_counts(root, workers=2, progress=False)
    assert err.value.path == bad and "truncated PNG" in str(err.value)
