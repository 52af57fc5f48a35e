"""The search as a controller: plan from the current state at every control step and play the chosen action."""

import numpy as np

from sb3_agc.controllers import OFFICIAL_GAINS, BatchPID
from sb3_agc.envs.task import ControlTask
from sb3_agc.search.config import SearchConfig
from sb3_agc.search.mcts import GuidedMCTS, PolicyFn, SearchResult, ValueFn
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTROL_START_IDX


class Planner:
    """A batched controller over ``sim``'s rows that runs :class:`GuidedMCTS` at each control step.

    It keeps the PID prior's state from the official ``update`` calls (warm-up included), so searches start from the
    same prior the environment has. Searches branch the simulator and never touch its rows or streams.

    :param sim: the batch it controls
    :param config: the search settings
    :param policy: see :class:`GuidedMCTS`
    :param value: see :class:`GuidedMCTS`
    """

    def __init__(self, sim: BatchSim, config: SearchConfig, policy: PolicyFn | None = None, value: ValueFn | None = None):
        self.sim = sim
        self.pid = BatchPID.zeros(len(sim), OFFICIAL_GAINS)
        self.search = GuidedMCTS(config, policy, value)
        self.last: SearchResult | None = None

    def update(self, target_lataccel, current_lataccel, state=None, future_plan=None) -> np.ndarray:
        if self.sim.t >= CONTROL_START_IDX:
            self.last = self.search.search(ControlTask(self.sim, self.pid))
            action = self.last.action
        else:
            action = self.pid.peek(target_lataccel, current_lataccel)
        self.pid.update(target_lataccel, current_lataccel)
        return action
