"""Costs of trained models and planners on fixed segments, in bounded batches."""

from collections.abc import Callable, Sequence
from pathlib import Path

import numpy as np
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_agc.envs.controller import PolicyController
from sb3_agc.search import Planner, SearchConfig
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import Segment


def policy_function(model: BaseAlgorithm) -> Callable[[np.ndarray], np.ndarray]:
    """The model's deterministic action for a batch of observations, as a flat float64 array."""

    def act(obs: np.ndarray) -> np.ndarray:
        actions, _ = model.predict(obs, deterministic=True)
        return np.asarray(actions, dtype=np.float64).reshape(len(obs))

    return act


def evaluate_model(
    model: BaseAlgorithm,
    physics: PhysicsModel,
    segments: Sequence[Path | Segment],
    search: SearchConfig | None = None,
    batch_size: int = 256,
    on_step: Callable[[int], None] | None = None,
) -> list[dict]:
    """Official costs of a trained model's policy alone, or, with ``search``, of a planner using it as the prior."""
    act = policy_function(model)
    if search is None:
        factory = lambda sim: PolicyController(sim, act)  # noqa: E731
    else:
        value = getattr(model, "policy_value", None)
        factory = lambda sim: Planner(sim, search, policy=act, value=value)  # noqa: E731
    return evaluate(physics, segments, factory, batch_size, on_step=on_step)
