"""bench/noise_shares.py's decomposition recovers what a synthetic run was built with."""

import importlib.util
from pathlib import Path

import numpy as np

from sb3_agc.sim.batch import JERK_WEIGHT, LATACCEL_WEIGHT
from sb3_agc.sim.constants import COST_END_IDX

spec = importlib.util.spec_from_file_location("noise_shares", Path(__file__).parents[1] / "bench" / "noise_shares.py")
noise_shares = importlib.util.module_from_spec(spec)
spec.loader.exec_module(noise_shares)


def test_shares_recover_the_built_in_propagation_and_reaction():
    rng = np.random.default_rng(0)
    rows, steps = 12, COST_END_IDX + 10
    innovation = 0.05 * rng.standard_normal((rows, steps))
    own = 0.005 * rng.standard_normal((rows, steps))  # the controller's own error, independent of the noise
    planned = -0.9 * np.roll(innovation, 1, axis=1) - 0.4 * np.roll(innovation, 2, axis=1) + own
    expected = rng.standard_normal((rows, steps))
    target, lataccel = expected + planned, expected + innovation
    action = np.cumsum(-0.3 * np.roll(innovation, 1, axis=1), axis=1)  # each step's change reacts to the last innovation
    s = noise_shares.shares(target, lataccel, expected, action)
    np.testing.assert_allclose(s["lags"], [-0.9, -0.4, 0.0, 0.0], atol=0.01)
    assert abs(s["reaction"] - 0.3) < 1e-9
    window = slice(noise_shares.FIT_FROM, COST_END_IDX)
    built = LATACCEL_WEIGHT * np.sum(own[:, window] ** 2, axis=1).mean()
    assert abs(s["residual"].mean() - built) < 0.02 * built
    assert np.all(s["propagated"] > 10 * s["residual"])
    # the official cost's terms: lataccel on every control step from the first (100), jerk from the second
    floor = LATACCEL_WEIGHT * np.sum(innovation[:, 100:COST_END_IDX] ** 2, axis=1) + JERK_WEIGHT * np.sum(
        innovation[:, 101:COST_END_IDX] ** 2, axis=1
    )
    assert np.allclose(s["floor"], floor, rtol=0, atol=1e-9)
