"""``agc-zoo plot``: learning curves of training runs and trajectories of controllers, as PNG."""

from pathlib import Path
from typing import Annotated

import typer

from agc_zoo.compare import label_of
from agc_zoo.evaluate import DataOption, ModelOption
from agc_zoo.output import check_writable, console
from sb3_agc import ENV_ID
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment, as_segment
from sb3_agc.zoo.evaluation import make_factory
from sb3_agc.zoo.plots import learning_curves, parse_levels, trajectories

app = typer.Typer(help="Figures as PNG.", no_args_is_help=True)


@app.command("curves")
def curves_command(
    runs: Annotated[list[Path], typer.Argument(help="Run folders (logs/<algo>/TinyPhysics-v0_<id>).")],
    out: Annotated[Path, typer.Option(help="PNG to write.")] = Path("curves.png"),
    level: Annotated[
        list[str] | None, typer.Option(help="A reference cost drawn as a line, as LABEL=COST (repeatable).")
    ] = None,
) -> None:
    """Evaluation cost against env steps and model rows, all runs on one figure."""
    check_writable(out)
    levels = parse_levels(level or [])
    labels = {label_of(str(run / "x.zip")) + (f" ({run.name})" if run.name.startswith(ENV_ID) else ""): run for run in runs}
    console.print(f"wrote {learning_curves(labels, out, levels)}")


@app.command("trajectories")
def trajectories_command(
    entries: Annotated[list[str], typer.Argument(help="Controllers, search presets and trained .zip models.")],
    segment: Annotated[str | None, typer.Option(help="Segment file name (default: the first).")] = None,
    data: DataOption = None,
    model: ModelOption = None,
    out: Annotated[Path, typer.Option(help="PNG to write.")] = Path("trajectories.png"),
) -> None:
    """Target, actual and action on one segment, one panel per entry."""
    check_writable(out)
    factories = {label_of(e): make_factory(e) for e in entries}
    physics = PhysicsModel(resolve_model(model))
    sources = resolve_segments(data)
    names = [s.name if isinstance(s, Segment) else Path(s).name for s in sources]
    if segment is not None and segment not in names:
        raise AGCError(f"segment {segment!r} is not in the data")
    source = sources[names.index(segment) if segment else 0]
    chosen = as_segment(source)
    console.print(f"wrote {trajectories(physics, chosen, factories, out)}")
