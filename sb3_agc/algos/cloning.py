"""Behaviour cloning of the PID before RL: a warm start for any SB3 policy (PPO's, SAC's, TD3's, residual or not)."""

from collections.abc import Callable

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment


def pid_rollouts(model: PhysicsModel, segments: list[Segment], warmup_steers: bool = False) -> tuple[np.ndarray, np.ndarray]:
    """The observations and PID actions of whole PID-driven episodes on ``segments`` (their rows count on ``model``).

    :param warmup_steers: the observations hold the estimated warm-up steers (:meth:`ControlTask.start`)
    :return: observations ``[n, OBS_SIZE]`` and the PID's actions ``[n]``
    """
    task = ControlTask.start(model, segments, warmup_steers=warmup_steers)
    obs, expert = [], []
    while not task.done:
        obs.append(task.observe())
        expert.append(task.expert_action())
        task.step(expert[-1])
    return np.concatenate(obs), np.concatenate(expert)


def clone_pid(
    learner: BaseAlgorithm,
    obs: np.ndarray,
    expert: np.ndarray,
    epochs: int,
    batch_size: int = 256,
    normalize: Callable[[np.ndarray], np.ndarray] | None = None,
) -> float:
    """Fit the policy's deterministic action to the PID's by MSE, ``epochs`` shuffled passes over the data, with the
    actor's own optimizer; returns the last pass's mean loss. The targets are clipped to the action space (and scaled
    to [-1, 1] for a squashing policy, as SAC's and TD3's act). TD3's target actor is synced afterwards.

    :param learner: the SB3 model whose policy is trained
    :param obs: observations from :func:`pid_rollouts`
    :param expert: the PID's actions on them
    :param epochs: passes over the data
    :param batch_size: minibatch size
    :param normalize: what the policy's observations pass through first (a VecNormalize's ``normalize_obs``)
    """
    policy = learner.policy
    space = learner.action_space
    target = np.clip(expert, space.low, space.high)[:, None].astype(np.float32)
    if policy.squash_output:
        target = policy.scale_action(target)
    x = th.as_tensor(normalize(obs) if normalize else obs, dtype=th.float32, device=learner.device)
    y = th.as_tensor(target, device=learner.device)
    optimizer = getattr(policy, "actor", policy).optimizer
    policy.set_training_mode(True)
    generator = np.random.default_rng(learner.seed)
    losses: list[float] = []
    for _ in range(epochs):
        losses = []
        for rows in np.array_split(generator.permutation(len(x)), max(1, len(x) // batch_size)):
            loss = th.nn.functional.mse_loss(policy._predict(x[rows], deterministic=True), y[rows])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            losses.append(loss.item())
    policy.set_training_mode(False)
    if hasattr(policy, "actor_target"):
        policy.actor_target.load_state_dict(policy.actor.state_dict())
    return float(np.mean(losses)) if losses else 0.0
