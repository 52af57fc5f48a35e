"""Distil a saved AlphaGoControl checkpoint's searched states again, into other students, and score them.

    python bench/distillation.py CHECKPOINT.zip [--data DIR] [--num-segs N] [--per-iteration K]
        [--student 'ARCH;EPOCHS;LR;L2[;NOISE[;RIDGE]]' ...] [--ridge LAMBDA ...]

The checkpoint is one that ``agc-zoo train AlphaGoControl --save-freq`` wrote, with its replay buffer beside it
(``rl_model_replay_buffer_<steps>_steps.pkl``). Each ``--student`` is a fresh policy of that checkpoint's class and
hyperparameters with ``net_arch=ARCH`` (a Python expression, e.g. ``"dict(pi=[], vf=[256, 256])"``), trained by the
algorithm's own ``train()`` as the run would have trained it: the buffer revealed ``K`` states at a time (the run's
iterations), ``EPOCHS`` passes after each, with ``feature_noise=NOISE`` (default 0) annealed as in a run that ends
with the buffer, and with ``RIDGE`` given, ``actor_solve`` with that ridge (the actor's last layer solved in closed
form after each iteration). Each ``--ridge LAMBDA`` is the linear actor solved in closed form alone (no gradient steps):
``--student 'dict(pi=[], vf=[256, 256]);0;0.001;0.0001;0;LAMBDA'``, the least-squares fit of the search's played action
(the softmax(Q / tau)-weighted root action) minus the PID's, ridge ``LAMBDA`` on standardised features.
Every student is scored with the policy alone on the last ``N`` segments of ``--data`` (training segments the run is
unlikely to have drawn; tune here, not on the evaluation set), beside the PID on the same segments.
"""

import argparse
import copy
from pathlib import Path

import numpy as np
import torch as th
from stable_baselines3.common.logger import configure

from sb3_agc.algos import AlphaGoControl
from sb3_agc.algos.alphago_control.policies import pid_action
from sb3_agc.envs.controller import PolicyController
from sb3_agc.sim.assets import resolve_model
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate


def pid(obs: np.ndarray) -> np.ndarray:
    return pid_action(th.as_tensor(obs, dtype=th.float32)).numpy()[:, 0].astype(np.float64)


def student(checkpoint: Path, buffer, spec: str, per_iteration: int):
    arch, epochs, lr, l2, noise, ridge = (spec.split(";") + ["0", ""])[:6]
    algo = AlphaGoControl.load(checkpoint, device="cpu")
    algo.feature_noise = float(noise)
    algo.actor_solve, algo.ridge = bool(ridge), float(ridge or 0)
    algo.policy_kwargs["net_arch"] = eval(arch, {"dict": dict})  # noqa: S307 (a command-line expression, as rl-zoo3's)
    algo.learning_rate, algo.l2_coef, algo.n_epochs = float(lr), float(l2), int(epochs)
    algo._setup_model()  # a fresh policy and optimizer of the new shape
    algo.set_logger(configure(None, []))
    for size in range(per_iteration, len(buffer) + per_iteration, per_iteration):
        algo._current_progress_remaining = 1 - min(size, len(buffer)) / len(buffer)  # as the run's train() saw it
        algo.replay_buffer = copy.copy(buffer)
        algo.replay_buffer.size = min(size, len(buffer))
        algo.train()
    return algo.policy_mean


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("checkpoint", type=Path)
    parser.add_argument("--data", default="../shared/data/train")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=20)
    parser.add_argument("--per-iteration", type=int, default=1600, help="states the run searched per iteration")
    parser.add_argument("--student", action="append", default=[], help="'ARCH;EPOCHS;LR;L2[;NOISE[;RIDGE]]'")
    parser.add_argument("--ridge", action="append", default=[], type=float)
    args = parser.parse_args()
    steps = args.checkpoint.stem.removeprefix("rl_model_")
    buffer_path = args.checkpoint.with_name(f"rl_model_replay_buffer_{steps}.pkl")
    if not args.checkpoint.is_file() or not buffer_path.is_file():
        raise SystemExit(f"distillation.py: needs {args.checkpoint} and its replay buffer {buffer_path.name} beside it")
    algo = AlphaGoControl.load(args.checkpoint, device="cpu")
    algo.load_replay_buffer(buffer_path)
    buffer = algo.replay_buffer
    model = PhysicsModel(resolve_model(args.model))
    segments = sorted(Path(args.data).glob("*.csv"))[-args.num_segs :]

    def score(policy) -> float:
        return float(np.mean([r["total_cost"] for r in evaluate(model, segments, lambda sim: PolicyController(sim, policy))]))

    print(f"{len(buffer)} searched states; {len(segments)} segments of {args.data} from {segments[0].stem}")
    print(f"pid: {score(pid):.2f}", flush=True)
    print(f"the checkpoint's own policy: {score(algo.policy_mean):.2f}", flush=True)
    for spec in args.student + [f"dict(pi=[], vf=[256, 256]);0;0.001;0.0001;0;{lam}" for lam in args.ridge]:
        print(f"student {spec}: {score(student(args.checkpoint, buffer, spec, args.per_iteration)):.2f}", flush=True)


if __name__ == "__main__":
    main()
