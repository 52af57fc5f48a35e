"""``agc-zoo compare``: several controllers and trained models on the same segments, in one table."""

import csv
import json
import time
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from agc_zoo.evaluate import COSTS, BatchSizeOption, DataOption, EntriesArgument, ModelOption, NumSegsOption
from agc_zoo.output import check_writable, console, progress_bar
from sb3_agc import ENV_ID
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTEXT_LENGTH, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import algo_from_path, make_factory, training_record
from sb3_agc.zoo.results import data_identity, rows_per_step

HEADER = [
    "controller",
    *(f"{c} {s}" for c in COSTS for s in ("mean", "std")),
    "train env steps",
    "train model rows",
    "train wall s",
    "eval rows/step",
    "eval s",
]


def label_of(entry: str) -> str:
    """A trained model is named by its algorithm (from its path), plus its folder when that names a variant
    (``models/AlphaGoControl/ablation-no-sampling/…`` is "AlphaGoControl (ablation-no-sampling)"); anything else by
    itself."""
    if not entry.endswith(".zip"):
        return entry
    algo = algo_from_path(Path(entry))
    if algo is None:
        return entry
    folder = Path(entry).parent.name
    return algo if folder.lower() == algo.lower() or folder.startswith(ENV_ID) else f"{algo} ({folder})"


def saved_results(path: str, segments: list, identity: dict[str, str]) -> tuple[str, list[dict], float | str]:
    """An ``agc-zoo eval --json`` file's label, its results on ``segments`` (in their order) and its wall time ("" when
    part of it was resumed from an earlier run, whose time the file does not keep); refused unless it holds every one
    of the segments, evaluated on the same content (``identity``, by name)."""
    try:
        payload = json.loads(Path(path).read_text())
        controller, by_name = payload["controller"], {r["name"]: r for r in payload["segments"]}
    except (OSError, ValueError, KeyError, TypeError):
        raise AGCError(f"{path}: not a results file written by agc-zoo eval --json") from None
    missing = [s.name for s in segments if s.name not in by_name]
    if missing:
        raise AGCError(f"{path}: has no results for {len(missing)} of the segments, {missing[0]} first")
    recorded = payload.get("data")
    if not isinstance(recorded, dict):
        raise AGCError(f"{path}: does not record the content of its segments (an older agc-zoo eval); evaluate it again")
    changed = [name for name, digest in identity.items() if recorded.get(name) != digest]
    if changed:
        raise AGCError(f"{path}: evaluated on other data: {len(changed)} of the segments differ, {changed[0]} first")
    stats = payload.get("stats", {})
    wall = stats.get("wall_s", "") if not stats.get("resumed_segments") else ""
    return label_of(controller), [by_name[s.name] for s in segments], wall


def compare_command(
    entries: EntriesArgument,
    data: DataOption = None,
    model: ModelOption = None,
    num_segs: NumSegsOption = None,
    out: Annotated[Path, typer.Option(help="Writes OUT.md and OUT.csv.")] = Path("zoo_results/compare"),
    batch_size: BatchSizeOption = 256,
) -> None:
    """Evaluate every entry on the same segments and write one markdown and CSV table."""
    md, table_csv = out.with_suffix(".md"), out.with_suffix(".csv")
    for path in (md, table_csv):
        check_writable(path)
    segments = resolve_segments(data, num_segs)
    # Bad entries fail before any simulation.
    json_entries = [e for e in entries if e.endswith(".json")]
    identity = data_identity(segments) if json_entries else {}
    saved = {e: saved_results(e, segments, identity) for e in json_entries}
    factories = [None if e in saved else make_factory(e) for e in entries]
    physics = PhysicsModel(resolve_model(model))

    rows = []
    with progress_bar() as progress:
        for entry, factory in zip(entries, factories, strict=True):
            if entry in saved:
                label, results, wall = saved[entry]
                budget = ["", "", ""]
            else:
                task = progress.add_task(entry, total=len(segments) * (COST_END_IDX - CONTEXT_LENGTH))
                start = time.perf_counter()
                results = evaluate(physics, segments, factory, batch_size, on_step=lambda n, t=task: progress.advance(t, n))
                wall = time.perf_counter() - start
                record = training_record(Path(entry)) if entry.endswith(".zip") else {}
                label = label_of(entry)
                budget = [
                    next((record[k] for k in ("total_timesteps", "interrupted_at", "n_timesteps") if k in record), ""),
                    record.get("model_rows", ""),
                    record.get("wall_s", ""),
                ]
            stats = [f(np.array([r[c] for r in results])) for c in COSTS for f in (np.mean, np.std)]
            per_step = rows_per_step(results)[0]  # none for a saved file whose lines predate the segments' rows
            rows.append([label, *stats, *budget, "" if per_step is None else per_step, wall])

    table = Table(title=f"{len(segments)} segments")
    for column in HEADER:
        table.add_column(column, justify="left" if column == "controller" else "right")
    formatted = [
        [cell if isinstance(cell, str) else f"{cell:.3f}" if isinstance(cell, float) else str(cell) for cell in row]
        for row in rows
    ]
    for row in formatted:
        table.add_row(*row)
    console.print(table)

    out.parent.mkdir(parents=True, exist_ok=True)
    with open(table_csv, "w", newline="") as f:
        csv.writer(f).writerows([HEADER, *rows])
    lines = ["| " + " | ".join(HEADER) + " |", "|" + "---|" * len(HEADER)]
    lines += ["| " + " | ".join(row) + " |" for row in formatted]
    md.write_text("\n".join(lines) + "\n")
    console.print(f"wrote {md} and {table_csv}")
