"""``agc-zoo eval``: the official costs of a controller on a folder of segments."""

import dataclasses
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from agc_zoo.output import check_writable, console, progress_bar, write_json
from sb3_agc.controllers import BUILTIN
from sb3_agc.search import PRESETS
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTEXT_LENGTH, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import make_factory, search_config
from sb3_agc.zoo.training import parse_params

COSTS = ("lataccel_cost", "jerk_cost", "total_cost")

DataOption = Annotated[
    Path | None, typer.Option("--data", help="Folder of segment CSVs (default: AGC_DATA, the cache, or synthetic).")
]
ModelOption = Annotated[
    Path | None, typer.Option("--model", help="tinyphysics.onnx (default: AGC_MODEL, the cache, or a download).")
]


CONTROLLER_HELP = f"{', '.join(BUILTIN)}, a challenge controller .py, a search ({', '.join(PRESETS)}), or a trained .zip."


def eval_command(
    controller: Annotated[str, typer.Argument(help=CONTROLLER_HELP)],
    data: DataOption = None,
    model: ModelOption = None,
    num_segs: Annotated[int | None, typer.Option("--num-segs", min=1, help="Evaluate the first N segments.")] = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write per-segment costs and stats to this file.")] = None,
    batch_size: Annotated[int, typer.Option(min=1, help="Segments simulated at once.")] = 256,
    depth: Annotated[int | None, typer.Option(help="Search: tree depth.")] = None,
    sims: Annotated[int | None, typer.Option(help="Search: simulations per control step.")] = None,
    sigma: Annotated[float | None, typer.Option(help="Search: std of the Gaussian action proposals.")] = None,
    horizon: Annotated[int | None, typer.Option(help="Search: rollout steps after the tree.")] = None,
    setting: Annotated[list[str] | None, typer.Option("--set", help="Search: any setting, as key=value.")] = None,
    search: Annotated[bool, typer.Option("--search", help="With a .zip: plan around the trained policy.")] = False,
    algo: Annotated[str | None, typer.Option(help="With a .zip: its algorithm, if the path does not say.")] = None,
) -> None:
    """Evaluate a controller or a search planner with the exact, batched simulator (all segments in lockstep)."""
    if json_out is not None:
        check_writable(json_out)
    settings = parse_params(setting or [], sep="=", what="search setting")
    named = {"depth": depth, "simulations": sims, "sigma": sigma, "horizon": horizon}
    settings.update({k: v for k, v in named.items() if v is not None})
    factory = make_factory(controller, settings, algo, search)
    physics = PhysicsModel(resolve_model(model))
    segments = resolve_segments(data, num_segs)

    start = time.perf_counter()
    with progress_bar() as progress:
        task = progress.add_task(f"eval {controller}", total=len(segments) * (COST_END_IDX - CONTEXT_LENGTH))
        results = evaluate(physics, segments, factory, batch_size, on_step=lambda rows: progress.advance(task, rows))
    wall = time.perf_counter() - start

    mean = {k: float(np.mean([r[k] for r in results])) for k in COSTS}
    stats = {"wall_s": wall, **physics.stats()}
    table = Table(title=f"{controller} on {len(results)} segments")
    for column in ("controller", "segments", "lataccel_cost", "jerk_cost", "total_cost", "wall s"):
        table.add_column(column, justify="left" if column == "controller" else "right")
    table.add_row(controller, str(len(results)), *(f"{mean[k]:.3f}" for k in COSTS), f"{wall:.2f}")
    console.print(table)
    if json_out is not None:
        payload = {"controller": controller, "segments": results, "mean": mean, "stats": stats}
        config = search_config(controller, settings, search)
        if config is not None:
            payload["search"] = dataclasses.asdict(config)
        write_json(json_out, payload)
        console.print(f"wrote {json_out}")
