from sb3_agc.algos.alphazero_control.alphazero_control import AlphaZeroControl

__all__ = ["AlphaZeroControl"]
