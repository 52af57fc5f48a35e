"""How far a controller's cost is from a reference that no controller on this plant is expected to beat.

    python bench/cost_bound.py --data DIR [--num-segs N] [--results FILE ...]

Per segment, the reference is the sum of two parts:

- the target's floor: the least cost of any lateral-acceleration path against the segment's target, in both official
  terms (steps 100-499), as if the steer set the lateral acceleration at once and exactly; a trade between tracking
  and jerk that a target with fast changes forces on every controller (closed form: a Whittaker smoother);
- the noise's share: the PID's floor and propagated shares (``bench/noise_shares.py``) along its run on the sampled
  plant, the sampling noise's cost before any controller error.

The planner's noise share is 2-4% below the PID's (``zoo_results/planning.md``, session 12) and the two parts do not add
exactly, so the reference is not a strict bound: a segment may score below it. For each results file (``agc-zoo eval``
``--jsonl`` or ``--json``; its segments must be among the ``--data`` ones) the bench prints the controller's mean, its
gap above the reference, a least-squares fit of the per-segment gap on the noise share, the target's floor and a
constant, and the share of the gap that the worst tenth of the segments holds.
"""

import argparse
import sys
from pathlib import Path

import numpy as np

from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.batch import JERK_WEIGHT, LATACCEL_WEIGHT
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import as_segment

sys.path.insert(0, str(Path(__file__).parent))  # the sibling modules
from noise_shares import run  # noqa: E402
from set_mix import read_costs  # noqa: E402


def target_floor(target: np.ndarray) -> tuple[float, np.ndarray]:
    """The least official cost of any path ``y`` against ``target`` over the cost's steps, and that path: the
    minimum of ``LATACCEL_WEIGHT * sum((y - target)^2) + JERK_WEIGHT * sum(diff(y)^2)``."""
    goal = np.asarray(target, dtype=np.float64)[CONTROL_START_IDX:COST_END_IDX]
    difference = np.diff(np.eye(len(goal)), axis=0)
    path = np.linalg.solve(
        LATACCEL_WEIGHT * np.eye(len(goal)) + JERK_WEIGHT * difference.T @ difference, LATACCEL_WEIGHT * goal
    )
    return float(LATACCEL_WEIGHT * np.sum((path - goal) ** 2) + JERK_WEIGHT * np.sum(np.diff(path) ** 2)), path


def gap_summary(total: np.ndarray, noise: np.ndarray, floor: np.ndarray) -> dict:
    """The mean gap of ``total`` above ``noise + floor`` (per segment), its fit on them and a constant, and the share of
    the gap in the worst tenth of the segments."""
    gap = total - noise - floor
    coef = np.linalg.lstsq(np.c_[noise, floor, np.ones_like(gap)], gap, rcond=None)[0]
    worst = np.sort(gap)[::-1][: max(1, len(gap) // 10)]
    return {
        "gap": float(gap.mean()),
        "per_noise": float(coef[0]),
        "per_floor": float(coef[1]),
        "constant": float(coef[2]),
        "worst_tenth": float(worst.sum() / gap.sum()),
        "below": int(np.sum(gap < 0)),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=100)
    parser.add_argument("--results", action="append", default=[], type=Path)
    args = parser.parse_args()
    try:
        segments = [as_segment(s) for s in resolve_segments(args.data, args.num_segs)]  # each file read once
        files = {path: read_costs(path) for path in args.results}
        names = [s.name for s in segments]
        for path, costs in files.items():
            missing = sorted(set(costs) - set(names))
            if missing:
                raise AGCError(f"{path}: segment {missing[0]} is not among the --data segments")
        pid, shares = run(PhysicsModel(resolve_model(args.model)), segments, "pid", {})
    except (AGCError, OSError) as error:
        sys.exit(f"cost_bound: {error}")
    floor = np.array([target_floor(s.target)[0] for s in segments])
    noise = shares["floor"] + shares["propagated"]
    pid_total = np.array([r["total_cost"] for r in pid])
    print(
        f"{len(segments)} segments: PID {pid_total.mean():.2f}; reference {np.mean(noise + floor):.2f} = noise share "
        f"{noise.mean():.2f} (floor {shares['floor'].mean():.2f}, propagated {shares['propagated'].mean():.2f}) + "
        f"target floor {floor.mean():.2f}"
    )
    for path, costs in files.items():
        kept = [i for i, name in enumerate(names) if name in costs]
        total, reference = np.array([costs[names[i]] for i in kept]), noise[kept] + floor[kept]
        s = gap_summary(total, noise[kept], floor[kept])
        print(
            f"{path} ({len(kept)} segments): {total.mean():.2f} against the reference's {reference.mean():.2f} "
            f"and the PID's {pid_total[kept].mean():.2f}; gap {s['gap']:.2f} = {s['per_noise']:.3f} x noise share + "
            f"{s['per_floor']:.3f} x target floor + {s['constant']:.2f} (least squares); the worst tenth of the segments "
            f"hold {s['worst_tenth']:.2f} of it; {s['below']} below the reference"
        )


if __name__ == "__main__":
    main()
