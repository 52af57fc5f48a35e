"""Algorithm names for the zoo: the search-based learners beside SB3's baselines."""

from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_agc.algos import AlphaGoControl, AlphaZeroControl
from sb3_agc.errors import AGCError

ALGOS: dict[str, type[BaseAlgorithm]] = {
    "AlphaGoControl": AlphaGoControl,
    "AlphaZeroControl": AlphaZeroControl,
    "PPO": PPO,
    "SAC": SAC,
    "TD3": TD3,
}
ALIASES = {"agc": "AlphaGoControl", "a0c": "AlphaZeroControl"}


def canonical(name: str) -> str:
    """The registered spelling of an algorithm name, matched case-insensitively or through an alias."""
    lowered = name.lower()
    for key in ALGOS:
        if key.lower() == lowered:
            return key
    if lowered in ALIASES:
        return ALIASES[lowered]
    raise AGCError(f"unknown algorithm {name!r}: use one of {', '.join(ALGOS)} (or {', '.join(ALIASES)})")


def get_algo(name: str) -> type[BaseAlgorithm]:
    return ALGOS[canonical(name)]


def register_rl_zoo3() -> bool:
    """Add the algorithms to rl_zoo3's ALGOS under lower-case names and the aliases (``--algo agc``, ``--algo a0c``);
    False when rl_zoo3 is not installed. ``agc-rl-zoo3`` calls it before running rl-zoo3's scripts."""
    try:
        from rl_zoo3 import ALGOS as ZOO_ALGOS
    except ImportError:
        return False
    for name in [*ALGOS, *ALIASES]:
        ZOO_ALGOS.setdefault(name.lower(), get_algo(name))
    return True
