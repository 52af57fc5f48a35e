"""Table 1 of the paper: PID against the search variants, plus a sweep of the default's settings.

    python bench/planning.py [--data DIR] [--num-segs N] [--sweep-data DIR] [--sweep-segs N] [--cache DIR] ...

Per method it prints and records the total cost (mean +- std over segments), model rows per control step, wall time
per control step and the ratio of that time to the PID's. The sweep changes one setting of the default guided search
at a time, on ``--sweep-data`` (tune on training segments, report on the evaluation set). Results go to
``zoo_results/planning.md`` below its findings section (which this script keeps), with the command, seed and machine.
With ``--cache DIR`` every measured row is kept as JSON and reused by later runs, so the rows can be measured by
several runs side by side (``--methods``) and the table assembled by a last run that measures nothing new.
"""

import argparse
import dataclasses
import hashlib
import json
import os
import platform
import sys
import time
from pathlib import Path

import numpy as np
from sim_throughput import raw_rate  # noqa: E402  (a sibling bench script)

from sb3_agc.controllers import controller_factory
from sb3_agc.search import Planner, SearchConfig, preset
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate

MARKER = "<!-- everything below is written by bench/planning.py -->"
METHODS = [
    "pid",
    "mcts",
    "paper",
    "guided-mcts-v1",
    "guided-mcts-v2",
    "guided-mcts-v3",
    "guided-mcts-v4",
    "guided-mcts-v5",
    "guided-mcts-v6",
    "guided-mcts-v7",
    "guided-mcts-v8",
    "guided-mcts-v9",
    "guided-mcts",
    "ablation-no-sampling",
    "ablation-no-rollouts",
]
SWEEP = {  # the default's gradient evaluations: none (v8 with the handover) and half of them
    "gradient_steps": [0, 3],
}


def cache_key(method: str, seed: int, **settings):
    """What a row's measurement depends on: the PID, or the search's settings that differ from SearchConfig's defaults
    (not the preset's name, so a preset renamed keeps its rows, and a new setting at its default keeps every row)."""
    if method == "pid":
        return "pid"
    config, defaults = dataclasses.asdict(preset(method, seed=seed, **settings)), dataclasses.asdict(SearchConfig())
    return {k: v for k, v in config.items() if v != defaults[k]}


def run(model: PhysicsModel, segments, method: str, seed: int, raw: float, cache: Path | None = None, **settings) -> dict:
    """One row, measured, or read from ``cache`` where the same method, settings, seed and segments were measured; a
    row keeps the raw onnxruntime rate of the run that measured it, so its speed ratio is one run's."""
    key = json.dumps([cache_key(method, seed, **settings), [getattr(s, "name", str(s)) for s in segments]])
    saved = cache / f"{hashlib.sha256(key.encode()).hexdigest()[:16]}.json" if cache else None
    if saved is not None and saved.is_file():
        return json.loads(saved.read_text())["row"]
    row = {**measure(model, segments, method, seed, **settings), "raw_rows_per_s": raw}
    if saved is not None:
        saved.parent.mkdir(parents=True, exist_ok=True)
        saved.write_text(json.dumps({"key": key, "row": row}))
    return row


def measure(model: PhysicsModel, segments, method: str, seed: int, **settings) -> dict:
    if method == "pid":
        factory = controller_factory("pid")
    else:
        config = preset(method, seed=seed, **settings)
        factory = lambda sim: Planner(sim, config)  # noqa: E731
    calls, rows, start = model.calls, model.rows, time.perf_counter()
    results = evaluate(model, segments, factory)
    wall = time.perf_counter() - start
    costs = np.array([r["total_cost"] for r in results])
    control_steps = len(segments) * (COST_END_IDX - CONTROL_START_IDX)
    return {
        "mean": float(costs.mean()),
        "std": float(costs.std()),
        "rows_per_step": (model.rows - rows) / control_steps,
        "rows_per_s": (model.rows - rows) / wall,
        "s_per_step": wall / (COST_END_IDX - CONTROL_START_IDX),
        "calls": model.calls - calls,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=12)
    parser.add_argument("--sweep-data", help="The sweep's segments (default: --data)")
    parser.add_argument("--sweep-segs", type=int, default=4)
    parser.add_argument("--cache", type=Path, help="Keep and reuse each measured row as JSON in this folder")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--methods", default=",".join(METHODS))
    parser.add_argument("--no-sweep", action="store_true")
    parser.add_argument("--out", default="zoo_results/planning.md")
    args = parser.parse_args()

    model = PhysicsModel(resolve_model(args.model))
    segments = resolve_segments(args.data, args.num_segs)
    raw = raw_rate(model, batch=64, seconds=3.0)
    source = args.data or os.environ.get("AGC_DATA", "the default data")
    lines = [
        MARKER,
        "",
        f"Command: `python {' '.join(sys.argv)}`  ",
        f"Seed: {args.seed}; segments: the first {len(segments)} of {source}; "
        f"machine: {platform.machine()}, {os.cpu_count()} cores, Python {platform.python_version()}; "
        f"onnxruntime at batch 64 here: {raw:.0f} rows/s.",
        "",
        "| method | total cost | ± std | vs PID | model rows / control step | s / control step | x PID time | rows/s ÷ raw |",
        "| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |",
    ]
    out = Path(args.out)
    out.parent.mkdir(parents=True, exist_ok=True)

    def write() -> None:  # after every row, so an interrupted run keeps what it measured
        head = out.read_text().split(MARKER)[0] if out.exists() else "# Planning\n\n"  # re-read: edits made meanwhile stay
        out.write_text(head + "\n".join(lines) + "\n")

    table = {}
    for method in args.methods.split(","):
        table[method] = r = run(model, segments, method, args.seed, raw, args.cache)
        pid = table.get("pid", r)
        line = (
            f"| {method} | {r['mean']:.2f} | {r['std']:.2f} | {r['mean'] / pid['mean'] - 1:+.1%} | {r['rows_per_step']:.0f} "
            f"| {r['s_per_step']:.3f} | {r['s_per_step'] / pid['s_per_step']:.1f} "
            f"| {r['rows_per_s'] / r['raw_rows_per_s']:.2f} |"
        )
        print(line, flush=True)
        lines.append(line)
        write()

    if not args.no_sweep:
        sweep_segments = resolve_segments(args.sweep_data or args.data, args.sweep_segs)
        base = run(model, sweep_segments, "pid", args.seed, raw, args.cache)
        default = run(model, sweep_segments, "guided-mcts", args.seed, raw, args.cache)
        where = args.sweep_data or source
        lines += [
            "",
            f"Sweep of `guided-mcts` on the first {len(sweep_segments)} segments of {where} (PID there: "
            f"{base['mean']:.2f}, the default {default['mean']:.2f}); one setting changed at a time from the default.",
            "",
            "| setting | value | total cost | vs PID | model rows / control step |",
            "| --- | --- | ---: | ---: | ---: |",
        ]
        for key, values in SWEEP.items():
            for value in values:
                r = run(model, sweep_segments, "guided-mcts", args.seed, raw, args.cache, **{key: value})
                line = (
                    f"| {key} | {value} | {r['mean']:.2f} | {r['mean'] / base['mean'] - 1:+.1%} | {r['rows_per_step']:.0f} |"
                )
                print(line, flush=True)
                lines.append(line)
                write()
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
