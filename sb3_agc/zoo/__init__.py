"""The zoo: the algorithm registry, configs and results."""

from sb3_agc.zoo.registry import ALGOS, ALIASES, canonical, get_algo, register_rl_zoo3

__all__ = ["ALGOS", "ALIASES", "canonical", "get_algo", "register_rl_zoo3"]
