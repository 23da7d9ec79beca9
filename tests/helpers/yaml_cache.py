"""Parse each config file once per test process, not once per compose.

Hydra reads and parses every YAML file of the defaults tree again at each compose (OmegaConf's loader
is PyYAML's pure-Python one), and the tests compose a few thousand times: in-process app runs compose
twice each, the config tests once per option. Keyed by the file's path, size and mtime, so a config a
test writes or edits is parsed afresh; every caller gets its own copy of the parsed config.
"""

from __future__ import annotations

import os

from omegaconf import OmegaConf

_PARSED: dict[tuple[str, int, int], tuple[dict, object]] = {}


def install() -> None:
    """Patch Hydra's file config source with the parse cache (idempotent)."""
    from hydra._internal.core_plugins.file_config_source import FileConfigSource
    from hydra.plugins.config_source import ConfigLoadError, ConfigResult, ConfigSource

    if getattr(FileConfigSource.load_config, "cached", False):
        return
    FileConfigSource.uncached_load_config = FileConfigSource.load_config

    def load_config(self, config_path: str) -> ConfigResult:
        full_path = os.path.realpath(os.path.join(self.path, self._normalize_file_name(config_path)))
        try:
            st = os.stat(full_path)
        except FileNotFoundError:
            raise ConfigLoadError(f"Config not found : {full_path}") from None
        key = (full_path, st.st_size, st.st_mtime_ns)
        if key not in _PARSED:
            with open(full_path, encoding="utf-8") as f:
                text = f.read()
            _PARSED[key] = (ConfigSource._get_header_dict(text[:512]),
                            OmegaConf.to_container(OmegaConf.create(text) if text.strip() else OmegaConf.create({})))
        header, container = _PARSED[key]
        return ConfigResult(config=OmegaConf.create(container), path=f"{self.scheme()}://{self.path}",
                            provider=self.provider, header=dict(header))

    load_config.cached = True
    FileConfigSource.load_config = load_config
