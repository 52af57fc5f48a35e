"""sb3-agc: AlphaGo-style, expert-guided tree search for continuous control, as a Stable-Baselines3 plugin.

Importing the package registers ``TinyPhysics-v0`` with gymnasium; the heavier modules load on first use.
"""

import importlib

import gymnasium as gym

__version__ = "0.1.0"
ENV_ID = "TinyPhysics-v0"
__all__ = ["ENV_ID", "TinyPhysicsEnv", "TinyPhysicsVecEnv", "__version__"]

if ENV_ID not in gym.registry:
    gym.register(ENV_ID, entry_point="sb3_agc.envs.env:TinyPhysicsEnv")


def __getattr__(name: str):
    if name in ("TinyPhysicsEnv", "TinyPhysicsVecEnv"):
        return getattr(importlib.import_module("sb3_agc.envs"), name)
    raise AttributeError(f"module 'sb3_agc' has no attribute {name!r}")
