"""The search as a controller: plan from the current state at every control step and play the chosen action."""

import numpy as np

from sb3_agc.envs.controller import TaskController
from sb3_agc.envs.task import ControlTask
from sb3_agc.search.config import SearchConfig
from sb3_agc.search.mcts import GuidedMCTS, PolicyFn, SearchResult, ValueFn
from sb3_agc.sim.batch import BatchSim


class Planner(TaskController):
    """Runs :class:`GuidedMCTS` from the current state of all rows at each control step. Searches branch the
    simulator and never touch its rows or streams.

    :param sim: the batch it controls
    :param config: the search settings
    :param policy: see :class:`GuidedMCTS`
    :param value: see :class:`GuidedMCTS`
    :param warmup_steers: the observations that ``policy`` and ``value`` read show estimated warm-up steers (a model
        trained so, see :class:`~sb3_agc.envs.controller.TaskController`)
    """

    def __init__(
        self,
        sim: BatchSim,
        config: SearchConfig,
        policy: PolicyFn | None = None,
        value: ValueFn | None = None,
        warmup_steers: bool = False,
    ):
        super().__init__(sim, warmup_steers)
        self.search = GuidedMCTS(config, policy, value)
        self.last: SearchResult | None = None

    def act(self, task: ControlTask) -> np.ndarray:
        self.last = self.search.search(task)
        return self.last.action
