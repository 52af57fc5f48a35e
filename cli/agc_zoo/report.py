"""``agc-zoo report``: an HTML page comparing controllers on the same segments."""

import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from agc_zoo.compare import MachineOption, entry_label, evaluate_entries, prepare
from agc_zoo.evaluate import BatchSizeOption, DataOption, EntriesArgument, ModelOption, NumSegsOption
from agc_zoo.output import check_writable, console
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.zoo.plots import trace_of
from sb3_agc.zoo.report import write_report


def report_command(
    entries: EntriesArgument,
    data: DataOption = None,
    model: ModelOption = None,
    num_segs: NumSegsOption = None,
    samples: Annotated[int, typer.Option(min=0, help="Segments shown as sample trajectories.")] = 3,
    out: Annotated[Path, typer.Option(help="HTML file to write.")] = Path("report.html"),
    batch_size: BatchSizeOption = 256,
    unrecorded: MachineOption = None,
) -> None:
    """Evaluate every entry on the same segments and write a self-contained HTML report (an eval --json file's
    costs are reused; it has no trajectories to show)."""
    check_writable(out)
    segments = resolve_segments(data, num_segs)
    prepared = prepare(entries, segments)  # bad entries fail before any simulation
    labels = [entry_label(e, ready) for e, ready in zip(entries, prepared, strict=True)]
    if len(set(labels)) < len(labels):
        raise AGCError(f"two entries would share a label ({', '.join(labels)}); compare distinct controllers")
    physics = PhysicsModel(resolve_model(model))
    shown = {s.name for s in segments[:samples]}
    traces: dict[str, dict] = {s.name: {} for s in segments[:samples]}

    def keep(label: str):
        def on_batch(batch, sim):
            for row, r in enumerate(batch):
                if r["name"] in shown:
                    traces[r["name"]][label] = trace_of(sim, row)

        return on_batch

    rows = evaluate_entries(entries, prepared, segments, physics, batch_size, unrecorded, keep)
    results, budgets = {r.label: r.results for r in rows}, {r.label: r.budget for r in rows}
    traces = {name: by_label for name, by_label in traces.items() if by_label}
    meta = f"{len(segments)} segments; command: agc-zoo {shlex.join(sys.argv[1:])}" if sys.argv[1:] else ""
    console.print(f"wrote {write_report(out, results, traces, meta or f'{len(segments)} segments', budgets)}")
