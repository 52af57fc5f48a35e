"""Gymnasium environment and SB3 VecEnv over the batched simulator.

Importing this package registers ``TinyPhysics-v0`` (``ENV_ID``) with gymnasium; the classes load on first use.
"""

import gymnasium as gym

from sb3_agc.lazy import lazy_attributes

ENV_ID = "TinyPhysics-v0"
if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="sb3_agc.envs.env:TinyPhysicsEnv")

__all__ = ["ENV_ID", "EPISODE_STEPS", "OBS_SIZE", "ControlTask", "TinyPhysicsEnv", "TinyPhysicsVecEnv"]
__getattr__ = lazy_attributes(
    __name__,
    {
        "EPISODE_STEPS": "sb3_agc.envs.task",
        "OBS_SIZE": "sb3_agc.envs.features",
        "ControlTask": "sb3_agc.envs.task",
        "TinyPhysicsEnv": "sb3_agc.envs.env",
        "TinyPhysicsVecEnv": "sb3_agc.envs.vec_env",
    },
)
