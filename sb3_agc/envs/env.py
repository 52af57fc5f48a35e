"""``TinyPhysics-v0``: one segment per episode, from the first control step to the end of the cost window."""

from pathlib import Path

import gymnasium as gym
import numpy as np

from sb3_agc.envs.features import OBS_SIZE
from sb3_agc.envs.pool import SegmentPool, load_model
from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.constants import STEER_RANGE
from sb3_agc.sim.model import PhysicsModel


def spaces() -> tuple[gym.spaces.Box, gym.spaces.Box]:
    observation = gym.spaces.Box(-np.inf, np.inf, shape=(OBS_SIZE,), dtype=np.float32)
    action = gym.spaces.Box(STEER_RANGE[0], STEER_RANGE[1], shape=(1,), dtype=np.float32)
    return observation, action


class TinyPhysicsEnv(gym.Env):
    """Steer one segment of the Controls Challenge; an episode's return is minus its official total cost.

    The warm-up (steps 20..99, logged steer) runs inside :meth:`reset`; the 400 control steps 100..499 are the
    episode. At the end ``info["cost"]`` holds the official ``lataccel_cost``, ``jerk_cost`` and ``total_cost``.

    :param data: a folder of segment CSVs (default: AGC_DATA, the cached data set, or the synthetic segments)
    :param segment: a file name to always play; by default each reset samples one
    :param model: the ``.onnx`` file or a loaded model (default: AGC_MODEL, the cache, or a download)
    :param num_segs: use only the first N segments
    :param warmup_steers: observations show estimated warm-up steers where they show 0 otherwise
        (:func:`~sb3_agc.envs.task.warmup_estimates`)
    """

    metadata = {"render_modes": []}

    def __init__(
        self,
        data: str | Path | None = None,
        segment: str | None = None,
        model: str | Path | PhysicsModel | None = None,
        num_segs: int | None = None,
        warmup_steers: bool = False,
    ):
        self.model = load_model(model)
        self.warmup_steers = warmup_steers
        self.pool = SegmentPool.resolve(data, segment, num_segs)
        self.observation_space, self.action_space = spaces()
        self.task: ControlTask | None = None

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.task = ControlTask.start(self.model, self.pool.sample(self.np_random, 1), warmup_steers=self.warmup_steers)
        return self.task.observe()[0], {"segment": self.task.sim.data.names[0]}

    def step(self, action):
        reward = float(self.task.step(np.asarray(action, dtype=np.float64).reshape(1))[0])
        info = {}
        if self.task.done:
            info["cost"] = {k: float(v[0]) for k, v in self.task.sim.costs().items()}
        return self.task.observe()[0], reward, self.task.done, False, info

    def expert_action(self) -> np.ndarray:
        """The PID prior's action for the current state, shaped like an action."""
        return self.task.expert_action().astype(np.float32)
