"""The PID prior, in the official per-row form and in the batched form the simulator calls once per step."""

from dataclasses import dataclass

import numpy as np

from sb3_agc.controllers.base import BaseController

OFFICIAL_GAINS = (0.195, 0.100, -0.053)
PAPER_GAINS = (0.3, 0.05, -0.1)


class PID(BaseController):
    """The challenge's ``controllers/pid.py``: the same arithmetic, in the same order."""

    def __init__(self, p: float = OFFICIAL_GAINS[0], i: float = OFFICIAL_GAINS[1], d: float = OFFICIAL_GAINS[2]):
        self.p, self.i, self.d = p, i, d
        self.error_integral = 0.0
        self.prev_error = 0.0

    def update(self, target_lataccel, current_lataccel, state, future_plan):
        error = target_lataccel - current_lataccel
        self.error_integral += error
        error_diff = error - self.prev_error
        self.prev_error = error
        return self.p * error + self.i * self.error_integral + self.d * error_diff


@dataclass
class BatchPID:
    """PID over rows, elementwise identical to :class:`PID` on each row.

    :param integral: running error sum per row
    :param prev_error: last error per row
    :param gains: ``(p, i, d)``
    """

    integral: np.ndarray
    prev_error: np.ndarray
    gains: tuple[float, float, float] = OFFICIAL_GAINS

    @classmethod
    def zeros(cls, n: int, gains: tuple[float, float, float] = OFFICIAL_GAINS) -> "BatchPID":
        return cls(np.zeros(n), np.zeros(n), gains)

    def peek(self, target_lataccel: np.ndarray, current_lataccel: np.ndarray) -> np.ndarray:
        """The action ``update`` would return, without changing the state."""
        p, i, d = self.gains
        error = target_lataccel - current_lataccel
        return p * error + i * (self.integral + error) + d * (error - self.prev_error)

    def update(self, target_lataccel, current_lataccel, state=None, future_plan=None) -> np.ndarray:
        action = self.peek(target_lataccel, current_lataccel)
        error = target_lataccel - current_lataccel
        self.integral = self.integral + error
        self.prev_error = error
        return action

    def take(self, rows: np.ndarray) -> "BatchPID":
        """A copy holding the chosen rows' state (repeats allowed), for a branch of the simulator."""
        return BatchPID(self.integral[rows], self.prev_error[rows], self.gains)


class BatchZero:
    """Always steers 0."""

    def __init__(self, n: int):
        self.n = n

    def update(self, target_lataccel, current_lataccel, state=None, future_plan=None) -> np.ndarray:
        return np.zeros(self.n)
