"""The control task over a batch of segments: warm-up, observations, per-step rewards and the PID prior.

Observation layout (304 float32 values, the paper's size), at control step ``t``:

====================  =====  ================================================================
slice                 size   content
====================  =====  ================================================================
0                     1      target lateral acceleration at ``t``
1                     1      current lateral acceleration (the result of step ``t - 1``)
2                     1      v_ego at ``t`` / 30
3                     1      a_ego at ``t``
4                     1      roll lateral acceleration at ``t``
5:54                  49     future target, rows ``t+1 .. t+49`` (repeating the last row past the end)
54:103                49     future roll lateral acceleration
103:152               49     future v_ego / 30
152:201               49     future a_ego
201:251               50     the last 50 steer actions, oldest first
251:301               50     the last 50 lateral accelerations, oldest first
301                   1      PID error ``target - current``
302                   1      PID integral including this step's error, / 10
303                   1      PID previous error
====================  =====  ================================================================

Lateral accelerations are in m/s^2 (mostly within +-3), steer within +-2; speed is scaled to about [0, 1.3] and the
integral by 1/10, so that all features are of order one. The PID action is linear in the last three features.
"""

import numpy as np

from sb3_agc.controllers import OFFICIAL_GAINS, BatchPID
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX, FUTURE_PLAN_STEPS
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment, SegmentBatch

HISTORY = 50
OBS_SIZE = 5 + 4 * (FUTURE_PLAN_STEPS - 1) + 2 * HISTORY + 3
V_SCALE = 1 / 30
INTEGRAL_SCALE = 1 / 10
EPISODE_STEPS = COST_END_IDX - CONTROL_START_IDX


class ControlTask:
    """Segments simulated in lockstep from the first control step, with the PID prior kept up to date.

    The PID is updated on every step, warm-up included, exactly as the official simulator calls its controller, so
    :meth:`expert_action` is the official PID's action whatever actions were played.

    :param sim: a batch at step CONTEXT_LENGTH, or further on for a branch
    :param pid: the PID state of each row
    """

    def __init__(self, sim: BatchSim, pid: BatchPID):
        self.sim = sim
        self.pid = pid
        while self.sim.t < CONTROL_START_IDX:
            self.step(self.pid.peek(*self.errors_inputs()))

    @classmethod
    def start(cls, model: PhysicsModel, segments: list[Segment], gains=OFFICIAL_GAINS) -> "ControlTask":
        """A task at the first control step of each segment (the warm-up simulated)."""
        return cls(BatchSim(model, SegmentBatch.stack(segments)), BatchPID.zeros(len(segments), gains))

    def __len__(self) -> int:
        return len(self.sim)

    @property
    def done(self) -> bool:
        return self.sim.t >= COST_END_IDX

    def errors_inputs(self) -> tuple[np.ndarray, np.ndarray]:
        return self.sim.target_at(self.sim.t), self.sim.current

    def expert_action(self) -> np.ndarray:
        """The PID prior's action for each row's current state."""
        return self.pid.peek(*self.errors_inputs())

    def observe(self) -> np.ndarray:
        t, s, d, sim = self.sim.t, self.sim.seg, self.sim.data, self.sim
        target, current = self.errors_inputs()
        error = target - current
        future = slice(t + 1, t + FUTURE_PLAN_STEPS)
        past = slice(t - HISTORY, t)
        parts = [
            target[:, None],
            current[:, None],
            d.v_ego[s, t, None] * V_SCALE,
            d.a_ego[s, t, None],
            d.roll_lataccel[s, t, None],
            d.target[s, future],
            d.roll_lataccel[s, future],
            d.v_ego[s, future] * V_SCALE,
            d.a_ego[s, future],
            sim.action[:, past],
            sim.lataccel[:, past],
            error[:, None],
            (self.pid.integral + error)[:, None] * INTEGRAL_SCALE,
            self.pid.prev_error[:, None],
        ]
        return np.concatenate(parts, axis=1).astype(np.float32)

    def step(self, action: np.ndarray, uniforms: np.ndarray | None = None) -> np.ndarray:
        """Play one action per row; returns each row's reward, minus its share of the official total cost.

        :param uniforms: the token draws, see :meth:`BatchSim.step`
        """
        t = self.sim.t
        self.pid.update(*self.errors_inputs())
        self.sim.step(np.asarray(action, dtype=np.float64).reshape(len(self)), uniforms)
        return -self.sim.step_cost(t)

    def branch(self, rows: np.ndarray, rng: np.random.Generator) -> "ControlTask":
        """Copies of the chosen rows (repeats allowed) that draw from ``rng``; see :meth:`BatchSim.branch`."""
        return ControlTask(self.sim.branch(rows, rng), self.pid.take(rows))
