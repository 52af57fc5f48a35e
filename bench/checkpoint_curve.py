"""The learning curve of a training run, exactly: every checkpoint scored on every segment of a folder, once.

    python bench/checkpoint_curve.py RUN_DIR --data DIR --out FOLDER [--every STEPS] [--level LABEL=COST ...] [--model ONNX]

The periodic evaluations a run records (``evaluations.npz``) are SB3's EvalCallback's: a few episodes on segments
drawn with replacement, so one point moves by several cost units with the draw. This scores each checkpoint that
``agc-zoo train --save-freq`` wrote (``rl_model_<steps>_steps.zip``; with ``--every``, those at multiples of it) and
the final model with the policy alone on all of ``--data``, as ``agc-zoo eval`` does, and writes
``FOLDER/evaluations.npz`` and ``FOLDER/model_rows.npz`` in the callback's format (results: minus each segment's
total cost), ``FOLDER/curve.png`` (``agc-zoo plot curves``'s figure, with the ``--level`` lines) and
``FOLDER/curve.md``, the table it prints.
"""

import argparse
import re
from pathlib import Path

import numpy as np

from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import load_trained, make_factory
from sb3_agc.zoo.plots import learning_curves, parse_levels


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("run", type=Path)
    parser.add_argument("--data", required=True)
    parser.add_argument("--out", type=Path, required=True)
    parser.add_argument("--every", type=int, default=1, help="only checkpoints at multiples of this many env steps")
    parser.add_argument("--level", action="append", default=[], help="LABEL=COST")
    parser.add_argument("--model")
    args = parser.parse_args()
    steps_of = {p: int(re.findall(r"\d+", p.name)[0]) for p in args.run.glob("rl_model_*_steps.zip")}
    checkpoints = sorted((p for p, n in steps_of.items() if n % args.every == 0), key=steps_of.get)
    final = args.run / "TinyPhysics-v0.zip"
    if not checkpoints and not final.is_file():
        raise SystemExit(f"checkpoint_curve.py: {args.run} holds no rl_model_<steps>_steps.zip and no TinyPhysics-v0.zip")
    levels = parse_levels(args.level)
    physics = PhysicsModel(resolve_model(args.model))
    segments = resolve_segments(args.data)
    rows = {}
    for path in [*checkpoints, final] if final.is_file() else checkpoints:
        trained = load_trained(path)
        costs = [r["total_cost"] for r in evaluate(physics, segments, make_factory(str(path)))]
        rows[trained.num_timesteps] = (getattr(trained, "model_rows", trained.num_timesteps), costs, path.name)
    steps = sorted(rows)
    args.out.mkdir(parents=True, exist_ok=True)
    results = np.array([[-c for c in rows[s][1]] for s in steps])
    np.savez(args.out / "evaluations.npz", timesteps=np.array(steps), results=results, ep_lengths=np.full(results.shape, 400))
    np.savez(args.out / "model_rows.npz", timesteps=np.array(steps), model_rows=np.array([rows[s][0] for s in steps]))
    lines = [
        f"Every checkpoint of `{args.run}` scored with the policy alone on all {len(segments)} segments of {args.data}.",
        "",
        "| checkpoint | env steps | model rows | total cost | ± std |",
        "| --- | ---: | ---: | ---: | ---: |",
    ]
    lines += [
        f"| {rows[s][2]} | {s:,} | {rows[s][0]:,} | {np.mean(rows[s][1]):.2f} | {np.std(rows[s][1]):.2f} |" for s in steps
    ]
    lines += [f"| {label} (level) | | | {cost:.2f} | |" for label, cost in levels.items()]
    (args.out / "curve.md").write_text("\n".join(lines) + "\n")
    print("\n".join(lines))
    learning_curves({f"{type(trained).__name__}, checkpoints": args.out}, args.out / "curve.png", levels)
    print(f"wrote {args.out}/evaluations.npz, model_rows.npz, curve.md, curve.png")


if __name__ == "__main__":
    main()
