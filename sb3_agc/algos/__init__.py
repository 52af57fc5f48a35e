"""SB3 algorithm classes built on the guided search."""

from sb3_agc.algos.alphago_control import AlphaGoControl
from sb3_agc.algos.alphago_control.policies import ResidualPolicy
from sb3_agc.algos.alphazero_control import AlphaZeroControl

__all__ = ["AlphaGoControl", "AlphaZeroControl", "ResidualPolicy"]
