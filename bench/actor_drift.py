"""How far a trained policy's steer is from the PID's, and how much it changes from one control step to the next.

    python bench/actor_drift.py MODEL.zip [MODEL.zip ...] [--data DIR] [--num-segs 8] [--model ONNX] [--algo SAC]

For each saved baseline model (PPO, SAC or TD3; its algorithm read off its path, or ``--algo``), on the segments of
``--data``: on the PID's own closed loop, the rms of the policy's deterministic action minus the PID's (both within
the steer range) and the share of its actions at the steer limit; then in the policy's own closed loop, its official
total and jerk costs and the rms of its steer change per control step, with the PID's own beside it. A model's
observations go through the VecNormalize statistics saved beside it, as ``agc-zoo eval`` plays it.

The SAC ladder's stage ends (``zoo_results/README.md``) are in git history; each stage's model is read back with
``git show COMMIT:zoo_results/models/SAC/residual-10x/in-progress/TinyPhysics-v0.zip > DIR/TinyPhysics-v0.zip``, and
``TinyPhysics-v0/vecnormalize.pkl`` likewise into ``DIR/TinyPhysics-v0/``.
"""

import argparse
import json
import sys
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np

from sb3_agc.algos.cloning import pid_rollouts
from sb3_agc.controllers import controller_factory
from sb3_agc.envs.controller import PolicyController
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX, STEER_RANGE
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import Segment, as_segment
from sb3_agc.zoo.baselines import saved_normalization
from sb3_agc.zoo.evaluation import load_trained, policy_function, shows_warmup_steers


def steer_change(physics: PhysicsModel, segments: list[Segment], make_controller: Callable) -> tuple[list[dict], float]:
    """A controller's official costs per segment and the rms of its steer change per control step."""
    sims = []
    results = evaluate(physics, segments, make_controller, on_batch=lambda _, sim: sims.append(sim))
    steers = np.concatenate([sim.action[:, CONTROL_START_IDX:COST_END_IDX] for sim in sims])
    return results, float(np.sqrt(np.mean(np.diff(steers, axis=1) ** 2)))


def drift(physics: PhysicsModel, segments: list[Segment], act: Callable) -> dict[str, float]:
    """The figures above for the policy ``act`` (observations to actions, without warm-up steer estimates)."""
    obs, expert = pid_rollouts(physics, segments)
    action = act(obs)
    results, change = steer_change(physics, segments, lambda sim: PolicyController(sim, act))
    return {
        "rms_from_pid": float(np.sqrt(np.mean((action - np.clip(expert, *STEER_RANGE)) ** 2))),
        "at_limit": float(np.mean(np.abs(action) >= STEER_RANGE[1] - 1e-6)),
        "total_cost": float(np.mean([r["total_cost"] for r in results])),
        "jerk_cost": float(np.mean([r["jerk_cost"] for r in results])),
        "steer_change": change,
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("models", nargs="+", type=Path)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=8)
    parser.add_argument("--algo")
    args = parser.parse_args()
    try:
        physics = PhysicsModel(resolve_model(args.model))
        segments = [as_segment(s) for s in resolve_segments(args.data, args.num_segs)]
        pid, pid_change = steer_change(physics, segments, controller_factory("pid"))
        total, jerk = (np.mean([r[key] for r in pid]) for key in ("total_cost", "jerk_cost"))
        print(f"{len(segments)} segments; the PID: total {total:.2f}, jerk {jerk:.2f}, rms steer change {pid_change:.4f}")
        print("env steps | rms(policy - PID) on the PID's states | at the limit | total | jerk | rms steer change")
        for path in args.models:
            learner = load_trained(path, args.algo)
            steps = json.loads(zipfile.ZipFile(path).read("data"))["num_timesteps"]
            if shows_warmup_steers(learner):  # the PID's states are observed as the baselines see them
                raise AGCError(f"{path}: trained on warm-up steer estimates; this bench reads PPO, SAC and TD3 models")
            d = drift(physics, segments, policy_function(learner, saved_normalization(path)))
            print(
                f"{steps:,} | {d['rms_from_pid']:.3f} | {d['at_limit']:.3f} | {d['total_cost']:.2f} | {d['jerk_cost']:.2f}"
                f" | {d['steer_change']:.4f}",
                flush=True,
            )
    except AGCError as e:
        sys.exit(f"actor_drift: {e}")


if __name__ == "__main__":
    main()
