"""Controllers that act on the env's observation: a base that keeps the PID prior's state, and a policy controller."""

from collections.abc import Callable

import numpy as np

from sb3_agc.controllers import OFFICIAL_GAINS, BatchPID
from sb3_agc.envs.task import ControlTask, warmup_estimates
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTROL_START_IDX


class TaskController:
    """A batched controller over ``sim``'s rows that decides from a :class:`ControlTask` view of the current state.

    It keeps the PID prior's state from the official ``update`` calls, warm-up included, so the observation's PID
    terms and the expert action equal the environment's. Subclasses implement :meth:`act`.

    :param sim: the batch it controls
    :param warmup_steers: its observations show estimated warm-up steers (:class:`ControlTask`'s ``warmup``), read
        off what the first control step shows
    """

    def __init__(self, sim: BatchSim, warmup_steers: bool = False):
        self.sim = sim
        self.pid = BatchPID.zeros(len(sim), OFFICIAL_GAINS)
        self.warmup_steers = warmup_steers
        self.warmup: np.ndarray | None = None

    def act(self, task: ControlTask) -> np.ndarray:
        raise NotImplementedError

    def update(self, target_lataccel, current_lataccel, state=None, future_plan=None) -> np.ndarray:
        if self.sim.t >= CONTROL_START_IDX:
            if self.warmup_steers and self.warmup is None:
                self.warmup = warmup_estimates(self.sim)
            action = self.act(ControlTask(self.sim, self.pid, self.warmup))
        else:
            action = self.pid.peek(target_lataccel, current_lataccel)
        self.pid.update(target_lataccel, current_lataccel)
        return action


class PolicyController(TaskController):
    """Plays ``policy(observations) -> actions`` on every control step.

    :param sim: the batch it controls
    :param policy: maps ``[rows, 304]`` observations to ``rows`` actions
    :param warmup_steers: see :class:`TaskController`
    """

    def __init__(self, sim: BatchSim, policy: Callable[[np.ndarray], np.ndarray], warmup_steers: bool = False):
        super().__init__(sim, warmup_steers)
        self.policy = policy

    def act(self, task: ControlTask) -> np.ndarray:
        return np.asarray(self.policy(task.observe()), dtype=np.float64).reshape(len(task))
