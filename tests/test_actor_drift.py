"""bench/actor_drift.py reads a fresh residual actor as the PID itself."""

import importlib.util
from pathlib import Path

import pytest

from sb3_agc.envs import TinyPhysicsVecEnv
from sb3_agc.sim.segments import read_segment
from sb3_agc.zoo.baselines import policy_class
from sb3_agc.zoo.evaluation import policy_function
from sb3_agc.zoo.registry import get_algo

spec = importlib.util.spec_from_file_location("actor_drift", Path(__file__).parents[1] / "bench" / "actor_drift.py")
actor_drift = importlib.util.module_from_spec(spec)
spec.loader.exec_module(actor_drift)


def test_a_fresh_residual_actor_is_the_pid_and_a_shifted_one_is_not(model, segment_files):
    segments = [read_segment(f) for f in segment_files[:2]]
    env = TinyPhysicsVecEnv(2, model=model, segments=segments)
    learner = get_algo("SAC")(policy_class("SAC", "ResidualPolicy"), env, seed=0)
    act = policy_function(learner)
    _, pid_change = actor_drift.steer_change(model, segments, actor_drift.controller_factory("pid"))
    same = actor_drift.drift(model, segments, act)
    assert same["rms_from_pid"] < 1e-5 and same["at_limit"] == 0
    assert same["steer_change"] == pytest.approx(pid_change, rel=1e-6)
    shifted = actor_drift.drift(model, segments, lambda obs: act(obs) + 0.1)
    assert shifted["rms_from_pid"] == pytest.approx(0.1, abs=0.01)
    assert shifted["total_cost"] != pytest.approx(same["total_cost"])
