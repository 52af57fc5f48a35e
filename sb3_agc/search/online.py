"""The search as a challenge controller: one segment, the official ``update()`` arguments in, one steer out.

:class:`OnlinePlanner` rebuilds the simulator's state from what ``update()`` receives and from its own outputs, and
nothing else: the logged warm-up steers, which the simulator plays but never shows, are its own (discarded) warm-up
outputs in the history it plans on, exactly as in the batched planner's branches, and it never reads the simulator's
random stream. With onnxruntime (bit-identical across batch sizes) and the search's root-independent draws, it plays
the same actions as :class:`~sb3_agc.search.planner.Planner` does for the same segment in a batch.
"""

import numpy as np

from sb3_agc.controllers import OFFICIAL_GAINS, BatchPID
from sb3_agc.envs.task import ControlTask, warmup_estimates
from sb3_agc.search.config import SearchConfig
from sb3_agc.search.mcts import GuidedMCTS, PolicyFn, ValueFn
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTEXT_LENGTH, CONTROL_START_IDX, STEER_RANGE, encode
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment, SegmentBatch


class OnlinePlanner:
    """Guided search behind the official controller interface, for one segment.

    :param model: the model the search plans with (its rows count the search's budget)
    :param config: the search settings
    :param policy: see :class:`GuidedMCTS`
    :param value: see :class:`GuidedMCTS`
    :param warmup_steers: the observations that ``policy`` and ``value`` read show estimated warm-up steers (see
        :class:`~sb3_agc.search.planner.Planner`), estimated from what the first control step shows
    """

    def __init__(
        self,
        model: PhysicsModel,
        config: SearchConfig,
        policy: PolicyFn | None = None,
        value: ValueFn | None = None,
        warmup_steers: bool = False,
    ):
        self.model = model
        self.warmup_steers = warmup_steers
        self.warmup: np.ndarray | None = None
        self.search = GuidedMCTS(config, policy, value)
        self.pid = BatchPID.zeros(1, OFFICIAL_GAINS)
        self.t = CONTEXT_LENGTH  # the step of the next call: the simulator calls on every step from CONTEXT_LENGTH
        self.seen: dict[str, list[float]] = {k: [0.0] * CONTEXT_LENGTH for k in ("target", "roll", "v", "a", "lataccel")}
        self.actions = [0.0] * CONTEXT_LENGTH  # the steers asked for; never shown the logged ones

    def update(self, target_lataccel: float, current_lataccel: float, state, future_plan) -> float:
        seen = self.seen
        for key, value in zip(("target", "roll", "v", "a"), (target_lataccel, *state), strict=True):
            seen[key].append(float(value))
        seen["lataccel"][self.t - 1] = float(current_lataccel)  # the result of the last step
        seen["lataccel"].append(float(target_lataccel))  # a placeholder until the next call tells
        target, current = np.array([target_lataccel]), np.array([current_lataccel])
        if self.t >= CONTROL_START_IDX:
            sim = self._sim(future_plan)
            if self.warmup_steers and self.warmup is None:
                self.warmup = warmup_estimates(sim)
            action = float(self.search.search(ControlTask(sim, self.pid, self.warmup)).action[0])
        else:
            action = float(self.pid.peek(target, current)[0])
        self.pid.update(target, current)
        self.actions.append(min(max(action, STEER_RANGE[0]), STEER_RANGE[1]))
        self.t += 1
        return action

    def _sim(self, future_plan) -> BatchSim:
        """A one-row batch at step ``t`` holding what this controller has seen, its future plan, and its own steers."""
        seen, t = self.seen, self.t
        plan = {k: list(v) for k, v in zip(("target", "roll", "v", "a"), future_plan, strict=True)}
        columns = {k: np.array(seen[k] + plan[k]) for k in plan}
        segment = Segment(
            "online", columns["roll"], columns["v"], columns["a"], columns["target"], np.zeros(len(columns["v"]))
        )
        sim = BatchSim(self.model, SegmentBatch.stack([segment]))
        sim.action[0, :t] = sim.requested[0, :t] = self.actions
        sim.lataccel[0, :t] = seen["lataccel"][:t]
        sim.tokens[0, :t] = encode(sim.lataccel[0, :t])
        sim.t = t
        return sim
