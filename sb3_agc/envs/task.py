"""The control task over a batch of segments: warm-up, observations, per-step rewards and the PID prior.

The observation's layout is documented in :mod:`sb3_agc.envs.features`.
"""

import numpy as np

from sb3_agc.controllers import OFFICIAL_GAINS, BatchPID
from sb3_agc.envs.features import HISTORY, observation
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX, FUTURE_PLAN_STEPS
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment, SegmentBatch
from sb3_agc.sim.warmup import shipped

EPISODE_STEPS = COST_END_IDX - CONTROL_START_IDX
WARMUP_SHOWN = np.arange(CONTROL_START_IDX - HISTORY, CONTROL_START_IDX)  # the warm-up steps an observation's history holds


def warmup_estimates(sim: BatchSim) -> np.ndarray:
    """The estimated warm-up steers of steps ``WARMUP_SHOWN`` for each row of ``sim`` (:mod:`sb3_agc.sim.warmup`:
    read off the shown lateral accelerations and states, never a steer), ``[rows, HISTORY]``."""
    return shipped()(sim.data, sim.seg, WARMUP_SHOWN)


class ControlTask:
    """Segments simulated in lockstep from the first control step, with the PID prior kept up to date.

    The PID is updated on every step, warm-up included, exactly as the official simulator calls its controller, so
    :meth:`expert_action` is the official PID's action whatever actions were played.

    :param sim: a batch at step CONTEXT_LENGTH, or further on for a branch
    :param pid: the PID state of each row
    :param warmup: per row, the estimates (:func:`warmup_estimates`) that observations show in place of the warm-up
        steers, which a controller is never shown; None: 0 there
    :param known: the last step whose data the controller has been shown, for a branch: its root's last future-plan
        row, which observations further on repeat (the official plan reaches 49 steps ahead of the step planned
        from, not of a step the search imagines); None: each step's own plan
    """

    def __init__(self, sim: BatchSim, pid: BatchPID, warmup: np.ndarray | None = None, known: int | None = None):
        self.sim = sim
        self.pid = pid
        self.warmup = warmup
        self.known = known
        while self.sim.t < CONTROL_START_IDX:
            self.step(self.pid.peek(*self.errors_inputs()))

    @classmethod
    def start(
        cls, model: PhysicsModel, segments: list[Segment], gains=OFFICIAL_GAINS, warmup_steers: bool = False
    ) -> "ControlTask":
        """A task at the first control step of each segment (the warm-up simulated).

        :param warmup_steers: observations show estimated warm-up steers (see ``warmup``)
        """
        sim = BatchSim(model, SegmentBatch.stack(segments))
        return cls(sim, BatchPID.zeros(len(segments), gains), warmup_estimates(sim) if warmup_steers else None)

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
        """The observation of each row, ``[rows, OBS_SIZE]`` (see :mod:`sb3_agc.envs.features`)."""
        t, s, d, sim = self.sim.t, self.sim.seg, self.sim.data, self.sim
        future = np.arange(t + 1, t + FUTURE_PLAN_STEPS)
        if self.known is not None:
            future = np.minimum(future, self.known)
        past = slice(t - HISTORY, t)
        steps = np.arange(t - HISTORY, t)
        shown = steps >= CONTROL_START_IDX  # warm-up steers are never shown to a controller
        hidden = 0.0 if self.warmup is None else self.warmup[:, np.clip(steps - WARMUP_SHOWN[0], 0, HISTORY - 1)]
        return observation(
            *self.errors_inputs(),
            (d.roll_lataccel[s, t], d.v_ego[s, t], d.a_ego[s, t]),
            tuple(x[s[:, None], future] for x in (d.target, d.roll_lataccel, d.v_ego, d.a_ego)),
            np.where(shown, sim.action[:, past], hidden),
            sim.lataccel[:, past],
            self.pid.integral,
            self.pid.prev_error,
        )

    def step(self, action: np.ndarray, uniforms: np.ndarray | None = None) -> np.ndarray:
        """Play one action per row; returns each row's reward, minus its share of the official total cost.

        :param uniforms: the token draws, see :meth:`BatchSim.step`
        """
        t = self.sim.t
        self.pid.update(*self.errors_inputs())
        self.sim.step(np.asarray(action, dtype=np.float64).reshape(len(self)), uniforms)
        return -self.sim.step_cost(t)

    def replay(self, action: np.ndarray, lataccel: np.ndarray) -> None:
        """Play one action per row with ``lataccel`` as its outcome (:meth:`BatchSim.replay`: no model call), the PID
        updated as :meth:`step` updates it."""
        self.pid.update(*self.errors_inputs())
        self.sim.replay(action, lataccel)

    def branch(self, rows: np.ndarray, rng: np.random.Generator, *options, **named) -> "ControlTask":
        """Copies of the chosen rows (repeats allowed) that draw from ``rng``, shown no data past this step's future
        plan (``known``); the options are :meth:`BatchSim.branch`'s."""
        warmup = None if self.warmup is None else self.warmup[rows]
        known = self.sim.t + FUTURE_PLAN_STEPS - 1 if self.known is None else self.known
        return ControlTask(self.sim.branch(rows, rng, *options, **named), self.pid.take(rows), warmup, known)
