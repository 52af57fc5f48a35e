"""``agc-zoo compare``: several controllers and trained models on the same segments, in one table."""

import csv
import dataclasses
import json
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table

from agc_zoo.evaluate import COSTS, BatchSizeOption, DataOption, EntriesArgument, ModelOption, NumSegsOption
from agc_zoo.output import check_writable, console, progress_bar
from sb3_agc import ENV_ID
from sb3_agc.errors import AGCError
from sb3_agc.search import SearchConfig, preset
from sb3_agc.search.config import PRESETS
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTEXT_LENGTH, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import algo_from_path, make_factory, training_record
from sb3_agc.zoo.report import BUDGET, cell
from sb3_agc.zoo.results import data_identity, is_result, machine, rows_per_step

HEADER = ["controller", *(f"{c} {s}" for c in COSTS for s in ("mean", "std")), *BUDGET]
MachineOption = Annotated[
    str | None,
    typer.Option(
        "--machine",
        help="The machine to name for a trained model's record or an eval --json file that names none (one written "
        "before agc-zoo recorded it); without it, such a cell reads 'not recorded'.",
    ),
]


@dataclass
class Saved:
    """An ``agc-zoo eval --json`` file's label, results, wall time ("" when part of it was resumed from an earlier run,
    whose time the file does not keep) and machine (None for a file written before agc-zoo recorded it)."""

    label: str
    results: list[dict]
    wall: float | str
    machine: str | None


@dataclass
class Row:
    """One entry's label, its results on the compared segments and its ``BUDGET`` cells."""

    label: str
    results: list[dict]
    budget: list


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


def saved_label(controller: str, search: dict | None) -> str:
    """A saved file's label: its controller, with the search settings it ran that differ from that preset's now, so
    that a run with ``--set`` reads as one and a preset changed since is not mistaken for it. A setting the record
    lacks (added after it was written) ran at its default, the value every new setting is added at."""
    if controller not in PRESETS or not isinstance(search, dict):
        return label_of(controller)
    ran = {**dataclasses.asdict(SearchConfig()), **search}
    changed = [f"{k}={ran[k]}" for k, v in dataclasses.asdict(preset(controller)).items() if ran[k] != v]
    return f"{controller} ({', '.join(changed)})" if changed else controller


def saved_results(path: str, segments: list, identity: dict[str, str]) -> Saved:
    """An ``agc-zoo eval --json`` file's results on ``segments`` (in their order); refused unless it holds every one of
    the segments, evaluated on the same content (``identity``, by name)."""
    try:
        payload = json.loads(Path(path).read_text())
        controller, by_name = payload["controller"], {r["name"]: r for r in payload["segments"]}
        if not isinstance(controller, str) or not all(map(is_result, payload["segments"])):
            raise ValueError(path)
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
    label = saved_label(controller, payload.get("search"))
    return Saved(label, [by_name[s.name] for s in segments], wall, stats.get("machine"))


def prepare(entries: list[str], segments: list) -> list[Saved | Callable]:
    """Each entry's saved results (an eval --json file's, checked against ``segments``) or its controller factory:
    bad entries fail here, before any simulation."""
    identity = data_identity(segments) if any(e.endswith(".json") for e in entries) else {}
    return [saved_results(e, segments, identity) if e.endswith(".json") else make_factory(e) for e in entries]


def entry_label(entry: str, ready: Saved | Callable) -> str:
    """The table's label of an entry: a saved file's controller, or :func:`label_of` the entry."""
    return ready.label if isinstance(ready, Saved) else label_of(entry)


def training_budget(entry: str, unrecorded: str) -> list:
    """A trained model's env steps, model rows, wall seconds and machine, from its run's ``args.yml``; blanks for
    anything that does not train."""
    if not entry.endswith(".zip"):
        return ["", "", "", ""]
    record = training_record(Path(entry))
    steps = next((record[k] for k in ("total_timesteps", "interrupted_at", "n_timesteps") if k in record), "")
    return [steps, record.get("model_rows", ""), record.get("wall_s", ""), record.get("machine", unrecorded)]


def evaluate_entries(
    entries: list[str],
    prepared: list[Saved | Callable],
    segments: list,
    physics: PhysicsModel,
    batch_size: int,
    unrecorded: str | None,
    keep: Callable[[str], Callable | None] = lambda label: None,
) -> list[Row]:
    """Every entry's row: saved results as they are, anything else simulated here on ``segments``.

    :param prepared: what :func:`prepare` gave for ``entries``
    :param unrecorded: the machine named for a record that names none (None: "not recorded")
    :param keep: an entry's label -> the ``on_batch`` callback its simulation runs, if any
    """
    unrecorded = unrecorded or "not recorded"
    here = machine()
    rows = []
    with progress_bar() as progress:
        for entry, ready in zip(entries, prepared, strict=True):
            label = entry_label(entry, ready)
            if isinstance(ready, Saved):
                results, wall, where = ready.results, ready.wall, ready.machine or unrecorded
            else:
                task = progress.add_task(label, total=len(segments) * (COST_END_IDX - CONTEXT_LENGTH))
                start = time.perf_counter()
                on_step = lambda n, t=task: progress.advance(t, n)  # noqa: E731
                results = evaluate(physics, segments, ready, batch_size, keep(label), on_step)
                wall, where = time.perf_counter() - start, here
            per_step = rows_per_step(results)[0]  # none for a saved file whose lines predate the segments' rows
            budget = [*training_budget(entry, unrecorded), "" if per_step is None else per_step, wall, where]
            rows.append(Row(label, results, budget))
    return rows


def compare_command(
    entries: EntriesArgument,
    data: DataOption = None,
    model: ModelOption = None,
    num_segs: NumSegsOption = None,
    out: Annotated[Path, typer.Option(help="Writes OUT.md and OUT.csv.")] = Path("zoo_results/compare"),
    batch_size: BatchSizeOption = 256,
    unrecorded: MachineOption = None,
) -> None:
    """Evaluate every entry on the same segments and write one markdown and CSV table."""
    md, table_csv = out.with_suffix(".md"), out.with_suffix(".csv")
    for path in (md, table_csv):
        check_writable(path)
    segments = resolve_segments(data, num_segs)
    prepared = prepare(entries, segments)
    physics = PhysicsModel(resolve_model(model))
    rows = []
    for row in evaluate_entries(entries, prepared, segments, physics, batch_size, unrecorded):
        stats = [f(np.array([r[c] for r in row.results])) for c in COSTS for f in (np.mean, np.std)]
        rows.append([row.label, *stats, *row.budget])

    table = Table(title=f"{len(segments)} segments")
    for column in HEADER:
        table.add_column(column, justify="left" if column == "controller" else "right")
    formatted = [[cell(value) for value in row] for row in rows]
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
