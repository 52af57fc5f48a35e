"""Whether the search's expected-value paths are biased against the sampled plant they stand for.

    python bench/model_bias.py [--data DIR] [--num-segs N] [--every 10] [--horizon 12] [--samples 64]

Along the PID's run on the sampled plant, every ``--every`` control steps, the script steps one expected-value branch
(nearest tokens, as the planner's branches step) with the PID's closed loop for ``--horizon`` steps, then replays
those actions open loop on ``--samples`` sampled branches of the same state, and compares the expected-value path with
the sampled branches' mean, per step ahead: the mean and rms of the difference, the sampled mean's own standard error,
the branches' spread, and the rms the difference keeps beyond the standard error (its bias, sqrt(rms^2 - se^2)).
"""

import sys
from pathlib import Path

import numpy as np

from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.constants import COST_END_IDX
from sb3_agc.sim.segments import as_segment

sys.path.insert(0, str(Path(__file__).parent))  # the sibling module with the shared options
from options import planner_parser, resolve  # noqa: E402


def bias_stats(expected: np.ndarray, sampled: np.ndarray) -> dict[str, np.ndarray]:
    """Per step ahead, the statistics above from the probed states' paths.

    :param expected: the expected-value paths, ``[states, horizon]``
    :param sampled: the sampled branches' paths, ``[states, horizon, samples]``
    """
    diff = sampled.mean(axis=2) - expected
    rms = np.sqrt(np.mean(diff**2, axis=0))
    spread = np.sqrt(np.mean(sampled.var(axis=2, ddof=1), axis=0))
    se = spread / np.sqrt(sampled.shape[2])
    return {
        "mean": diff.mean(axis=0),
        "rms": rms,
        "se": se,
        "spread": spread,
        "bias": np.sqrt(np.maximum(rms**2 - se**2, 0.0)),
    }


def probe(task: ControlTask, horizon: int, samples: int, rng: np.random.Generator) -> tuple[np.ndarray, np.ndarray]:
    """The expected-value paths ``[rows, horizon]`` and sampled paths ``[rows, horizon, samples]`` from ``task``'s state."""
    rows = np.arange(len(task))
    mean = task.branch(rows, rng, expected=True, nearest=True)
    actions, expected = [], []
    for _ in range(horizon):
        actions.append(mean.expert_action())
        mean.step(actions[-1])
        expected.append(mean.sim.current.copy())
    many = np.repeat(rows, samples)
    sampled = task.branch(many, rng)
    paths = []
    for action in actions:
        sampled.step(action[many])
        paths.append(sampled.sim.current.reshape(len(task), samples))
    return np.stack(expected, axis=1), np.stack(paths, axis=1)


def main() -> None:
    parser = planner_parser(__doc__, "pid")
    parser.add_argument("--every", type=int, default=10, help="control steps between probed states")
    parser.add_argument("--horizon", type=int, default=12)
    parser.add_argument("--samples", type=int, default=64)
    args = parser.parse_args()
    if args.method != "pid" or args.set:
        sys.exit("model_bias: it probes the PID's closed loop; --method and --set do not apply")
    if args.every < 1 or args.horizon < 1 or args.samples < 2:
        sys.exit("model_bias: --every and --horizon must be at least 1 and --samples at least 2")
    model, segments, _ = resolve(args)
    task = ControlTask.start(model, [as_segment(s) for s in segments])
    rng = np.random.default_rng(0)
    expected, sampled = [], []
    start = task.sim.t
    while task.sim.t < COST_END_IDX - args.horizon:
        if (task.sim.t - start) % args.every == args.every - 1:
            e, s = probe(task, args.horizon, args.samples, rng)
            expected.append(e)
            sampled.append(s)
        task.step(task.expert_action())
    stats = bias_stats(np.concatenate(expected), np.concatenate(sampled))
    print(f"{sum(len(e) for e in expected)} states on {len(segments)} segments, {args.samples} sampled branches each")
    for name, values in stats.items():
        print(f"{name:>7} " + " ".join(f"{v:7.4f}" for v in values))


if __name__ == "__main__":
    main()
