"""The official controller interface, and the adapter that runs per-row controllers in a batch."""

from collections.abc import Callable

import numpy as np

from sb3_agc.sim.batch import FuturePlan, State


class BaseController:
    """The challenge's controller interface: one segment, floats in, one steer out."""

    def update(self, target_lataccel: float, current_lataccel: float, state: State, future_plan: FuturePlan) -> float:
        raise NotImplementedError


class PerRow:
    """Runs one official-interface controller per row, handing each the official per-row arguments.

    The future plan is cut at each segment's true end, as the official simulator's is.

    :param controllers: one controller per row
    :param lengths: each row's segment length in rows, to cut the plan at the segment's end
    :param step: returns the step index the batch is at
    """

    def __init__(self, controllers: list[BaseController], lengths: np.ndarray, step: Callable[[], int]):
        self.controllers = controllers
        self.lengths = lengths
        self.step = step

    def update(self, target_lataccel, current_lataccel, state: State, future_plan: FuturePlan) -> np.ndarray:
        t = self.step()
        out = np.empty(len(self.controllers))
        for i, controller in enumerate(self.controllers):
            keep = max(0, min(future_plan.lataccel.shape[1], int(self.lengths[i]) - t - 1))
            plan = FuturePlan(*(field[i, :keep].tolist() for field in future_plan))
            row_state = State(*(float(field[i]) for field in state))
            out[i] = controller.update(float(target_lataccel[i]), float(current_lataccel[i]), row_state, plan)
        return out
