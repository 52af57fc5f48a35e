"""Throughput against the number of Ray actors, and what that implies for large runs on N machines.

    AGC_THREADS=1 OMP_NUM_THREADS=1 python bench/scale.py [--actors 1 2] [--segments 2] [--controller guided-mcts]
        [--collect-steps 10] [--cores 2] [--machines 1 10 100] [--data DIR] [--model FILE]

On a local Ray cluster of max(--actors) CPUs, for each actor count it prints the sharded evaluation's model rows/s
and segments/s on the same --segments segments, and the collector's searched states/s and rows/s (AlphaGoControl's
shipped config, --collect-steps control steps over n_workers segments per actor). Actor start-up is left out of the
timings (a long run pays it once). Then it models, from the measured per-row cost of one actor and the measured
efficiency of the largest actor count (and, beside it, with linear scaling), the wall time of the official
5,000-segment evaluation of --controller and of a 25 M-state collection on N machines of --cores cores (one actor per
core). For reference it prints onnxruntime's raw rate on one thread at the batch a 256-segment shard of the default
planner gives the model (2,048 rows).
"""

import argparse
import sys
import time
from pathlib import Path

import yaml

sys.path.insert(0, str(Path(__file__).parent))  # the sibling bench, for the raw model rate
from sim_throughput import raw_rate  # noqa: E402

from sb3_agc.actors import cluster_cpus, connect, import_ray, stop_actors  # noqa: E402
from sb3_agc.algos import AlphaGoControl  # noqa: E402
from sb3_agc.algos.alphago_control.ray_collector import RayCollector  # noqa: E402
from sb3_agc.envs import TinyPhysicsVecEnv  # noqa: E402
from sb3_agc.sim.assets import resolve_model, resolve_segments  # noqa: E402
from sb3_agc.sim.model import PhysicsModel  # noqa: E402
from sb3_agc.zoo.distributed import eval_actors, run_shards  # noqa: E402
from sb3_agc.zoo.evaluation import search_config  # noqa: E402

EVAL_SEGMENTS = 5_000
COLLECT_STATES = 25_000_000
CONFIG = Path(__file__).parents[1] / "sb3_agc" / "configs" / "AlphaGoControl.yml"


def ready(actors: list) -> None:
    """Wait until every one of ``actors`` is constructed, so that timings leave start-up out."""
    import_ray().get([actor.__ray_ready__.remote() for actor in actors])


def eval_rate(model_path: Path, segments: list, controller: str, actors: int) -> dict[str, float]:
    started = eval_actors(model_path, controller, {}, config=search_config(controller), actors=actors)
    try:
        ready(started)
        start = time.perf_counter()
        results, totals = run_shards(started, segments)
        wall = time.perf_counter() - start
    finally:
        stop_actors(started)
    return {"wall_s": wall, "rows": totals["model_rows"], "rows_s": totals["model_rows"] / wall, "segs_s": len(results) / wall}


def collect_rate(env: TinyPhysicsVecEnv, model_path: Path, actors: int, steps: int) -> dict[str, float]:
    hyper = yaml.safe_load(CONFIG.read_text())["TinyPhysics-v0"]
    keep = ("n_workers", "mcts_depth", "mcts_simulations", "action_variance", "widening_k", "widening_alpha")
    keep += ("exploration_weight", "dirichlet_alpha", "temperature", "gamma", "search_kwargs")
    learner = AlphaGoControl(hyper["policy"], env, seed=0, **{k: hyper[k] for k in keep})
    config = learner.search_config()
    segments = env.get_attr("pool")[0].sample(learner.rng, learner.n_workers * actors)
    collector = RayCollector(model_path, actors, None, config)
    try:
        ready(collector.actors)
        start = time.perf_counter()
        episode, spent = collector.episode(config, learner.policy, segments, steps)
        wall = time.perf_counter() - start
    finally:
        collector.shutdown()
    states, rows = sum(len(batch) for batch, _ in episode), spent["model_rows"]
    return {"wall_s": wall, "rows": rows, "rows_s": rows / wall, "states_s": states / wall, "rows_per_state": rows / states}


def hours(rows: float, rows_s: float, efficiency: float, machines: int, cores: int) -> float:
    return rows / (rows_s * efficiency * machines * cores) / 3600


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--actors", type=int, nargs="+", default=[1, 2])
    parser.add_argument("--segments", type=int, default=2, help="segments evaluated at each actor count")
    parser.add_argument("--controller", default="guided-mcts", help="what the evaluation runs (a search preset)")
    parser.add_argument("--collect-steps", type=int, default=10, help="control steps searched per collector episode")
    parser.add_argument("--cores", type=int, default=2, help="cores per machine in the model")
    parser.add_argument("--machines", type=int, nargs="+", default=[1, 10, 100])
    parser.add_argument("--data", type=Path, default=None)
    parser.add_argument("--model", type=Path, default=None)
    args = parser.parse_args()

    model_path = resolve_model(args.model)
    segments = resolve_segments(args.data, args.segments)
    env = TinyPhysicsVecEnv(1, data=args.data, model=PhysicsModel(model_path), seed=0)
    connect()
    if cluster_cpus() < max(args.actors):
        sys.exit(f"the cluster has fewer CPUs than {max(args.actors)} actors")

    evals, collects = {}, {}
    print(f"{args.controller} on {len(segments)} segments; collector: {args.collect_steps} steps, n_workers per actor")
    head = ("actors", "eval rows/s", "segments/s", "speedup", "collect rows/s", "states/s", "speedup")
    print(" ".join(f"{h:>{w}}" for h, w in zip(head, (6, 12, 11, 8, 15, 9, 8), strict=True)))
    for n in args.actors:
        evals[n] = eval_rate(model_path, segments, args.controller, n)
        collects[n] = collect_rate(env, model_path, n, args.collect_steps)
        e, c, e1, c1 = evals[n], collects[n], evals[args.actors[0]], collects[args.actors[0]]
        print(
            f"{n:>6} {e['rows_s']:>12,.0f} {e['segs_s']:>11.4f} {e['rows_s'] / e1['rows_s']:>8.2f} "
            f"{c['rows_s']:>15,.0f} {c['states_s']:>9.2f} {c['rows_s'] / c1['rows_s']:>8.2f}"
        )

    one, top = min(args.actors), max(args.actors)
    per_row = {"eval": evals[one]["rows_s"] / one, "collect": collects[one]["rows_s"] / one}
    efficiency = {
        "eval": evals[top]["rows_s"] / (top * per_row["eval"]),
        "collect": collects[top]["rows_s"] / (top * per_row["collect"]),
    }
    raw = raw_rate(PhysicsModel(model_path, threads=1), 2048, 3.0)
    rows_per_segment = evals[one]["rows"] / len(segments)
    work = {
        "eval": EVAL_SEGMENTS * rows_per_segment,
        "collect": COLLECT_STATES * collects[one]["rows_per_state"],
    }
    print(f"\nper actor: eval {per_row['eval']:,.0f} rows/s, collector {per_row['collect']:,.0f} rows/s")
    print(f"raw onnxruntime (1 thread, batch 2,048): {raw:,.0f} rows/s")
    print(f"efficiency at {top} actors: eval {efficiency['eval']:.2f}, collector {efficiency['collect']:.2f}")
    print(f"{args.controller}: {rows_per_segment:,.0f} rows per segment")
    print(f"collector: {collects[one]['rows_per_state']:,.0f} rows per searched state")
    head = ("machines", "cores", "eval h, measured scaling", "linear", "collect h, measured scaling", "linear")
    print("\n" + " ".join(f"{h:>{w}}" for h, w in zip(head, (8, 5, 25, 8, 28, 8), strict=True)))
    for machines in args.machines:
        cells = [
            hours(work[kind], per_row[kind], scaling, machines, args.cores)
            for kind in ("eval", "collect")
            for scaling in (efficiency[kind], 1.0)
        ]
        print(f"{machines:>8} {args.cores:>5} {cells[0]:>25,.1f} {cells[1]:>8,.1f} {cells[2]:>28,.1f} {cells[3]:>8,.1f}")


if __name__ == "__main__":
    main()
