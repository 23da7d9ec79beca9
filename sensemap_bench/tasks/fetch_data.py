"""``task=fetch_data``: download the upstream floor-plan archives (HTTP Range resume, sha256 check),
unpack them and register them in ``<paths.data>/sources.yaml`` so that configs can point at them.

Pure functions (``download``, ``unpack``, ``register``) are separate from the task so the tests can
drive them against a loopback HTTP server.
"""

from __future__ import annotations

import hashlib
import logging
import shutil
import tarfile
import time
import urllib.error
import urllib.request
import zipfile
from pathlib import Path

import yaml

log = logging.getLogger(__name__)
CHUNK = 1 << 16


class FetchError(RuntimeError):
    """A download, checksum or unpacking failure; the message names the archive and URL."""


def sha256_of(path: Path) -> str:
    """Hex SHA-256 of the file at ``path``, read in 1 MiB blocks."""
    h = hashlib.sha256()
    with open(path, "rb") as f:
        for block in iter(lambda: f.read(1 << 20), b""):
            h.update(block)
    return h.hexdigest()


def download(url: str, dest: str | Path, sha256: str | None = None, timeout_s: float = 60.0,
             retries: int = 3) -> Path:
    """Download ``url`` to ``dest``, resuming a ``dest.part`` left by an interrupted run with an HTTP
    Range request (restarting if the server ignores it), then check ``sha256`` when given."""
    dest = Path(dest)
    dest.parent.mkdir(parents=True, exist_ok=True)
    if dest.is_file() and sha256 and sha256_of(dest) == sha256.lower():
        log.info("%s already present and verified", dest)
        return dest
    part = dest.with_name(dest.name + ".part")
    for attempt in range(1, retries + 1):
        have = part.stat().st_size if part.exists() else 0
        req = urllib.request.Request(url, headers={"Range": f"bytes={have}-"} if have else {})
        try:
            with urllib.request.urlopen(req, timeout=timeout_s) as resp:
                status = resp.status
                if have and status == 206:
                    mode = "ab"
                elif status == 200:
                    mode, have = "wb", 0
                else:
                    raise FetchError(f"{url}: unexpected HTTP status {status}")
                with open(part, mode) as f:
                    shutil.copyfileobj(resp, f, CHUNK)
            break
        except urllib.error.HTTPError as exc:
            if exc.code == 416 and have:  # range past the end: the part file is complete
                break
            raise FetchError(f"{url}: HTTP {exc.code} {exc.reason}") from None
        except (urllib.error.URLError, TimeoutError, ConnectionError) as exc:
            if attempt == retries:
                raise FetchError(f"{url}: {exc} (after {retries} attempts; rerun to resume)") from None
            log.warning("%s: %s; retrying (attempt %d)", url, exc, attempt + 1)
            time.sleep(min(2.0 * attempt, 5.0))
    digest = sha256_of(part)
    if sha256 and digest != sha256.lower():
        bad = part.with_name(part.name + ".bad")
        part.replace(bad)
        raise FetchError(f"{url}: sha256 {digest} does not match the configured {sha256} (kept as {bad})")
    if not sha256:
        log.warning("%s: no sha256 configured; downloaded file has sha256 %s (recorded in the registry)", url, digest)
    part.replace(dest)
    return dest


def unpack(archive: str | Path, out_dir: str | Path) -> Path:
    """Unpack a .tar(.gz/.bz2/.xz) or .zip into ``out_dir``, refusing members that escape it."""
    archive, out_dir = Path(archive), Path(out_dir)
    out_dir.mkdir(parents=True, exist_ok=True)
    root = out_dir.resolve()
    if zipfile.is_zipfile(archive):
        with zipfile.ZipFile(archive) as zf:
            for name in zf.namelist():
                if not (root / name).resolve().is_relative_to(root):
                    raise FetchError(f"{archive}: member {name!r} escapes the target folder")
            zf.extractall(out_dir)
    elif tarfile.is_tarfile(archive):
        with tarfile.open(archive, "r:*") as tf:
            for m in tf.getmembers():
                if not (root / m.name).resolve().is_relative_to(root) or m.issym() or m.islnk():
                    raise FetchError(f"{archive}: member {m.name!r} escapes the target folder or is a link")
            tf.extractall(out_dir, filter="data")
    else:
        raise FetchError(f"{archive}: neither a tar nor a zip archive")
    return out_dir


def register(registry: str | Path, name: str, entry: dict) -> Path:
    """Add or replace ``name`` in the YAML registry of fetched sources."""
    registry = Path(registry)
    registry.parent.mkdir(parents=True, exist_ok=True)
    data = yaml.safe_load(registry.read_text()) if registry.is_file() else {}
    data = data or {}
    data[name] = entry
    tmp = registry.with_suffix(".tmp")
    tmp.write_text(yaml.safe_dump(data, sort_keys=True))
    tmp.replace(registry)
    return registry


def fetch_one(name: str, spec: dict, dest_root: Path, registry: Path, timeout_s: float) -> dict:
    """Download archive ``name`` per ``spec`` (checking its SHA-256 if given), unpack it under ``dest_root``
    and record it in ``registry``; returns the record."""
    url = spec["url"]
    fname = spec.get("filename") or url.rstrip("/").rsplit("/", 1)[-1]
    archive = download(url, dest_root / "archives" / fname, spec.get("sha256"), timeout_s)
    out = unpack(archive, dest_root / name)
    entry = {"kind": spec.get("kind", name), "url": url, "archive": str(archive), "root": str(out),
             "sha256": sha256_of(archive), "sha256_verified": bool(spec.get("sha256")),
             "fetched_at": time.strftime("%Y-%m-%dT%H:%M:%S")}
    register(registry, name, entry)
    return entry


def run(cfg, tracked_run):
    """Fetch the configured archives (all, or ``task.only``); returns their records by name."""
    t = cfg.task
    names = list(t.only) if t.get("only") else list(t.archives.keys())
    dest = Path(t.dest)
    out = {}
    for name in names:
        if name not in t.archives:
            raise KeyError(f"task.only: {name!r} is not one of {list(t.archives.keys())}")
        spec = dict(t.archives[name])
        log.info("fetching %s from %s", name, spec["url"])
        out[name] = fetch_one(name, spec, dest, Path(t.registry), float(t.timeout_s))
    tracked_run.log_dict(out, "fetched_sources.json")
    tracked_run.log_params({f"fetch.{k}.sha256": v["sha256"] for k, v in out.items()})
    return out
