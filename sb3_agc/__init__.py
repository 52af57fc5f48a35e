"""sb3-agc: AlphaGo-style, expert-guided tree search for continuous control, as a Stable-Baselines3 plugin.

``from sb3_agc import AlphaGoControl, AlphaZeroControl, ResidualPolicy, TinyPhysicsVecEnv``, as sb3-contrib has its
algorithms. Importing the package registers ``TinyPhysics-v0`` with gymnasium; the heavier modules load on first use.
"""

from sb3_agc.envs import ENV_ID
from sb3_agc.lazy import lazy_attributes

__version__ = "0.1.0"
__all__ = [
    "ENV_ID",
    "AlphaGoControl",
    "AlphaZeroControl",
    "ResidualPolicy",
    "TinyPhysicsEnv",
    "TinyPhysicsVecEnv",
    "__version__",
]
__getattr__ = lazy_attributes(
    __name__,
    {
        "AlphaGoControl": "sb3_agc.algos",
        "AlphaZeroControl": "sb3_agc.algos",
        "ResidualPolicy": "sb3_agc.algos",
        "TinyPhysicsEnv": "sb3_agc.envs",
        "TinyPhysicsVecEnv": "sb3_agc.envs",
    },
)
