"""The model and data downloaders, against a local HTTP server only (nothing leaves 127.0.0.1)."""

import functools
import hashlib
import http.server
import os
import shutil
import socket
import struct
import subprocess
import sys
import threading
import zipfile
from dataclasses import dataclass, field
from pathlib import Path

import pytest
from conftest import DATA_DIR, MODEL_PATH

from sb3_agc.errors import AGCError
from sb3_agc.sim import assets
from sb3_agc.sim.assets import MODEL_SHA256, cache_dir, download, download_data, resolve_model, resolve_segments
from sb3_agc.sim.segments import Segment

AGC_ZOO = shutil.which("agc-zoo", path=os.path.dirname(sys.executable))
SEGMENT_NAMES = ("00000.csv", "00003.csv", "00007.csv")


def sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


class RangeHandler(http.server.SimpleHTTPRequestHandler):
    """Serves a folder, honours ``Range: bytes=N-`` with 206 (416 past the end), and records every request."""

    def log_message(self, format, *args):  # keep the test output clean
        pass

    def send_head(self):
        self.server.requests.append((self.path, self.headers.get("Range")))
        spec = self.headers.get("Range")
        path = Path(self.translate_path(self.path))
        if spec is None or self.server.ignore_range or not path.is_file():
            return super().send_head()
        assert spec.startswith("bytes=") and spec.endswith("-"), spec  # the only form download() sends
        start, size = int(spec[len("bytes=") : -1]), path.stat().st_size
        if start >= size:
            self.send_response(416)
            self.send_header("Content-Range", f"bytes */{size}")
            self.send_header("Content-Length", "0")
            self.end_headers()
            return None
        f = open(path, "rb")
        f.seek(start)
        self.send_response(206)
        self.send_header("Content-Type", self.guess_type(str(path)))
        self.send_header("Content-Range", f"bytes {start}-{size - 1}/{size}")
        self.send_header("Content-Length", str(size - start))
        self.end_headers()
        return f


@dataclass
class LocalServer:
    root: Path
    port: int
    requests: list[tuple[str, str | None]] = field(default_factory=list)
    httpd: http.server.ThreadingHTTPServer | None = None

    def url(self, name: str) -> str:
        return f"http://127.0.0.1:{self.port}/{name}"

    def add(self, name: str, content: bytes) -> Path:
        path = self.root / name
        path.write_bytes(content)
        return path


@pytest.fixture
def server(tmp_path):
    """An HTTP server on an ephemeral 127.0.0.1 port, serving ``tmp_path/www``; shut down after the test."""
    root = tmp_path / "www"
    root.mkdir()
    httpd = http.server.ThreadingHTTPServer(("127.0.0.1", 0), functools.partial(RangeHandler, directory=str(root)))
    local = LocalServer(root, httpd.server_address[1], httpd=httpd)
    httpd.requests = local.requests
    httpd.ignore_range = False
    thread = threading.Thread(target=httpd.serve_forever, kwargs={"poll_interval": 0.02}, daemon=True)
    thread.start()
    yield local
    httpd.shutdown()
    httpd.server_close()
    thread.join(timeout=5)


@pytest.fixture
def closed_url() -> str:
    """A URL on a local port that nothing listens on."""
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        port = s.getsockname()[1]
    return f"http://127.0.0.1:{port}/tinyphysics.onnx"


@pytest.fixture
def model_bytes() -> bytes:
    return MODEL_PATH.read_bytes()


def cli_env(**overrides: str | None) -> dict[str, str]:
    env = dict(os.environ)
    for key, value in overrides.items():
        if value is None:
            env.pop(key, None)
        else:
            env[key] = value
    return env


# --- the model ---------------------------------------------------------------------------------------------------------


def test_resolve_model_downloads_into_the_cache_then_reuses_it(server, model_bytes, monkeypatch):
    monkeypatch.delenv("AGC_MODEL", raising=False)
    server.add("tinyphysics.onnx", model_bytes)
    monkeypatch.setenv("AGC_MODEL_URL", server.url("tinyphysics.onnx"))
    cached = cache_dir() / "tinyphysics.onnx"
    assert not cached.exists()

    assert resolve_model() == cached
    assert sha256(cached) == MODEL_SHA256
    assert cached.read_bytes() == model_bytes
    assert not cached.with_name("tinyphysics.onnx.part").exists()
    assert server.requests == [("/tinyphysics.onnx", None)]

    assert resolve_model() == cached
    assert len(server.requests) == 1  # the cache answered


def test_resolve_model_prefers_the_option_then_the_environment(tmp_path, monkeypatch):
    for name in ("env.onnx", "option.onnx"):
        (tmp_path / name).write_bytes(b"a model")
    monkeypatch.setenv("AGC_MODEL", str(tmp_path / "env.onnx"))
    assert resolve_model(tmp_path / "option.onnx") == tmp_path / "option.onnx"
    assert resolve_model() == tmp_path / "env.onnx"
    # a file named but missing is refused, by the name it came by, not replaced by a download
    with pytest.raises(AGCError, match=r"missing.onnx: no such model file \(--model\)"):
        resolve_model(tmp_path / "missing.onnx")
    monkeypatch.setenv("AGC_MODEL", str(tmp_path / "gone.onnx"))
    with pytest.raises(AGCError, match=r"gone.onnx: no such model file \(AGC_MODEL\)"):
        resolve_model()


def test_sha256_mismatch_leaves_nothing_behind(server, model_bytes, monkeypatch):
    monkeypatch.delenv("AGC_MODEL", raising=False)
    server.add("tinyphysics.onnx", model_bytes[:-1] + b"x")
    monkeypatch.setenv("AGC_MODEL_URL", server.url("tinyphysics.onnx"))
    cached = cache_dir() / "tinyphysics.onnx"

    with pytest.raises(AGCError, match="sha256") as info:
        resolve_model()
    assert "--model" in str(info.value) and "AGC_MODEL" in str(info.value)
    assert not cached.exists()
    assert not cached.with_name("tinyphysics.onnx.part").exists()


def test_download_resumes_a_partial_file(server, model_bytes, tmp_path):
    server.add("tinyphysics.onnx", model_bytes)
    dest = tmp_path / "out" / "tinyphysics.onnx"
    dest.parent.mkdir()
    part = dest.with_name(dest.name + ".part")
    part.write_bytes(model_bytes[: 1 << 20])

    assert download(server.url("tinyphysics.onnx"), dest, MODEL_SHA256) == dest
    assert server.requests == [("/tinyphysics.onnx", f"bytes={1 << 20}-")]
    assert dest.read_bytes() == model_bytes
    assert sha256(dest) == MODEL_SHA256
    assert not part.exists()


def test_stale_part_longer_than_the_file_starts_over(server, model_bytes, tmp_path):
    """The server answers 416 to the resume; download() drops the .part and fetches the whole file."""
    server.add("tinyphysics.onnx", model_bytes)
    dest = tmp_path / "tinyphysics.onnx"
    part = dest.with_name(dest.name + ".part")
    part.write_bytes(b"\0" * (len(model_bytes) + 100))

    assert download(server.url("tinyphysics.onnx"), dest, MODEL_SHA256) == dest
    assert server.requests == [
        ("/tinyphysics.onnx", f"bytes={len(model_bytes) + 100}-"),
        ("/tinyphysics.onnx", None),
    ]
    assert dest.read_bytes() == model_bytes
    assert not part.exists()


def test_complete_part_starts_over(server, model_bytes, tmp_path):
    """A .part that already holds the whole file also gets 416, and ends as the right file."""
    server.add("tinyphysics.onnx", model_bytes)
    dest = tmp_path / "tinyphysics.onnx"
    dest.with_name(dest.name + ".part").write_bytes(model_bytes)

    assert download(server.url("tinyphysics.onnx"), dest, MODEL_SHA256) == dest
    assert [r[1] for r in server.requests] == [f"bytes={len(model_bytes)}-", None]
    assert dest.read_bytes() == model_bytes


def test_server_ignoring_range_overwrites_the_part(server, model_bytes, tmp_path):
    """A 200 reply to a resume replaces the .part instead of appending to it."""
    server.add("tinyphysics.onnx", model_bytes)
    server.httpd.ignore_range = True
    dest = tmp_path / "tinyphysics.onnx"
    part = dest.with_name(dest.name + ".part")
    junk = b"not a prefix of the model" * 1000
    part.write_bytes(junk)

    assert download(server.url("tinyphysics.onnx"), dest, MODEL_SHA256) == dest
    assert server.requests == [("/tinyphysics.onnx", f"bytes={len(junk)}-")]
    assert dest.read_bytes() == model_bytes
    assert not part.exists()


def test_corrupt_shorter_part_fails_once_then_recovers(server, model_bytes, tmp_path):
    """A .part that is shorter but not a prefix is resumed; the sha256 catches it and removes it, so a retry works."""
    server.add("tinyphysics.onnx", model_bytes)
    dest = tmp_path / "tinyphysics.onnx"
    part = dest.with_name(dest.name + ".part")
    part.write_bytes(b"\xff" * 1000)

    with pytest.raises(AGCError, match="sha256"):
        download(server.url("tinyphysics.onnx"), dest, MODEL_SHA256)
    assert not part.exists() and not dest.exists()
    assert download(server.url("tinyphysics.onnx"), dest, MODEL_SHA256) == dest
    assert dest.read_bytes() == model_bytes


def test_missing_file_on_the_server(server, tmp_path):
    with pytest.raises(AGCError, match="cannot download .*nothing.onnx"):
        download(server.url("nothing.onnx"), tmp_path / "nothing.onnx")
    assert not (tmp_path / "nothing.onnx").exists()


def test_offline_resolve_model_says_how_to_fix_it(closed_url, monkeypatch):
    monkeypatch.delenv("AGC_MODEL", raising=False)
    monkeypatch.setenv("AGC_MODEL_URL", closed_url)
    with pytest.raises(AGCError) as info:
        resolve_model()
    message = str(info.value)
    assert "--model" in message and "AGC_MODEL" in message and closed_url in message
    assert not (cache_dir() / "tinyphysics.onnx").exists()


def test_offline_cli_fails_in_one_line(closed_url, tmp_path):
    env = cli_env(AGC_MODEL=None, AGC_MODEL_URL=closed_url, AGC_CACHE=str(tmp_path / "cache"))
    result = subprocess.run(
        [AGC_ZOO, "eval", "pid", "--data", str(DATA_DIR)], env=env, capture_output=True, text=True, timeout=300
    )
    assert result.returncode != 0
    assert "Traceback" not in result.stdout + result.stderr
    lines = result.stderr.splitlines()
    assert len(lines) == 1, result.stderr
    assert "--model" in lines[0] and "AGC_MODEL" in lines[0]


# --- the data set ------------------------------------------------------------------------------------------------------


@pytest.fixture
def archive(server, tmp_path) -> Path:
    """A zip holding three real segments under ``SYNTHETIC_V0/``, served as ``SYNTHETIC_V0.zip``."""
    path = server.root / "SYNTHETIC_V0.zip"
    with zipfile.ZipFile(path, "w", zipfile.ZIP_DEFLATED) as z:
        z.writestr("SYNTHETIC_V0/", "")
        for name in SEGMENT_NAMES:
            z.write(DATA_DIR / name, f"SYNTHETIC_V0/{name}")
    return path


def assert_unpacked(folder: Path) -> None:
    assert folder == cache_dir() / "data" / "SYNTHETIC_V0"
    assert sorted(p.name for p in folder.iterdir()) == list(SEGMENT_NAMES)
    for name in SEGMENT_NAMES:
        assert (folder / name).read_bytes() == (DATA_DIR / name).read_bytes()
    assert not (cache_dir() / "SYNTHETIC_V0.zip").exists()
    assert not (cache_dir() / "SYNTHETIC_V0.zip.part").exists()


def test_download_data_unpacks_into_the_cache(server, archive, monkeypatch):
    monkeypatch.delenv("AGC_DATA", raising=False)
    folder = download_data(server.url(archive.name))
    assert_unpacked(folder)
    assert [p.name for p in (cache_dir() / "data").iterdir()] == ["SYNTHETIC_V0"]  # no staging folder left

    assert resolve_segments() == [folder / name for name in SEGMENT_NAMES]
    assert resolve_segments(None, 2) == [folder / name for name in SEGMENT_NAMES[:2]]
    assert download_data(server.url(archive.name)) == folder
    assert len(server.requests) == 1  # cached: no second download


def test_download_data_uses_agc_data_url(server, archive, monkeypatch):
    monkeypatch.setenv("AGC_DATA_URL", server.url(archive.name))
    assert_unpacked(download_data())
    assert server.requests == [("/SYNTHETIC_V0.zip", None)]


def test_download_data_force_replaces_the_folder(server, archive):
    folder = download_data(server.url(archive.name))
    (folder / "stale.csv").write_text("left over")
    assert download_data(server.url(archive.name), force=True) == folder
    assert_unpacked(folder)
    assert len(server.requests) == 2


def test_download_data_after_an_interrupted_run(server, archive):
    data = cache_dir() / "data"
    staging = data / ".SYNTHETIC_V0-ab12cd34"
    staging.mkdir(parents=True)
    (staging / "00000.csv").write_text("half written")
    prefix = archive.read_bytes()[: archive.stat().st_size // 2]
    (cache_dir() / "SYNTHETIC_V0.zip.part").write_bytes(prefix)

    assert_unpacked(download_data(server.url(archive.name)))
    assert server.requests == [("/SYNTHETIC_V0.zip", f"bytes={len(prefix)}-")]


def test_download_data_rejects_a_file_that_is_not_a_zip(server):
    server.add("SYNTHETIC_V0.zip", b"<html>not found</html>\n" * 100)
    with pytest.raises(AGCError, match="not a zip"):
        download_data(server.url("SYNTHETIC_V0.zip"))
    assert not (cache_dir() / "data" / "SYNTHETIC_V0").exists()
    assert not (cache_dir() / "SYNTHETIC_V0.zip").exists()
    assert not (cache_dir() / "SYNTHETIC_V0.zip.part").exists()
    assert list((cache_dir() / "data").glob(".SYNTHETIC_V0-*")) == []


def test_download_data_rejects_a_corrupt_zip(server, archive):
    """A zip whose first member's deflate stream is damaged (as a bad resume would leave it, with no sha256 to check)."""
    data = bytearray(archive.read_bytes())
    with zipfile.ZipFile(archive) as z:
        member = next(m for m in z.infolist() if m.filename.endswith(".csv"))
    assert member.compress_type == zipfile.ZIP_DEFLATED
    name_length, extra_length = struct.unpack("<HH", data[member.header_offset + 26 : member.header_offset + 30])
    data[member.header_offset + 30 + name_length + extra_length] = 0x07  # a final block of the reserved type 3
    archive.write_bytes(bytes(data))

    with pytest.raises(AGCError):
        download_data(server.url(archive.name))
    assert not (cache_dir() / "data" / "SYNTHETIC_V0").exists()
    assert list((cache_dir() / "data").glob(".SYNTHETIC_V0-*")) == []


def test_download_data_rejects_a_zip_without_segments(server):
    with zipfile.ZipFile(server.root / "SYNTHETIC_V0.zip", "w") as z:
        z.writestr("SYNTHETIC_V0/README.txt", "no segments here")
    with pytest.raises(AGCError, match="no .csv"):
        download_data(server.url("SYNTHETIC_V0.zip"))
    assert not (cache_dir() / "data" / "SYNTHETIC_V0").exists()
    assert list((cache_dir() / "data").glob(".SYNTHETIC_V0-*")) == []


def test_data_download_cli(server, archive, tmp_path):
    env = cli_env(AGC_CACHE=str(tmp_path / "cache"), COLUMNS="300")
    command = [AGC_ZOO, "data", "download", "--url", server.url(archive.name)]

    first = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert first.returncode == 0, first.stderr
    assert "downloaded: 3 segments" in first.stdout
    folder = tmp_path / "cache" / "data" / "SYNTHETIC_V0"
    assert sorted(p.name for p in folder.iterdir()) == list(SEGMENT_NAMES)

    again = subprocess.run(command, env=env, capture_output=True, text=True, timeout=300)
    assert again.returncode == 0, again.stderr
    assert "already cached: 3 segments" in again.stdout
    assert len(server.requests) == 1


def test_no_data_falls_back_to_synthetic_segments(monkeypatch, capsys):
    monkeypatch.delenv("AGC_DATA", raising=False)
    assert not assets.data_folder().exists()
    segments = resolve_segments(None, 3)
    assert len(segments) == 3 and all(isinstance(s, Segment) for s in segments)
    assert len({s.name for s in segments}) == 3
    captured = capsys.readouterr()
    assert captured.out == ""
    assert len(captured.err.splitlines()) == 1
    assert "synthetic" in captured.err and "agc-zoo data download" in captured.err
