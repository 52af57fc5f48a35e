"""``agc-zoo eval``: the official costs of a controller on a folder of segments."""

import contextlib
import dataclasses
import os
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from agc_zoo.output import check_writable, console, progress_bar, write_json
from sb3_agc.actors import import_ray
from sb3_agc.controllers import BUILTIN
from sb3_agc.errors import AGCError
from sb3_agc.files import exclusive
from sb3_agc.search import PRESETS, SearchConfig
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTEXT_LENGTH, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.distributed import evaluate_on_ray
from sb3_agc.zoo.evaluation import make_factory, search_config
from sb3_agc.zoo.results import COSTS, ResultsLog, data_identity, machine, rows_per_step
from sb3_agc.zoo.training import parse_params

DataOption = Annotated[
    Path | None, typer.Option("--data", help="Folder of segment CSVs (default: AGC_DATA, the cache, or synthetic).")
]
ModelOption = Annotated[
    Path | None, typer.Option("--model", help="tinyphysics.onnx (default: AGC_MODEL, the cache, or a download).")
]
NumSegsOption = Annotated[int | None, typer.Option("--num-segs", min=1, help="Use the first N segments.")]
BatchSizeOption = Annotated[int, typer.Option(min=1, help="Segments simulated at once.")]
EntriesArgument = Annotated[
    list[str], typer.Argument(help="Controllers, search presets, trained .zip models, and agc-zoo eval --json files (reused).")
]


CONTROLLER_HELP = f"{', '.join(BUILTIN)}, a challenge controller .py, a search ({', '.join(PRESETS)}), or a trained .zip."


def eval_command(
    controller: Annotated[str, typer.Argument(help=CONTROLLER_HELP)],
    data: DataOption = None,
    model: ModelOption = None,
    num_segs: NumSegsOption = None,
    json_out: Annotated[Path | None, typer.Option("--json", help="Write per-segment costs and stats to this file.")] = None,
    batch_size: BatchSizeOption = 256,
    depth: Annotated[int | None, typer.Option(help="Search: tree depth.")] = None,
    sims: Annotated[int | None, typer.Option(help="Search: simulations per control step.")] = None,
    sigma: Annotated[float | None, typer.Option(help="Search: std of the Gaussian action proposals.")] = None,
    horizon: Annotated[int | None, typer.Option(help="Search: rollout steps after the tree.")] = None,
    setting: Annotated[list[str] | None, typer.Option("--set", help="Search: any setting, as key=value.")] = None,
    search: Annotated[bool, typer.Option("--search", help="With a .zip: plan around the trained policy.")] = False,
    algo: Annotated[str | None, typer.Option(help="With a .zip: its algorithm, if the path does not say.")] = None,
    jsonl: Annotated[
        Path | None, typer.Option("--jsonl", help="Append each finished batch's per-segment costs to this JSON-lines file.")
    ] = None,
    resume: Annotated[bool, typer.Option(help="With --jsonl: skip the segments the file already holds.")] = False,
    ray: Annotated[bool, typer.Option("--ray", help="Shard the segments over Ray actors (the [ray] extra).")] = False,
    ray_address: Annotated[
        str | None, typer.Option("--ray-address", help="With --ray: the cluster (default: RAY_ADDRESS, else a local one).")
    ] = None,
    ray_actors: Annotated[
        int | None, typer.Option("--ray-actors", min=1, help="With --ray: how many actors (default: one per cluster CPU).")
    ] = None,
) -> None:
    """Evaluate a controller or a search planner with the exact, batched simulator (all segments in lockstep)."""
    for path in (json_out, jsonl):
        if path is not None:
            check_writable(path)
    if resume and jsonl is None:
        raise AGCError("--resume needs --jsonl, the file of the evaluation to continue")
    if (ray_address is not None or ray_actors is not None) and not ray:
        raise AGCError("--ray-address and --ray-actors go with --ray")
    if ray:
        import_ray()  # before any work: without the extra, one line naming it
    settings = parse_params(setting or [], sep="=", what="search setting")
    named = {"depth": depth, "simulations": sims, "sigma": sigma, "horizon": horizon}
    settings.update({k: v for k, v in named.items() if v is not None})
    factory = make_factory(controller, settings, algo, search)
    config = search_config(controller, settings, search)
    physics = PhysicsModel(resolve_model(model))
    segments = resolve_segments(data, num_segs)
    outputs = [p.resolve() for p in (json_out, jsonl) if p is not None]
    with contextlib.ExitStack() as locks:  # two evaluations never write one file at once: the second is refused
        for path in dict.fromkeys(outputs):
            locks.enter_context(exclusive(path))
        header = {"controller": controller, "search": dataclasses.asdict(config) if config else None, "settings": settings}
        defaults = {"search": dataclasses.asdict(SearchConfig())}  # a file from before a setting existed, at its default
        log = ResultsLog(jsonl, header, resume, defaults) if jsonl is not None else None
        done = log.done if log is not None else {}
        todo = [s for s in segments if s.name not in done]
        if done:
            console.print(f"resuming {jsonl}: {len(segments) - len(todo)} of {len(segments)} segments already done")

        start = time.perf_counter()
        with progress_bar() as progress:
            task = progress.add_task(f"eval {controller}", total=len(todo) * (COST_END_IDX - CONTEXT_LENGTH))
            if ray:

                def on_shard(results: list[dict]) -> None:
                    if log is not None:
                        log.append(results)
                    progress.advance(task, len(results) * (COST_END_IDX - CONTEXT_LENGTH))

                shape = {"batch_size": batch_size, "actors": ray_actors, "address": ray_address, "on_batch": on_shard}
                new, counts = evaluate_on_ray(physics.path, todo, controller, settings, algo, search, config, **shape)
            else:
                on_batch = (lambda results, sim: log.append(results)) if log is not None else None
                new = evaluate(physics, todo, factory, batch_size, on_batch, on_step=lambda rows: progress.advance(task, rows))
                counts = physics.stats()
        wall = time.perf_counter() - start
        finished = {**done, **{r["name"]: r for r in new}}
        results = [finished[s.name] for s in segments]

        mean = {k: float(np.mean([r[k] for r in results])) for k in COSTS}
        per_step, counted = rows_per_step(results)  # this run's segments and those of a resumed file that kept theirs
        stats = {"wall_s": wall, **counts, "rows_per_step": per_step, "rows_segments": counted}
        stats["resumed_segments"] = len(segments) - len(todo)
        cluster = (ray_address or os.environ.get("RAY_ADDRESS")) if ray else None
        stats["machine"] = f"Ray cluster at {cluster}" if cluster else machine()
        budget = "-" if per_step is None else f"{per_step:.0f}"
        table = Table(title=f"{controller} on {len(results)} segments")
        for column in ("controller", "segments", "lataccel_cost", "jerk_cost", "total_cost", "rows/step", "wall s"):
            table.add_column(column, justify="left" if column == "controller" else "right")
        table.add_row(controller, str(len(results)), *(f"{mean[k]:.3f}" for k in COSTS), budget, f"{wall:.2f}")
        console.print(table)
        if json_out is not None:
            payload = {
                "controller": controller,
                "data": data_identity(segments),
                "segments": results,
                "mean": mean,
                "stats": stats,
            }
            if config is not None:
                payload["search"] = dataclasses.asdict(config)
            write_json(json_out, payload)
            console.print(f"wrote {json_out}")
