"""Console output and result files shared by the commands."""

import json
import os
from pathlib import Path

from rich.console import Console
from rich.progress import BarColumn, MofNCompleteColumn, Progress, TextColumn, TimeElapsedColumn, TimeRemainingColumn

from sb3_agc.errors import AGCError
from sb3_agc.files import atomic_write

console = Console()
err_console = Console(stderr=True)


def progress_bar() -> Progress:
    columns = (
        TextColumn("{task.description}"),
        BarColumn(),
        MofNCompleteColumn(),
        TimeElapsedColumn(),
        TimeRemainingColumn(),
    )
    return Progress(*columns, console=err_console, transient=True)


def check_folder(path: Path) -> None:
    """Fail before any work if ``path`` cannot be (or be created as) a folder to write into."""
    if path.exists() and not path.is_dir():
        raise AGCError(f"{path}: is a file, not a folder to write into")
    existing = next(p for p in (path, *path.parents) if p.exists())
    if not existing.is_dir():
        raise AGCError(f"{path}: cannot be created, {existing} is a file")
    if not os.access(existing, os.W_OK | os.X_OK):
        raise AGCError(f"{path}: cannot be written, {existing} is not writable")


def check_writable(path: Path) -> None:
    """Fail before any work if ``path`` cannot be written as a file."""
    if path.is_dir():
        raise AGCError(f"{path}: is a folder, not a file to write")
    check_folder(path.parent)


def write_json(path: Path, payload: dict) -> None:
    """Write ``payload`` atomically: a reader sees the old file or the whole new one."""

    def write(tmp: str) -> None:
        with open(tmp, "w") as f:
            json.dump(payload, f, indent=1)
            f.write("\n")

    atomic_write(path, write)
