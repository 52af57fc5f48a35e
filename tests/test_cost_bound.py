"""bench/cost_bound.py's target floor is the least cost of any path, and its gap fit recovers what it was built with."""

import importlib.util
import sys
from pathlib import Path

import numpy as np

from sb3_agc.sim.batch import JERK_WEIGHT, LATACCEL_WEIGHT
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX

bench = Path(__file__).parents[1] / "bench"
sys.path.insert(0, str(bench))
spec = importlib.util.spec_from_file_location("cost_bound", bench / "cost_bound.py")
cost_bound = importlib.util.module_from_spec(spec)
spec.loader.exec_module(cost_bound)


def official(path: np.ndarray, goal: np.ndarray) -> float:
    return LATACCEL_WEIGHT * np.sum((path - goal) ** 2) + JERK_WEIGHT * np.sum(np.diff(path) ** 2)


def test_target_floor_is_the_least_cost_of_any_path():
    rng = np.random.default_rng(0)
    target = np.cumsum(0.05 * rng.standard_normal(COST_END_IDX + 50))
    goal = target[CONTROL_START_IDX:COST_END_IDX]
    floor, path = cost_bound.target_floor(target)
    assert abs(floor - official(path, goal)) < 1e-9
    assert floor < official(goal, goal)  # tracking exactly pays the target's own jerk
    assert floor < official(np.full_like(goal, goal.mean()), goal)
    for _ in range(20):  # the floor is a minimum: no nearby path is cheaper
        assert official(path + 0.01 * rng.standard_normal(len(path)), goal) > floor
    assert abs(cost_bound.target_floor(np.full(COST_END_IDX, 0.7))[0]) < 1e-9  # a constant target costs nothing


def test_gap_summary_recovers_a_built_gap():
    rng = np.random.default_rng(1)
    noise, floor = rng.uniform(5, 60, 200), rng.uniform(0, 30, 200)
    total = noise + floor + 0.05 * noise + 0.2 * floor + 2.0
    s = cost_bound.gap_summary(total, noise, floor)
    assert abs(s["per_noise"] - 0.05) < 1e-9 and abs(s["per_floor"] - 0.2) < 1e-9 and abs(s["constant"] - 2.0) < 1e-9
    assert s["below"] == 0 and abs(s["gap"] - np.mean(0.05 * noise + 0.2 * floor + 2.0)) < 1e-9
    # a gap held by a few segments, and some below the reference: the worst tenth's share and the count below
    gap = np.r_[np.full(170, 1.0), np.full(20, 10.0), np.full(10, -1.0)]
    s = cost_bound.gap_summary(noise + floor + gap, noise, floor)
    assert abs(s["worst_tenth"] - 200 / 360) < 1e-12 and s["below"] == 10 and abs(s["gap"] - 1.8) < 1e-12
