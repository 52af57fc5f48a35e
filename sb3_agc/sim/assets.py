"""Finding the simulator model and the segments: options, environment, the user cache, then a download.

Model: ``--model PATH``, ``AGC_MODEL``, ``<cache>/tinyphysics.onnx``, then a download from the official challenge
repository checked against a pinned sha256. Data: ``--data DIR`` or ``AGC_DATA``, the cached official data set
(``agc-zoo data download``), then the built-in synthetic segments. The cache is ``AGC_CACHE`` or ``~/.cache/sb3_agc``.
Downloads write to a ``.part`` file, resume it where the server allows, and move it into place only when complete.
"""

import hashlib
import os
import shutil
import sys
import tempfile
import urllib.error
import urllib.request
import zipfile
import zlib
from pathlib import Path

from rich.progress import BarColumn, DownloadColumn, Progress, TextColumn, TransferSpeedColumn

from sb3_agc.errors import AGCError
from sb3_agc.sim.segments import Segment, list_segments
from sb3_agc.sim.synthetic import synthetic_segments

OFFICIAL_COMMIT = "be8edfa849acdccfa2cb0092151ab28590d63c03"
MODEL_URL = f"https://raw.githubusercontent.com/commaai/controls_challenge/{OFFICIAL_COMMIT}/models/tinyphysics.onnx"
MODEL_SHA256 = "5beca7f07a3e9b183b4aa0402c780ddbc985416fe50ca788017b09705b4d0705"
DATA_URL = "https://huggingface.co/datasets/commaai/commaSteeringControl/resolve/main/data/SYNTHETIC_V0.zip"
DATA_NAME = "SYNTHETIC_V0"
SYNTHETIC_COUNT = 100


def cache_dir() -> Path:
    return Path(os.environ.get("AGC_CACHE") or Path.home() / ".cache" / "sb3_agc").expanduser()


def download(url: str, dest: Path, sha256: str | None = None, timeout: float = 30.0) -> Path:
    """Fetch ``url`` into ``dest`` atomically, with a progress bar, resuming an earlier ``.part`` where possible."""
    dest.parent.mkdir(parents=True, exist_ok=True)
    part = dest.with_name(dest.name + ".part")
    have = part.stat().st_size if part.exists() else 0
    request = urllib.request.Request(url, headers={"Range": f"bytes={have}-"} if have else {})
    digest = hashlib.sha256()
    try:
        with urllib.request.urlopen(request, timeout=timeout) as response:
            resumed = have > 0 and response.status == 206
            if resumed:
                with open(part, "rb") as f:
                    for block in iter(lambda: f.read(1 << 20), b""):
                        digest.update(block)
            else:
                have = 0
            length = response.headers.get("Content-Length")
            total = have + int(length) if length else None
            columns = (TextColumn("{task.description}"), BarColumn(), DownloadColumn(), TransferSpeedColumn())
            with open(part, "ab" if resumed else "wb") as f, Progress(*columns, transient=True) as progress:
                task = progress.add_task(f"downloading {dest.name}", total=total, completed=have)
                for block in iter(lambda: response.read(1 << 20), b""):
                    f.write(block)
                    digest.update(block)
                    progress.advance(task, len(block))
    except urllib.error.HTTPError as e:
        if e.code == 416:  # the .part is already whole, or not a prefix of this file: start over
            part.unlink(missing_ok=True)
            return download(url, dest, sha256, timeout) if have else _fail(url, e)
        _fail(url, e)
    except (urllib.error.URLError, OSError) as e:
        _fail(url, e)
    if sha256 is not None and digest.hexdigest() != sha256:
        part.unlink()
        raise AGCError(f"{url}: downloaded file has sha256 {digest.hexdigest()}, expected {sha256}")
    os.replace(part, dest)
    return dest


def _fail(url: str, error: Exception):
    reason = getattr(error, "reason", None) or error
    raise AGCError(f"cannot download {url} ({reason})") from None


def resolve_model(path: str | Path | None = None) -> Path:
    """The model file to use, downloading it into the cache when no other is given; a given file must exist."""
    given = path if path is not None else os.environ.get("AGC_MODEL") or None
    if given is not None:
        if not Path(given).is_file():
            where = "--model" if path is not None else "AGC_MODEL"
            raise AGCError(f"{given}: no such model file ({where})")
        return Path(given)
    cached = cache_dir() / "tinyphysics.onnx"
    if cached.is_file():
        return cached
    url = os.environ.get("AGC_MODEL_URL", MODEL_URL)
    try:
        return download(url, cached, MODEL_SHA256)
    except AGCError as e:
        raise AGCError(f"no TinyPhysics model: pass --model FILE or set AGC_MODEL ({e})") from None


def data_folder() -> Path:
    return cache_dir() / "data" / DATA_NAME


def download_data(url: str | None = None, force: bool = False) -> Path:
    """Fetch and unpack the official data set into the cache; an interrupted run is safe to repeat."""
    folder = data_folder()
    if folder.is_dir() and not force:
        return folder
    archive = download(url or os.environ.get("AGC_DATA_URL", DATA_URL), cache_dir() / f"{DATA_NAME}.zip")
    folder.parent.mkdir(parents=True, exist_ok=True)
    for stale in folder.parent.glob(f".{DATA_NAME}-*"):  # left by an interrupted unpack
        shutil.rmtree(stale, ignore_errors=True)
    staging = Path(tempfile.mkdtemp(prefix=f".{DATA_NAME}-", dir=folder.parent))
    try:
        with zipfile.ZipFile(archive) as z:
            members = [m for m in z.infolist() if m.filename.endswith(".csv") and not m.is_dir()]
            if not members:
                raise AGCError(f"{archive}: the archive holds no .csv segments")
            for m in members:  # flattened to base names: nothing can land outside the staging folder
                with z.open(m) as src, open(staging / Path(m.filename).name, "wb") as dst:
                    shutil.copyfileobj(src, dst)
    except (zipfile.BadZipFile, zlib.error, EOFError):
        shutil.rmtree(staging)
        archive.unlink()
        raise AGCError(f"{archive}: not a zip archive; run the download again") from None
    except BaseException:
        shutil.rmtree(staging)
        raise
    if folder.exists():
        shutil.rmtree(folder)
    os.replace(staging, folder)
    archive.unlink()
    return folder


def resolve_segments(data: str | Path | None = None, count: int | None = None) -> list[Path | Segment]:
    """The segments to run: a folder's CSVs (sorted), or the built-in synthetic set, announced on stderr."""
    folder = data if data is not None else os.environ.get("AGC_DATA") or None
    if folder is None and data_folder().is_dir():
        folder = data_folder()
    if folder is not None:
        files = list_segments(folder)
        return files[:count] if count else files
    count = count or SYNTHETIC_COUNT
    print(
        f"no data set given or cached: using {count} built-in synthetic segments ('agc-zoo data download' gets the real ones)",
        file=sys.stderr,
    )
    return synthetic_segments(count)
