"""Gradient refinement of a plan's steers (``gradient_steps``): L-BFGS per row, the closed loop's offsets, and the
refined plan as a child of the search."""

import numpy as np
import pytest
import torch

from sb3_agc.errors import AGCError
from sb3_agc.search import GuidedMCTS, preset
from sb3_agc.search.gradient import closed_loop_offsets, plan_score, refine_steers
from sb3_agc.sim.constants import COST_END_IDX
from sb3_agc.sim.twin import twin_of


def quadratic(centres: torch.Tensor, curvature: torch.Tensor):
    def score(x: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        return ((x - centres) ** 2 * curvature).sum(dim=1), 2 * x  # and an outcome of each row's point

    return score


def test_lbfgs_finds_each_rows_minimum_on_its_own():
    rng = np.random.default_rng(0)
    centres = torch.as_tensor(rng.uniform(-1, 1, (3, 6)), dtype=torch.float32)
    curvature = torch.as_tensor(rng.uniform(0.5, 20, (3, 6)), dtype=torch.float32)  # ill-conditioned, per row
    start = np.zeros((3, 6))
    found, outcome = refine_steers(quadratic(centres, curvature), start, 40, torch.device("cpu"))
    np.testing.assert_allclose(found, centres.numpy(), atol=1e-3)
    np.testing.assert_allclose(outcome.numpy(), 2 * found, atol=1e-6)  # the outcome is the accepted point's
    alone, _ = refine_steers(quadratic(centres[1:2], curvature[1:2]), start[1:2], 40, torch.device("cpu"))
    np.testing.assert_allclose(alone[0], found[1], atol=1e-6)  # a row does not depend on the rows beside it
    few, _ = refine_steers(quadratic(centres, curvature), start, 3, torch.device("cpu"))
    costs = [quadratic(centres, curvature)(torch.as_tensor(x, dtype=torch.float32))[0] for x in (start, few)]
    assert (costs[1] < costs[0]).all()  # every row descends from the first trials on


def policy(observations: np.ndarray) -> np.ndarray:
    """A stand-in for a trained policy's mean action: a fixed function of the whole observation."""
    weights = np.random.default_rng(7).normal(size=observations.shape[1]) / observations.shape[1]
    return np.tanh(observations @ weights)


LAWS = {"pid": lambda task: task.expert_action(), "policy": lambda task: policy(task.observe())}


@pytest.mark.parametrize("law", sorted(LAWS))
def test_offsets_replayed_in_the_closed_loop_give_the_steers_back(task, law):
    rng = np.random.default_rng(1)
    rows = np.arange(len(task))
    steers, path = rng.normal(size=(2, len(task), 8)) * 0.3
    prior = LAWS[law](task) + 0.01  # a clipped prior differs from the raw action
    offsets = closed_loop_offsets(task.branch(rows, rng), steers, path, LAWS[law], prior)
    loop, played = task.branch(rows, rng), []
    for k in range(8):
        played.append((prior if k == 0 else LAWS[law](loop)) + offsets[:, k])
        loop.replay(played[-1], path[:, k])
    np.testing.assert_allclose(np.stack(played, axis=1), steers, atol=1e-12)
    np.testing.assert_array_equal(loop.sim.lataccel[:, task.sim.t : loop.sim.t], path)  # the law saw the path
    assert loop.sim.model.rows == task.sim.model.rows  # replayed, not simulated


def test_offsets_past_the_segments_end_hold_the_last(task):
    late = task.branch(np.arange(len(task)), np.random.default_rng(0))
    while late.sim.t < COST_END_IDX - 3:
        late.replay(late.expert_action(), late.sim.current)
    steers = np.random.default_rng(2).normal(size=(len(task), 6)) * 0.3
    offsets = closed_loop_offsets(late, steers, np.zeros_like(steers), LAWS["pid"], np.zeros(len(task)))
    assert late.done and (offsets[:, 3:] == offsets[:, 2:3]).all()


@pytest.mark.parametrize("law", sorted(LAWS))
def test_the_refined_plan_is_the_next_waves_first_child(task, law):
    config = preset("guided-mcts", plan=4, knots=2, simulations=8, wave=4, horizon=3, gradient_steps=0, prior=law, rollout=law)
    refined, plain = GuidedMCTS(config.replace(gradient_steps=5), policy), GuidedMCTS(config, policy)
    result, baseline = refined.search(task), plain.search(task)
    np.testing.assert_allclose(refined.plans[:, 6], plain.plans[:, 5])  # Gauss-Newton's plan comes after it
    levels = config.depth + config.horizon
    extra = (result.model_rows - baseline.model_rows) / (len(task) * levels)  # rows per root and rollout step
    assert extra == 3 * 5  # a forward and a backward pass per evaluation; the path comes from the last accepted one
    # the first wave's best child (node ids count from 1; 0 is the root), scored on the twin as the tree scores it
    twin = twin_of(task.sim.model, "cpu")
    inputs = twin.rollout_inputs(task.branch(np.arange(len(task)), np.random.default_rng(0), True, twin, True).sim, levels)
    last = torch.as_tensor(task.sim.action[:, task.sim.t - 1], dtype=torch.float32)
    penalties = (config.smooth_cost, config.variance_cost, config.gamma)

    def score(x: torch.Tensor, backward: bool = False) -> tuple[torch.Tensor, torch.Tensor]:
        return plan_score(twin, inputs, x, last, task.sim.t, penalties, "nearest", backward)

    rows = np.arange(len(task))
    best = np.argmax(np.nan_to_num(result.q[:, :4], nan=-np.inf), axis=1) + 1
    start = refined.steers[rows, best]
    with torch.no_grad():
        before = score(torch.as_tensor(start, dtype=torch.float32))[0].numpy()
    np.testing.assert_allclose(-before, result.q[rows, best - 1], rtol=0.02)  # the twin scores as the tree does
    steers, path = refine_steers(lambda x: score(x, True), start, 5, torch.device("cpu"))
    with torch.no_grad():
        after, again = score(torch.as_tensor(steers, dtype=torch.float32))
    torch.testing.assert_close(path, again)  # the path refine_steers gives back is the refined steers' own
    assert (after.numpy() < before).all()
    prior = np.clip(LAWS[law](task), -2, 2)
    start = task.branch(rows, np.random.default_rng(0), True, twin, True)
    offsets = closed_loop_offsets(start, steers, path.double().numpy(), LAWS[law], prior)
    np.testing.assert_allclose(refined.plans[:, 5], offsets[:, : config.plan], atol=1e-9)


def test_a_refined_plan_longer_than_the_rollout_holds_its_last_offset(task):
    config = preset("guided-mcts", plan=8, simulations=6, wave=3, horizon=2, gradient_steps=2)  # 5 rollout steps
    search = GuidedMCTS(config)
    result = search.search(task)
    assert result.plans.shape == (*result.actions.shape, 8)
    refined = search.plans[:, 4]  # the second wave's first child
    assert (refined[:, 4:] == refined[:, 4:5]).all() and (np.diff(refined[:, :5], axis=1) != 0).any()


def test_gradient_steps_need_gauss_newton():
    with pytest.raises(AGCError, match="gradient_steps refines gauss_newton"):
        preset("guided-mcts", gradient_steps=3, gauss_newton=False)
    with pytest.raises(AGCError, match="which random rollouts lack"):
        preset("guided-mcts", rollout="random", gradient_steps=3)  # its offsets are from the rollouts' closed loop
    assert preset("guided-mcts", prior="policy", rollout="policy", gradient_steps=3).prior == "policy"
    with pytest.raises(AGCError, match="gradient_wave must be at least 1"):
        preset("guided-mcts", gradient_steps=3, gradient_wave=0)
