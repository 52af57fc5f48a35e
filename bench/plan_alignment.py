"""Does the planner's objective rank its candidate plans as the sampled plant does?

    python bench/plan_alignment.py [--data DIR] [--num-segs N] [--method PRESET] [--every K] [--samples S] [--set k=v]

The planner runs closed-loop on the sampled plant (the official simulator). Every ``K``-th control step, each root
child of that step's search (a plan: offsets from the PID's closed-loop action) is also played from the same state
on ``S`` sampled branches, with common random numbers across the children of a root, for the search's own number of
steps; their mean discounted official cost is the child's cost on the sampled plant. It prints, over the probed
states, the correlation between the search's Q (its expected-value return, penalties included) and that cost, and
the regret on the sampled plant of the search's highest-Q child (its cost minus the lowest among the children, in
cost units over the search's steps; biased high by the sampling error of the lowest, which the standard error
beside it bounds).
"""

import sys
from pathlib import Path

import numpy as np

from sb3_agc.search import Planner, preset
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.rollout import rollout
from sb3_agc.sim.segments import SegmentBatch, read_segment

sys.path.insert(0, str(Path(__file__).parent))  # the sibling module with the shared options
from options import planner_parser, resolve  # noqa: E402


class Probe(Planner):
    """The planner, replaying every ``every``-th search's root children on ``samples`` sampled branches."""

    def __init__(self, sim: BatchSim, config, every: int, samples: int):
        if config.prior != "pid" or config.rollout != "pid" or not config.guided_tree:
            raise SystemExit("plan_alignment.py: the probe replays PID-guided plans (prior and rollout pid, guided_tree)")
        super().__init__(sim, config)
        self.every, self.samples, self.steps = every, samples, 0
        self.rng = np.random.default_rng(1)
        self.records: list[tuple[np.ndarray, np.ndarray, np.ndarray]] = []  # per root: its children's Q, cost, se

    def act(self, task):
        action = super().act(task)
        self.steps += 1
        if self.steps % self.every == 0:
            self.probe(task)
        return action

    def probe(self, task) -> None:
        cfg, res, n = self.search.config, self.last, self.samples
        roots, width, length = res.plans.shape
        levels = cfg.depth + cfg.horizon
        span = levels if cfg.plan else cfg.hold
        rows = np.repeat(np.arange(roots), width * n)
        offsets = np.repeat(np.nan_to_num(res.plans).reshape(roots * width, length), n, axis=0)
        uniforms = np.broadcast_to(self.rng.random((roots, 1, n, levels)), (roots, width, n, levels)).reshape(-1, levels)
        warmup = None if self.search.warmup is None else self.search.warmup[rows]  # as the search's branches hold
        branch = task.branch(rows, self.rng, warmup=warmup)
        cost = np.zeros(len(rows))
        for level in range(levels):
            if branch.done:
                break
            action = branch.expert_action() + (offsets[:, min(level, length - 1)] if level < span else 0.0)
            cost -= cfg.gamma**level * branch.step(action, uniforms[:, level])
        cost = cost.reshape(roots, width, n)
        for r in range(roots):
            seen = res.visits[r] > 0
            self.records.append((-res.q[r, seen], cost[r, seen].mean(axis=1), cost[r, seen].std(axis=1) / np.sqrt(n)))


def main() -> None:
    parser = planner_parser(__doc__, "guided-mcts")
    parser.add_argument("--every", type=int, default=20, help="probe every K-th control step")
    parser.add_argument("--samples", type=int, default=64, help="sampled branches per root child")
    args = parser.parse_args()
    model, segments, settings = resolve(args)
    sim = BatchSim(model, SegmentBatch.stack([read_segment(p) for p in segments]))
    probe = Probe(sim, preset(args.method, **settings), args.every, args.samples)
    rollout(sim, probe)
    records = [r for r in probe.records if len(r[0]) >= 3]
    corr = [np.corrcoef(q, c)[0, 1] for q, c, _ in records]
    regret = [c[np.argmin(q)] - c.min() for q, c, _ in records]
    spread = [np.ptp(c) for _, c, _ in records]
    print(f"{args.method} on {len(sim)} segments (total {sim.costs()['total_cost'].mean():.2f}), {len(records)} probed states")
    print(f"corr(search cost, sampled cost) over root children: median {np.median(corr):.3f}, mean {np.mean(corr):.3f}")
    print(
        f"sampled-plant regret of the highest-Q child: mean {np.mean(regret):.3f} (standard error of a child's cost "
        f"{np.mean([se.mean() for *_, se in records]):.3f}, spread of the children's costs {np.mean(spread):.2f})"
    )


if __name__ == "__main__":
    main()
