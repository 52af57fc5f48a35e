"""Whether the search's expected-value paths are biased against the sampled plant they stand for.

    python bench/model_bias.py [--data DIR] [--num-segs N] [--every 10] [--horizon 12] [--samples 64] [--kick K --hold N]

Along the PID's run on the sampled plant, every ``--every`` control steps, the script steps one expected-value branch
(nearest tokens, as the planner's branches step) with the PID's closed loop for ``--horizon`` steps, then replays
those actions open loop on ``--samples`` sampled branches of the same state, and compares the expected-value path with
the sampled branches' mean, per step ahead: the mean and rms of the difference, the sampled mean's own standard error,
the branches' spread, and the rms the difference keeps beyond the standard error (its bias, sqrt(rms^2 - se^2)).

With ``--kick K``, the same states are probed for the plant's answer to a steer change instead of its level: the
actions plus ``K`` over their first ``--hold`` steps are replayed on the expected-value branch and on the sampled
branches, each sampled branch drawing the same token uniforms with and without the kick (common random numbers), and
the statistics are those of the kicked paths minus the unkicked ones; beside them, per step ahead, the mean answer on
each plant and the slope of the sampled mean answer on the expected-value one over the states (1: the planner's model
answers a plan as the sampled plant does on average, state by state).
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


def response_stats(expected: np.ndarray, sampled: np.ndarray) -> dict[str, np.ndarray]:
    """Per step ahead, the mean answer to a kick on each plant and the slope of the sampled one on the expected one.

    :param expected: the expected-value branch's answers (kicked minus unkicked paths), ``[states, horizon]``
    :param sampled: the sampled branches' answers, ``[states, horizon, samples]``
    """
    answer = sampled.mean(axis=2)
    return {
        "expected": expected.mean(axis=0),
        "sampled": answer.mean(axis=0),
        "slope": np.sum(answer * expected, axis=0) / np.sum(expected**2, axis=0),
    }


def replay(task: ControlTask, actions: list[np.ndarray], samples: int, rng, uniforms=None, expected: bool = False):
    """The paths of ``actions`` played open loop from ``task``'s state: ``[rows, horizon]`` on one expected-value
    branch, or ``[rows, horizon, samples]`` on sampled branches (their token draws ``uniforms[step]`` when given)."""
    rows = np.arange(len(task))
    many = rows if expected else np.repeat(rows, samples)
    branch = task.branch(many, rng, expected=True, nearest=True) if expected else task.branch(many, rng)
    paths = []
    for k, action in enumerate(actions):
        branch.step(action[many], None if uniforms is None else uniforms[k])
        paths.append(branch.sim.current.copy() if expected else branch.sim.current.reshape(len(task), samples))
    return np.stack(paths, axis=1)


def probe(
    task: ControlTask, horizon: int, samples: int, rng: np.random.Generator, kick: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The expected-value paths ``[rows, horizon]`` and sampled paths ``[rows, horizon, samples]`` from ``task``'s
    state, or with ``kick`` (``[horizon]``, added to the actions) the kicked paths minus the unkicked ones."""
    mean = task.branch(np.arange(len(task)), rng, expected=True, nearest=True)
    actions, expected = [], []
    for _ in range(horizon):
        actions.append(mean.expert_action())
        mean.step(actions[-1])
        expected.append(mean.sim.current.copy())
    expected = np.stack(expected, axis=1)
    uniforms = None if kick is None else rng.random((horizon, len(task) * samples))
    sampled = replay(task, actions, samples, rng, uniforms)
    if kick is None:
        return expected, sampled
    kicked = [action + k for action, k in zip(actions, kick, strict=True)]
    return replay(task, kicked, samples, rng, expected=True) - expected, replay(task, kicked, samples, rng, uniforms) - sampled


def main() -> None:
    parser = planner_parser(__doc__, "pid")
    parser.add_argument("--every", type=int, default=10, help="control steps between probed states")
    parser.add_argument("--horizon", type=int, default=12)
    parser.add_argument("--samples", type=int, default=64)
    parser.add_argument("--kick", type=float, default=0.0, help="probe the answer to this steer change (0: the level)")
    parser.add_argument("--hold", type=int, default=5, help="the steps the kick is held for")
    args = parser.parse_args()
    if args.method != "pid" or args.set:
        sys.exit("model_bias: it probes the PID's closed loop; --method and --set do not apply")
    if args.every < 1 or args.horizon < 1 or args.samples < 2:
        sys.exit("model_bias: --every and --horizon must be at least 1 and --samples at least 2")
    if args.kick and not 1 <= args.hold <= args.horizon:
        sys.exit("model_bias: --hold must be between 1 and --horizon")
    model, segments, _ = resolve(args)
    task = ControlTask.start(model, [as_segment(s) for s in segments])
    rng = np.random.default_rng(0)
    kick = np.where(np.arange(args.horizon) < args.hold, args.kick, 0.0) if args.kick else None
    expected, sampled = [], []
    start = task.sim.t
    while task.sim.t < COST_END_IDX - args.horizon:
        if (task.sim.t - start) % args.every == args.every - 1:
            e, s = probe(task, args.horizon, args.samples, rng, kick)
            expected.append(e)
            sampled.append(s)
        task.step(task.expert_action())
    expected, sampled = np.concatenate(expected), np.concatenate(sampled)
    stats = bias_stats(expected, sampled) | (response_stats(expected, sampled) if args.kick else {})
    what = f", the answer to a kick of {args.kick} held {args.hold} steps" if args.kick else ""
    print(f"{len(expected)} states on {len(segments)} segments, {args.samples} sampled branches each{what}")
    for name, values in stats.items():
        print(f"{name:>8} " + " ".join(f"{v:7.4f}" for v in values))


if __name__ == "__main__":
    main()
