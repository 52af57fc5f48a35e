"""How much the cost of the noise a plan will meet depends on the plan, beside how much its expected cost does.

    python bench/noise_cost.py [--data DIR] [--num-segs N] [--every 10] [--plans 32] [--sd 0.05] [--steps 1,2,3,4,5,6]
                               [--span 4] [--deltas -0.08,-0.04,0.04,0.08]

Along the PID's run on the sampled plant, every ``--every`` control steps from the 21st on (where the model's context
holds no warm-up steer), ``--plans`` open-loop plans are rolled out on the expected-value branch (nearest tokens, as
the planner's branches step) for 12 steps: the PID's expected-value closed-loop actions, and those plus a smooth
random offset (normal with sd ``--sd`` at steps 0, 3, 6 and 9, interpolated, the last held), the form of the planner's
proposals. For each plan and each noise step ``k`` of ``--steps``, the fed-back lateral acceleration of step ``k`` is
moved by each of ``--deltas`` and the branch played on for ``--span`` steps with the plan's actions; the slope of the
paths' change on the move is the noise's propagation ``s(k, m)`` (1 at ``m = 0``). A step's noise then costs, in the
units of the planner's step costs, its token variance times ``F = sum(w_lat s^2 + w_jerk (diff s)^2)`` over those steps:
the share that replanning cannot reach before the plant's 3-5 step delay.

Per noise step: the mean propagation, the spread of F and of the token variance over a state's plans (relative to
their mean) and over the states, and the noise cost's spread over a state's plans against the spread of the plans'
expected costs (the official step costs of their expected-value paths over the 12 steps), and the correlation of the
two over the plans (each plan's difference from the state's first plan). A planner scoring plans by expected cost
alone ranks them as one scoring the noise too would wherever the second spread is small beside the first.
"""

import sys
from pathlib import Path

import numpy as np

from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.batch import JERK_WEIGHT, LATACCEL_WEIGHT, BatchSim
from sb3_agc.sim.constants import CONTEXT_LENGTH, COST_END_IDX, nearest_token
from sb3_agc.sim.segments import as_segment

sys.path.insert(0, str(Path(__file__).parent))  # the sibling module with the shared options
from options import planner_parser, resolve  # noqa: E402

HORIZON = 12
KNOTS = np.array([0, 3, 6, 9])


def fork(sim: BatchSim, rng: np.random.Generator, move: float = 0.0) -> BatchSim:
    """A copy of an expected-value branch with its last fed-back lateral acceleration moved by ``move``."""
    new = sim.branch(np.arange(len(sim)), rng, expected=True, nearest=True)  # its histories are copies
    new.lataccel[:, sim.t - 1] += move
    new.tokens[:, sim.t - 1] = nearest_token(new.lataccel[:, sim.t - 1])
    return new


def offsets(rng: np.random.Generator, plans: int, sd: float) -> np.ndarray:
    """Plan 0's zero offset and ``plans - 1`` smooth random ones, ``[plans, HORIZON]``."""
    steps = np.minimum(np.arange(HORIZON), KNOTS[-1])
    drawn = [np.interp(steps, KNOTS, v) for v in rng.normal(0.0, sd, (plans - 1, len(KNOTS)))]
    return np.stack([np.zeros(HORIZON), *drawn])


def probe(task: ControlTask, rng, plans: int, sd: float, steps: list[int], span: int, deltas: np.ndarray) -> dict:
    """Per state and plan: the plans' expected costs, and per noise step its token variance and propagation."""
    n = len(task)
    base = task.branch(np.arange(n), rng, expected=True, nearest=True)
    actions = []
    for _ in range(HORIZON):
        actions.append(base.expert_action())
        base.step(actions[-1])
    rows = np.repeat(np.arange(n), plans)
    plan = np.stack(actions, axis=1)[rows] + np.tile(offsets(rng, plans, sd), (n, 1))
    sim = task.branch(rows, rng, expected=True, nearest=True).sim
    out = {"cost": np.zeros(len(rows))}
    for h in range(HORIZON):
        sim.step(plan[:, h])
        out["cost"] += sim.step_cost(sim.t - 1)
        if h + 1 in steps:
            out[f"var{h + 1}"] = sim.step_variance()
            reference, moved = fork(sim, rng), [fork(sim, rng, d) for d in deltas]
            s = np.ones((len(rows), span + 1))
            for m in range(span):
                action = plan[:, min(h + 1 + m, HORIZON - 1)]
                path = reference.step(action)
                s[:, m + 1] = sum(d * (f.step(action) - path) for d, f in zip(deltas, moved, strict=True)) / np.sum(deltas**2)
            out[f"s{h + 1}"] = s
    return {key: value.reshape(n, plans, *value.shape[1:]) for key, value in out.items()}


def main() -> None:
    parser = planner_parser(__doc__, "pid")
    parser.add_argument("--every", type=int, default=10, help="control steps between probed states")
    parser.add_argument("--plans", type=int, default=32)
    parser.add_argument("--sd", type=float, default=0.05, help="the sd of the plans' offsets at their knots")
    parser.add_argument("--steps", default="1,2,3,4,5,6", help="the noise steps of the 12, comma-separated")
    parser.add_argument("--span", type=int, default=4, help="the steps a noise is propagated for")
    parser.add_argument("--deltas", default="-0.08,-0.04,0.04,0.08", help="the moves of the fed-back value")
    args = parser.parse_args()
    if args.method != "pid" or args.set:
        sys.exit("noise_cost: it probes the PID's closed loop; --method and --set do not apply")
    try:
        steps = sorted({int(k) for k in args.steps.split(",")})
        deltas = np.array([float(d) for d in args.deltas.split(",")])
    except ValueError:
        sys.exit("noise_cost: --steps and --deltas are comma-separated numbers")
    if args.every < 1 or args.plans < 2 or args.sd <= 0 or args.span < 1 or not np.all(deltas):
        sys.exit("noise_cost: --every and --span must be at least 1, --plans at least 2, --sd and each delta nonzero")
    if steps[0] < 1 or steps[-1] >= HORIZON:
        sys.exit(f"noise_cost: --steps must lie between 1 and {HORIZON - 1}")
    model, segments, _ = resolve(args)
    task = ControlTask.start(model, [as_segment(s) for s in segments])
    rng = np.random.default_rng(0)
    records, start = [], task.sim.t
    while task.sim.t < COST_END_IDX - HORIZON - args.span:
        if (task.sim.t - start) % args.every == args.every - 1 and task.sim.t - start >= CONTEXT_LENGTH:
            records.append(probe(task, rng, args.plans, args.sd, steps, args.span, deltas))
        task.step(task.expert_action())
    if not records:
        sys.exit(f"noise_cost: no state to probe: the segments end before {args.every} control steps past the 20th")
    data = {key: np.concatenate([r[key] for r in records]) for key in records[0]}
    cost = data["cost"]
    print(f"{len(cost)} states on {len(segments)} segments, {args.plans} plans each (offset sd {args.sd})")
    print(f"the plans' expected 12-step cost: mean {cost.mean():.3f}, sd over a state's plans {cost.std(axis=1).mean():.3f}")
    header = "step  propagation s(k, 1..span)            F   F sd/mean: plans states  variance sd/mean: plans"
    print(header + "   noise cost: mean  sd over plans  corr. with expected cost")
    change = (cost - cost[:, :1]).ravel()
    total = 0.0
    for k in steps:
        s, var = data[f"s{k}"], data[f"var{k}"]
        jump = np.diff(s, axis=2, prepend=0.0)
        factor = LATACCEL_WEIGHT * np.sum(s**2, axis=2) + JERK_WEIGHT * np.sum(jump**2, axis=2)
        noise = var * factor
        total = total + noise
        mean_s = " ".join(f"{v:5.3f}" for v in s.mean(axis=(0, 1))[1:])
        print(
            f"{k:>4}  {mean_s:<34} {factor.mean():6.1f} {factor.std(axis=1).mean() / factor.mean():>16.3f}"
            f" {factor[:, 0].std() / factor.mean():6.3f} {var.std(axis=1).mean() / var.mean():>24.3f}"
            f" {noise.mean():>19.3f} {noise.std(axis=1).mean():>14.4f}"
            f" {np.corrcoef((noise - noise[:, :1]).ravel(), change)[0, 1]:>25.3f}"
        )
    print(
        f"all noise steps: noise cost mean {total.mean():.3f}, sd over a state's plans {total.std(axis=1).mean():.4f},"
        f" correlation with expected cost {np.corrcoef((total - total[:, :1]).ravel(), change)[0, 1]:.3f}"
    )


if __name__ == "__main__":
    main()
