"""Parse each config file once per test process, not once per compose.

Hydra reads and parses every YAML file of the defaults tree again at each compose (OmegaConf's loader
is PyYAML's pure-Python one), and the tests compose a few thousand times: in-process app runs compose
twice each, the config tests once per option. The cache sits in ``OmegaConf.load``, which Hydra's file
config source calls for every file (patching that source itself would not last: Hydra's plugin scanner
re-executes its module, redefining the class). Keyed by the file's path, size and mtime, so a file a
test writes or edits is parsed afresh; every caller gets its own copy of the parsed config.
"""

from __future__ import annotations

import os

from omegaconf import OmegaConf

_PARSED: dict[tuple[str, int, int], object] = {}


def install() -> None:
    """Patch ``OmegaConf.load`` with the parse cache (idempotent)."""
    if getattr(OmegaConf.load, "cached", False):
        return
    uncached = OmegaConf.load

    def load(file_):
        name = file_ if isinstance(file_, (str, os.PathLike)) else getattr(file_, "name", None)
        if not isinstance(name, (str, os.PathLike)):
            return uncached(file_)
        path = os.path.realpath(name)
        st = os.stat(path)
        key = (path, st.st_size, st.st_mtime_ns)
        if key not in _PARSED:
            _PARSED[key] = OmegaConf.to_container(uncached(file_))
        return OmegaConf.create(_PARSED[key])

    load.cached = True
    load.uncached = uncached
    OmegaConf.load = staticmethod(load)
