"""How closely the torch twin's relaxed rollout tracks the exact expected-value rollout that the search uses.

    python bench/twin_tracking.py [--data DIR] [--model FILE] [--plans 16] [--horizons 10 20]

From the states that the PID reaches on each segment at steps 150, 250 and 350, it plays ``--plans`` smooth steer
plans (the PID's last action plus a random walk) open loop, once on onnxruntime with expected-value transitions
(``BatchSim(expected=True)``, the search's ``transitions=expected``; feeding back nearest tokens, as
``nearest_tokens`` does, for the ``nearest`` relaxation) and once through :func:`expected_rollout` with each
relaxation. It prints, per horizon and relaxation, the mean relative error of a plan's expected cost, the mean
correlation of the two costs across the plans of one state, and how often both pick the same best plan.
"""

import argparse

import numpy as np
import torch

from sb3_agc.controllers import controller_factory
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import rollout
from sb3_agc.sim.segments import Segment, SegmentBatch, read_segment
from sb3_agc.sim.twin import RELAXATIONS, TorchPhysicsModel, expected_rollout, step_costs

STARTS = (150, 250, 350)


def exact_costs(sim: BatchSim, plans: np.ndarray, nearest: bool) -> np.ndarray:
    """Expected cost of each plan ``[states, plans, H]`` on onnxruntime's expected-value branch (feeding back nearest
    tokens with ``nearest``, the official tokenizer's without)."""
    n, k, horizon = plans.shape
    branch = sim.branch(np.repeat(np.arange(n), k), np.random.default_rng(0), expected=True, nearest=nearest)
    total = np.zeros(n * k)
    for step in range(horizon):
        branch.step(plans[:, :, step].reshape(-1))
        total += branch.expected_step_cost(branch.t - 1)
    return total.reshape(n, k)


def twin_costs(twin: TorchPhysicsModel, sim: BatchSim, plans: np.ndarray, relaxation: str) -> np.ndarray:
    n, k, horizon = plans.shape
    rows = np.repeat(np.arange(n), k)
    inputs = {name: value[torch.as_tensor(rows)] for name, value in twin.rollout_inputs(sim, horizon).items()}
    actions = torch.as_tensor(plans.reshape(n * k, horizon), dtype=torch.float32)
    with torch.no_grad():
        out = expected_rollout(twin.net, actions=actions, relaxation=relaxation, **inputs)
    return step_costs(out, sim.t).sum(1).double().numpy().reshape(n, k)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--plans", type=int, default=16)
    parser.add_argument("--horizons", type=int, nargs="+", default=[10, 20])
    args = parser.parse_args()
    model = PhysicsModel(resolve_model(args.model))
    twin = TorchPhysicsModel(model.path)
    segments = [s if isinstance(s, Segment) else read_segment(s) for s in resolve_segments(args.data)]
    rng = np.random.default_rng(0)

    print(f"{len(segments)} segments x {len(STARTS)} start states, {args.plans} plans each")
    print(f"{'H':>3} {'relaxation':>10} {'rel. error':>10} {'corr':>6} {'same best':>9}")
    for horizon in args.horizons:
        sim = BatchSim(model, SegmentBatch.stack(segments))
        pid = controller_factory("pid")(sim)
        found = {r: [] for r in RELAXATIONS}
        for start in STARTS:
            rollout(sim, pid, until=start)
            walk = np.cumsum(rng.normal(0, 0.05, size=(len(sim), args.plans, horizon)), axis=2)
            plans = np.clip(sim.action[:, start - 1, None, None] + walk, -2, 2)
            branches = {nearest: exact_costs(sim, plans, nearest) for nearest in (False, True)}
            for relaxation in RELAXATIONS:
                approx = twin_costs(twin, sim, plans, relaxation)
                exact = branches[relaxation == "nearest"]
                error = np.mean(np.abs(approx - exact) / np.maximum(exact, 1e-9))
                corr = np.mean([np.corrcoef(a, e)[0, 1] for a, e in zip(approx, exact, strict=True)])
                same = np.mean(approx.argmin(1) == exact.argmin(1))
                found[relaxation].append((error, corr, same))
        for relaxation, rows in found.items():
            error, corr, same = np.mean(rows, axis=0)
            print(f"{horizon:>3} {relaxation:>10} {error:>10.2e} {corr:>6.3f} {same:>9.2f}")


if __name__ == "__main__":
    main()
