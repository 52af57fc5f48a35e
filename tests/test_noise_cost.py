"""bench/noise_cost.py moves one fed-back value on a copy, draws smooth plans, and probes a state without moving it."""

import importlib.util
from pathlib import Path

import numpy as np

from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.constants import BINS, nearest_token
from sb3_agc.sim.segments import read_segment

spec = importlib.util.spec_from_file_location("noise_cost", Path(__file__).parents[1] / "bench" / "noise_cost.py")
noise_cost = importlib.util.module_from_spec(spec)
spec.loader.exec_module(noise_cost)


def test_offsets_are_the_prior_then_knots_interpolated_and_held():
    off = noise_cost.offsets(np.random.default_rng(0), 5, 0.05)
    assert off.shape == (5, noise_cost.HORIZON) and not off[0].any()
    np.testing.assert_allclose(off[:, 1], off[:, 0] + (off[:, 3] - off[:, 0]) / 3)  # linear between the knots at 0 and 3
    assert np.all(off[:, 9:] == off[:, 9:10])  # the last knot's offset is held
    assert 0.02 < off[1:, [0, 3, 6, 9]].std() < 0.1


def test_fork_moves_the_last_value_on_a_copy(model, segment_files):
    task = ControlTask.start(model, [read_segment(segment_files[0])])
    sim = task.branch(np.arange(1), np.random.default_rng(0), expected=True, nearest=True).sim
    sim.step(np.zeros(1))
    before = sim.lataccel.copy()
    moved = noise_cost.fork(sim, np.random.default_rng(0), 0.1)
    assert np.array_equal(sim.lataccel, before)  # the branch itself is untouched
    assert moved.lataccel[0, sim.t - 1] == before[0, sim.t - 1] + 0.1
    assert moved.tokens[0, sim.t - 1] == nearest_token(before[:, sim.t - 1] + 0.1)[0]
    assert abs(BINS[moved.tokens[0, sim.t - 1]] - moved.lataccel[0, sim.t - 1]) <= (BINS[1] - BINS[0]) / 2 + 1e-12
    same = noise_cost.fork(sim, np.random.default_rng(0))
    np.testing.assert_array_equal(same.step(np.zeros(1)), sim.step(np.zeros(1)))  # no move: the same next step


def test_probe_leaves_the_state_and_measures_each_plans_propagation(model, segment_files):
    task = ControlTask.start(model, [read_segment(f) for f in segment_files[:2]])
    t, lataccel = task.sim.t, task.sim.lataccel.copy()
    out = noise_cost.probe(task, np.random.default_rng(0), 3, 0.05, [1, 4], 2, np.array([-0.05, 0.05]))
    assert task.sim.t == t and np.array_equal(task.sim.lataccel, lataccel)
    assert set(out) == {"cost", "var1", "s1", "var4", "s4"}
    assert out["cost"].shape == (2, 3) and out["s4"].shape == (2, 3, 3)
    assert np.all(out["s1"][..., 0] == 1) and np.all(out["var4"] > 0)
    assert np.all(np.abs(out["s1"][..., 1] - 1) < 0.5)  # the model carries most of a step's noise into the next
    assert np.ptp(out["cost"], axis=1).min() > 0  # the plans differ
