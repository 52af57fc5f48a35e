"""The search as a data collector: episodes of guided MCTS over a batch of segments, stored as distillation targets."""

from collections.abc import Iterator
from dataclasses import dataclass

import numpy as np
import torch as th
from stable_baselines3.common.policies import ActorCriticPolicy

from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment


@dataclass
class SearchBatch:
    """Distillation data from searched states.

    :param obs: observations ``[n, 304]``
    :param actions: the root actions ``[n, M]`` (0 where not expanded)
    :param target: softmax(Q / tau) over them ``[n, M]`` (0 where unvisited)
    :param value: the return target z ``[n]``
    """

    obs: np.ndarray
    actions: np.ndarray
    target: np.ndarray
    value: np.ndarray

    def __len__(self) -> int:
        return len(self.obs)


class ReplayBuffer:
    """A ring of the last ``capacity`` searched states.

    :param capacity: maximum number of states kept
    :param obs_size: observation length
    :param width: root actions per state
    """

    def __init__(self, capacity: int, obs_size: int, width: int):
        self.capacity = capacity
        self.data = SearchBatch(
            np.zeros((capacity, obs_size), np.float32),
            np.zeros((capacity, width), np.float32),
            np.zeros((capacity, width), np.float32),
            np.zeros(capacity, np.float32),
        )
        self.size = 0
        self.pos = 0

    def __len__(self) -> int:
        return self.size

    def add(self, batch: SearchBatch) -> None:
        rows = (self.pos + np.arange(len(batch))) % self.capacity
        for field in ("obs", "actions", "target", "value"):
            getattr(self.data, field)[rows] = getattr(batch, field)
        self.pos = int((self.pos + len(batch)) % self.capacity)
        self.size = min(self.capacity, self.size + len(batch))

    def sample(self, rng: np.random.Generator, n: int) -> SearchBatch:
        rows = rng.integers(self.size, size=min(n, self.size))
        return SearchBatch(*(getattr(self.data, f)[rows] for f in ("obs", "actions", "target", "value")))


def search_step(task: ControlTask, search, student=None, played: np.ndarray | None = None) -> tuple[SearchBatch, np.ndarray]:
    """Search every row of ``task``, play the chosen actions, and return the distillation targets and the rewards.

    :param student: a policy's mean action (observations -> actions); the rows in ``played`` play it instead of the
        search's choice, so that the search labels the states the student itself reaches (DAgger)
    :param played: which rows play ``student``
    """
    obs = task.observe()
    result = search.search(task)
    action = result.action if student is None or not played.any() else np.where(played, student(obs), result.action)
    batch = SearchBatch(
        obs,
        np.nan_to_num(result.actions).astype(np.float32),
        result.target.astype(np.float32),
        result.value.astype(np.float32),
    )
    return batch, task.step(action)


Steps = Iterator[tuple[SearchBatch, np.ndarray]]


def search_episode(
    model: PhysicsModel,
    segments: list[Segment],
    search,
    steps: int,
    student=None,
    played: np.ndarray | None = None,
    warmup_steers: bool = False,
) -> Steps:
    """``steps`` control steps of search over ``segments`` from their first control step, one :func:`search_step`
    (the distillation targets and the rewards) at a time; ``student`` and ``played`` as there.

    :param warmup_steers: the observations show estimated warm-up steers (:class:`ControlTask`'s ``warmup``)
    """
    task = ControlTask.start(model, segments, warmup_steers=warmup_steers)
    for _ in range(steps):
        yield search_step(task, search, student, played)


def policy_mean(policy: ActorCriticPolicy, obs: np.ndarray) -> np.ndarray:
    """The policy's deterministic action for each observation, as a flat float64 array (for the search)."""
    with th.no_grad():
        actions = policy._predict(th.as_tensor(obs, device=policy.device), deterministic=True)
    return actions.cpu().numpy().reshape(len(obs)).astype(np.float64)


def policy_value(policy: ActorCriticPolicy, obs: np.ndarray) -> np.ndarray:
    """The policy's value estimate for each observation, as a flat float64 array (for the search)."""
    with th.no_grad():
        values = policy.predict_values(th.as_tensor(obs, device=policy.device))
    return values.cpu().numpy().reshape(len(obs)).astype(np.float64)
