"""The built-in synthetic segments are deterministic and shaped like the real ones."""

import numpy as np
import pytest

from sb3_agc.controllers import controller_factory
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import read_segment
from sb3_agc.sim.synthetic import synthetic_segment, synthetic_segments


def statistics(segments) -> np.ndarray:
    """Per segment: mean speed, a_ego std, roll mean and std (rad), target std and step std, target lag-1 autocorr."""
    rows = []
    for s in segments:
        roll = np.arcsin(s.roll_lataccel / 9.81)
        target = s.target
        ac1 = np.corrcoef(target[:-1], target[1:])[0, 1]
        rows.append([s.v_ego.mean(), s.a_ego.std(), roll.mean(), roll.std(), target.std(), np.diff(target).std(), ac1])
    return np.array(rows)


def test_deterministic():
    a, b = synthetic_segment(3, seed=1), synthetic_segment(3, seed=1)
    np.testing.assert_array_equal(a.target, b.target)
    assert a.name == b.name
    assert not np.array_equal(a.target, synthetic_segment(4, seed=1).target)
    assert not np.array_equal(a.target, synthetic_segment(3, seed=2).target)


def test_layout_matches_the_challenge_data():
    s = synthetic_segment(0)
    assert len(s) == 600
    assert np.isfinite(s.steer[:100]).all() and np.isnan(s.steer[100:]).all()
    assert (s.v_ego >= 0).all()


def test_statistics_match_the_real_segments(segment_files):
    real = statistics([read_segment(f) for f in segment_files])
    synth = statistics(synthetic_segments(200))
    names = ["v_mean", "a_sd", "roll_mean", "roll_sd", "target_sd", "target_step_sd", "target_ac1"]
    for i, name in enumerate(names):
        real_median, synth_median = np.median(real[:, i]), np.median(synth[:, i])
        assert synth_median == pytest.approx(real_median, rel=0.6), name
        # The synthetic spread covers the real segments' middle half.
        lo, hi = np.percentile(synth[:, i], [5, 95])
        assert lo <= np.percentile(real[:, i], 25) and np.percentile(real[:, i], 75) <= hi, name
    assert (synth[:, 6] > 0.95).all()  # smooth like real targets


def test_pid_cost_on_synthetic_is_in_the_real_range(model, reference):
    real = np.array([v["total_cost"] for v in reference["pid"].values()])
    synth = np.array([r["total_cost"] for r in evaluate(model, synthetic_segments(24), controller_factory("pid"))])
    assert real.min() / 3 < np.median(synth) < real.max()
    assert np.isfinite(synth).all()
