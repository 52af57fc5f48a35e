from sb3_agc.algos.alphago_control.alphago_control import AlphaGoControl

__all__ = ["AlphaGoControl"]
