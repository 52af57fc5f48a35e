"""What the hidden warm-up steers cost a planner: its first control steps, honest and with an oracle.

    python bench/warmup_gap.py [--data DIR] [--num-segs N] [--method PRESET] [--set key=value ...] [--steps 30]

Runs the planner on the segments (one batch) for the first ``--steps`` control steps and prints their cost per
segment, in the official total's units (each step's share, so that the sum over an episode is its total cost), twice:
as shipped, its branches holding the estimated warm-up steers (``warmup_steers``, refined with ``warmup_offset``), and
with the branches holding the logged warm-up steers themselves, which the simulator plays but never shows a
controller (an oracle: it bounds what any better estimate could gain, and is no controller).
"""

import sys
from pathlib import Path

import numpy as np

from sb3_agc.search.planner import Planner
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTROL_START_IDX
from sb3_agc.sim.rollout import rollout
from sb3_agc.sim.segments import SegmentBatch, read_segment
from sb3_agc.sim.warmup import ESTIMATED
from sb3_agc.zoo.evaluation import search_config

sys.path.insert(0, str(Path(__file__).parent))  # the sibling module with the shared options
from options import planner_parser, resolve  # noqa: E402


def first_steps_cost(model, segments: list, config, steps: int, oracle: bool) -> np.ndarray:
    """Each segment's cost over its first ``steps`` control steps under the planner ``config``."""
    sim = BatchSim(model, SegmentBatch.stack([read_segment(s) for s in segments]))
    planner = Planner(sim, config.replace(warmup_offset=False, warmup_draws=1) if oracle else config)
    if oracle:
        planner.search.estimator = lambda data, seg: data.steer[seg][:, ESTIMATED]
    rollout(sim, planner, until=CONTROL_START_IDX + steps)
    return np.sum([sim.step_cost(t) for t in range(CONTROL_START_IDX, CONTROL_START_IDX + steps)], axis=0)


def main() -> None:
    parser = planner_parser(__doc__, "guided-mcts")
    parser.add_argument("--steps", type=int, default=30, help="control steps from the first one")
    args = parser.parse_args()
    model, segments, settings = resolve(args)
    config = search_config(args.method, settings, False)
    if config is None or not config.warmup_steers:
        sys.exit(f"warmup_gap: {args.method} is not a search whose branches hold warm-up steer estimates")
    honest = first_steps_cost(model, segments, config, args.steps, oracle=False)
    oracle = first_steps_cost(model, segments, config, args.steps, oracle=True)
    print(
        f"{args.method} {settings or ''} on {len(segments)} segments, control steps {CONTROL_START_IDX}-"
        f"{CONTROL_START_IDX + args.steps - 1}: {honest.mean():.3f} per segment, with the logged warm-up steers (oracle) "
        f"{oracle.mean():.3f}; gap {honest.mean() - oracle.mean():.3f} (oracle better on {np.sum(oracle < honest)})"
    )


if __name__ == "__main__":
    main()
