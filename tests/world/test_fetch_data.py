import hashlib
import http.server
import io
import json
import tarfile
import threading
from pathlib import Path
from typing import ClassVar

import pytest
import yaml

from sensemap_bench.tasks.fetch_data import FetchError, download, fetch_one
from sensemap_bench.world.sources import HouseExpoSource


class RangeHandler(http.server.SimpleHTTPRequestHandler):
    """Serves files with Range support and counts the bytes sent (to prove a resume happened)."""

    sent = 0
    ranges: ClassVar[list] = []

    def do_GET(self):
        path = Path(self.server.root) / self.path.lstrip("/")
        if not path.is_file():
            self.send_error(404)
            return
        data = path.read_bytes()
        rng = self.headers.get("Range")
        RangeHandler.ranges.append(rng)
        start = 0
        if rng:
            start = int(rng.split("=")[1].split("-")[0])
            if start >= len(data):
                self.send_error(416)
                return
            self.send_response(206)
            self.send_header("Content-Range", f"bytes {start}-{len(data) - 1}/{len(data)}")
        else:
            self.send_response(200)
        body = data[start:]
        self.send_header("Content-Length", str(len(body)))
        self.end_headers()
        RangeHandler.sent += len(body)  # counted before writing: the client may finish first
        self.wfile.write(body)

    def log_message(self, *a):
        """Keep the test output free of the server's per-request log lines."""


@pytest.fixture
def server(tmp_path):
    root = tmp_path / "www"
    root.mkdir()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), RangeHandler)
    httpd.root = str(root)
    t = threading.Thread(target=httpd.serve_forever, daemon=True)
    t.start()
    RangeHandler.sent, RangeHandler.ranges = 0, []
    yield root, f"http://127.0.0.1:{httpd.server_address[1]}"
    httpd.shutdown()


def _archive(root: Path) -> tuple[Path, str]:
    buf = io.BytesIO()
    with tarfile.open(fileobj=buf, mode="w:gz") as tf:
        for i in range(3):
            rec = {"verts": [[0, 0], [3 + i, 0], [3 + i, 3], [0, 3]], "id": f"m{i}", "room_category": {},
                   "room_num": 0, "bbox": {"min": [0, 0], "max": [3 + i, 3]}}
            raw = json.dumps(rec).encode()
            info = tarfile.TarInfo(f"HouseExpo/json/m{i}.json")
            info.size = len(raw)
            tf.addfile(info, io.BytesIO(raw))
    data = buf.getvalue()
    p = root / "json.tar.gz"
    p.write_bytes(data)
    return p, hashlib.sha256(data).hexdigest()


def test_download_resumes_with_range_and_verifies(server, tmp_path):
    root, base = server
    arc, sha = _archive(root)
    dest = tmp_path / "dl" / "json.tar.gz"
    dest.parent.mkdir()
    half = arc.read_bytes()[: arc.stat().st_size // 2]
    (dest.parent / "json.tar.gz.part").write_bytes(half)  # an interrupted earlier run
    download(f"{base}/json.tar.gz", dest, sha)
    assert dest.read_bytes() == arc.read_bytes()
    assert RangeHandler.ranges[-1] == f"bytes={len(half)}-"
    assert RangeHandler.sent == arc.stat().st_size - len(half)


def test_bad_checksum_is_rejected(server, tmp_path):
    root, base = server
    _archive(root)
    with pytest.raises(FetchError, match="sha256"):
        download(f"{base}/json.tar.gz", tmp_path / "x.tar.gz", "0" * 64)
    assert not (tmp_path / "x.tar.gz").exists()


def test_missing_file_is_a_clear_error(server, tmp_path):
    _, base = server
    with pytest.raises(FetchError, match="404"):
        download(f"{base}/nope.tar.gz", tmp_path / "n.tar.gz")


def test_fetch_unpack_register_and_load(server, tmp_path):
    root, base = server
    _, sha = _archive(root)
    reg = tmp_path / "data" / "sources.yaml"
    entry = fetch_one("houseexpo", {"url": f"{base}/json.tar.gz", "sha256": sha, "kind": "houseexpo"},
                      tmp_path / "data" / "sources", reg, 10)
    registry = yaml.safe_load(reg.read_text())
    assert registry["houseexpo"]["sha256"] == sha and registry["houseexpo"]["sha256_verified"]
    src = HouseExpoSource(str(Path(entry["root"]) / "HouseExpo"))
    assert [p.id for p in src] == ["m0", "m1", "m2"]
    src2 = HouseExpoSource(entry["root"], archive=entry["archive"])
    assert len(src2) == 3
