"""bench/model_bias.py recovers a built-in bias and probes a state without moving it."""

import importlib.util
from pathlib import Path

import numpy as np

from sb3_agc.envs.task import ControlTask
from sb3_agc.sim.segments import read_segment

spec = importlib.util.spec_from_file_location("model_bias", Path(__file__).parents[1] / "bench" / "model_bias.py")
model_bias = importlib.util.module_from_spec(spec)
spec.loader.exec_module(model_bias)


def test_bias_stats_separate_a_bias_from_the_sampling_error():
    rng = np.random.default_rng(0)
    states, horizon, samples = 400, 3, 64
    expected = rng.standard_normal((states, horizon))
    offset = np.array([0.0, 0.0, 0.05])  # only the last step ahead is biased
    sampled = expected[..., None] + offset[:, None] + 0.1 * rng.standard_normal((states, horizon, samples))
    s = model_bias.bias_stats(expected, sampled)
    np.testing.assert_allclose(s["spread"], 0.1, rtol=0.05)
    np.testing.assert_allclose(s["se"], 0.1 / 8, rtol=0.05)
    np.testing.assert_allclose(s["mean"], offset, atol=0.003)
    assert s["bias"][2] > 0.045 and s["bias"][:2].max() < 0.005


def test_probe_leaves_the_state_and_replays_one_action_sequence(model, segment_files):
    task = ControlTask.start(model, [read_segment(segment_files[0])])
    t, lataccel = task.sim.t, task.sim.lataccel.copy()
    expected, sampled = model_bias.probe(task, 4, 3, np.random.default_rng(0))
    assert expected.shape == (1, 4) and sampled.shape == (1, 4, 3)
    assert task.sim.t == t and np.array_equal(task.sim.lataccel, lataccel)
    assert np.ptp(sampled[0, -1]) > 0  # the branches drew their own tokens
    again, _ = model_bias.probe(task, 4, 3, np.random.default_rng(1))
    np.testing.assert_array_equal(again, expected)  # the expected-value path does not depend on the draws


def test_response_stats_recover_the_sampled_plants_gain():
    rng = np.random.default_rng(0)
    expected = rng.standard_normal((300, 2))
    sampled = 0.8 * expected[..., None] + 0.05 * rng.standard_normal((300, 2, 16))  # the plant answers 0.8 as much
    s = model_bias.response_stats(expected, sampled)
    np.testing.assert_allclose(s["slope"], 0.8, atol=0.01)
    np.testing.assert_allclose(s["sampled"], 0.8 * s["expected"], atol=0.01)


def test_a_kick_is_compared_on_common_token_draws(model, segment_files):
    task = ControlTask.start(model, [read_segment(segment_files[0])])
    still, same = model_bias.probe(task, 4, 3, np.random.default_rng(0), kick=np.zeros(4))
    assert not still.any() and not same.any()  # no kick: every branch draws the same tokens and answers nothing
    expected, sampled = model_bias.probe(task, 4, 3, np.random.default_rng(0), kick=np.array([0.3, 0.3, 0, 0]))
    assert expected[0, -1] > 0.01 and sampled[0, -1].mean() > 0.01  # more steer, more lateral acceleration
