"""Gymnasium environment and SB3 VecEnv over the batched simulator."""

from sb3_agc import ENV_ID
from sb3_agc.envs.env import TinyPhysicsEnv
from sb3_agc.envs.features import OBS_SIZE
from sb3_agc.envs.task import EPISODE_STEPS, ControlTask
from sb3_agc.envs.vec_env import TinyPhysicsVecEnv

__all__ = ["ENV_ID", "EPISODE_STEPS", "OBS_SIZE", "ControlTask", "TinyPhysicsEnv", "TinyPhysicsVecEnv"]
