"""Where a distilled policy loses to its teacher: the search plays the first K control steps, then the policy.

    python bench/handover.py MODEL.zip --data DIR [--num-segs N] [--search PRESET] [--handover K ...]
        [--set KEY=VALUE ...] [--model ONNX]

For each K (``--handover``, default 0 and 20: the policy alone, and the search for the first 20 control steps) the
search (``--search``, default ``guided-mcts``, with ``--set`` overrides) plays control steps 100 .. 100+K-1 of every
segment and the trained policy the rest, as ``agc-zoo eval`` plays each. It prints the mean total cost and the
mean cost earned in each stretch of control steps (100-119, 120-199, 200-499: the first stretch is where the model's
context still holds warm-up steers), so that a handover which recovers most of the teacher's lead says where the
student loses it. K = 400 is the search alone (slow: every step searched).
"""

import argparse

import numpy as np

from sb3_agc.envs.controller import TaskController
from sb3_agc.search import GuidedMCTS, preset
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import load_trained, policy_function, shows_warmup_steers
from sb3_agc.zoo.training import parse_params

STRETCHES = ((100, 120), (120, 200), (200, COST_END_IDX))


class Handover(TaskController):
    """The search for the first ``steps`` control steps, then ``policy``."""

    def __init__(self, sim, search: GuidedMCTS, policy, steps: int, warmup_steers: bool):
        super().__init__(sim, warmup_steers)
        self.search, self.policy, self.until = search, policy, CONTROL_START_IDX + steps

    def act(self, task) -> np.ndarray:
        if self.sim.t < self.until:
            return self.search.search(task).action
        return np.asarray(self.policy(task.observe()), dtype=np.float64)


def handover_costs(physics: PhysicsModel, segments: list, make) -> tuple[float, np.ndarray]:
    """The mean total cost of ``make``'s controllers, and the mean cost earned in each of ``STRETCHES``."""
    shares = []

    def keep(done, sim):
        shares.append(np.stack([sum(sim.step_cost(t) for t in range(a, b)) for a, b in STRETCHES], axis=1))

    results = evaluate(physics, segments, make, on_batch=keep)
    return float(np.mean([r["total_cost"] for r in results])), np.concatenate(shares).mean(axis=0)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("trained")
    parser.add_argument("--data", required=True)
    parser.add_argument("--num-segs", type=int)
    parser.add_argument("--search", default="guided-mcts")
    parser.add_argument("--handover", type=int, action="append", help="control steps the search plays (repeatable)")
    parser.add_argument("--set", action="append", default=[], help="KEY=VALUE search setting")
    parser.add_argument("--model")
    args = parser.parse_args()
    steps = args.handover or [0, 20]
    if any(not 0 <= k <= COST_END_IDX - CONTROL_START_IDX for k in steps):
        raise SystemExit(f"handover.py: --handover must be within 0..{COST_END_IDX - CONTROL_START_IDX}")
    config = preset(args.search, **parse_params(args.set, sep="=", what="search setting"))
    learner = load_trained(args.trained)
    policy, shows = policy_function(learner), shows_warmup_steers(learner)
    physics = PhysicsModel(resolve_model(args.model))
    segments = resolve_segments(args.data, args.num_segs)
    print(f"{args.trained} after {args.search} on {len(segments)} segments of {args.data}")
    print("")
    print("| search plays | total cost | " + " | ".join(f"steps {a}-{b - 1}" for a, b in STRETCHES) + " |")
    print("| ---: | ---: |" + " ---: |" * len(STRETCHES))
    for k in steps:
        total, parts = handover_costs(physics, segments, lambda sim, k=k: Handover(sim, GuidedMCTS(config), policy, k, shows))
        print(f"| {k} | {total:.2f} | " + " | ".join(f"{p:.2f}" for p in parts) + " |", flush=True)


if __name__ == "__main__":
    main()
