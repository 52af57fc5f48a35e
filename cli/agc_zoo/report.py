"""``agc-zoo report``: an HTML page comparing controllers on the same segments."""

import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from agc_zoo.compare import label_of, saved_results
from agc_zoo.evaluate import BatchSizeOption, DataOption, EntriesArgument, ModelOption, NumSegsOption
from agc_zoo.output import check_writable, console, progress_bar
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTEXT_LENGTH, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import make_factory
from sb3_agc.zoo.plots import trace_of
from sb3_agc.zoo.report import write_report
from sb3_agc.zoo.results import data_identity


def report_command(
    entries: EntriesArgument,
    data: DataOption = None,
    model: ModelOption = None,
    num_segs: NumSegsOption = None,
    samples: Annotated[int, typer.Option(min=0, help="Segments shown as sample trajectories.")] = 3,
    out: Annotated[Path, typer.Option(help="HTML file to write.")] = Path("report.html"),
    batch_size: BatchSizeOption = 256,
) -> None:
    """Evaluate every entry on the same segments and write a self-contained HTML report (an eval --json file's
    costs are reused; it has no trajectories to show)."""
    check_writable(out)
    segments = resolve_segments(data, num_segs)
    json_entries = [e for e in entries if e.endswith(".json")]
    identity = data_identity(segments) if json_entries else {}
    saved = {e: saved_results(e, segments, identity) for e in json_entries}
    labels = [saved[e][0] if e in saved else label_of(e) for e in entries]
    if len(set(labels)) < len(labels):
        raise AGCError(f"two entries would share a label ({', '.join(labels)}); compare distinct controllers")
    factories = [None if e in saved else make_factory(e) for e in entries]  # bad entries fail before any simulation
    physics = PhysicsModel(resolve_model(model))
    shown = {s.name for s in segments[:samples]}

    results: dict[str, list[dict]] = {}
    traces: dict[str, dict] = {s.name: {} for s in segments[:samples]}
    with progress_bar() as progress:
        for entry, label, factory in zip(entries, labels, factories, strict=True):
            if factory is None:
                results[label] = saved[entry][1]
                continue
            task = progress.add_task(label, total=len(segments) * (COST_END_IDX - CONTEXT_LENGTH))

            def keep(batch, sim, label=label):
                for row, r in enumerate(batch):
                    if r["name"] in shown:
                        traces[r["name"]][label] = trace_of(sim, row)

            on_step = lambda n, t=task: progress.advance(t, n)  # noqa: E731
            results[label] = evaluate(physics, segments, factory, batch_size, keep, on_step)
    traces = {name: by_label for name, by_label in traces.items() if by_label}
    meta = f"{len(segments)} segments; command: agc-zoo {shlex.join(sys.argv[1:])}" if sys.argv[1:] else ""
    console.print(f"wrote {write_report(out, results, traces, meta or f'{len(segments)} segments')}")
