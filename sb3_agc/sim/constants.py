"""Constants of the official Controls Challenge v2 simulator (tinyphysics.py, commit be8edfa)."""

import numpy as np

CONTEXT_LENGTH = 20
CONTROL_START_IDX = 100
COST_END_IDX = 500
FUTURE_PLAN_STEPS = 50  # the plan holds rows t+1 .. t+49
VOCAB_SIZE = 1024
LATACCEL_RANGE = (-5.0, 5.0)
STEER_RANGE = (-2.0, 2.0)
MAX_ACC_DELTA = 0.5
DEL_T = 0.1
ACC_G = 9.81
TEMPERATURE = 0.8
LAT_ACCEL_COST_MULTIPLIER = 50.0

BINS = np.linspace(LATACCEL_RANGE[0], LATACCEL_RANGE[1], VOCAB_SIZE)  # float64, as the official decoder


def encode(lataccel: np.ndarray) -> np.ndarray:
    """Tokenize lateral accelerations exactly as the official tokenizer does."""
    return np.digitize(np.clip(lataccel, *LATACCEL_RANGE), BINS, right=True)


def nearest_token(lataccel: np.ndarray) -> np.ndarray:
    """The token whose bin value is nearest. The official tokenizer picks the bin at or above a value: exact for
    sampled values (bin values, unless the step's clip moved them), but half a bin high on average for any other."""
    return np.rint((np.clip(lataccel, *LATACCEL_RANGE) - LATACCEL_RANGE[0]) / (BINS[1] - BINS[0])).astype(np.int64)
