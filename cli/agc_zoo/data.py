"""``agc-zoo data``: fetch the official data set into the cache."""

from typing import Annotated

import typer

from agc_zoo.output import console
from sb3_agc.sim.assets import DATA_URL, data_folder, download_data
from sb3_agc.sim.segments import list_segments

app = typer.Typer(help="Manage the segment data set.", no_args_is_help=True)


@app.command("download")
def download_command(
    url: Annotated[str | None, typer.Option(help=f"Archive URL (default: AGC_DATA_URL or {DATA_URL}).")] = None,
    force: Annotated[bool, typer.Option(help="Download again even if the data set is cached.")] = False,
) -> None:
    """Download and unpack the challenge's SYNTHETIC_V0 segments (about 0.6 GB); safe to rerun after an interruption."""
    cached = data_folder().is_dir()
    folder = download_data(url, force=force)
    verb = "already cached" if cached and not force else "downloaded"
    console.print(f"{verb}: {len(list_segments(folder))} segments in {folder}")
