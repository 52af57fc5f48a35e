"""The search as a data collector: episodes of guided MCTS over a batch of segments, stored as distillation targets."""

from dataclasses import dataclass

import numpy as np

from sb3_agc.envs.task import ControlTask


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


def search_step(task: ControlTask, search) -> tuple[SearchBatch, np.ndarray]:
    """Search every row of ``task``, play the chosen actions, and return the distillation targets and the rewards."""
    obs = task.observe()
    result = search.search(task)
    batch = SearchBatch(
        obs,
        np.nan_to_num(result.actions).astype(np.float32),
        result.target.astype(np.float32),
        result.value.astype(np.float32),
    )
    return batch, task.step(result.action)
