"""Guided MCTS: widening, visit accounting, determinism, the sigma -> 0 limit and the untouched official stream."""

import numpy as np
import pytest

from sb3_agc.envs.task import ControlTask
from sb3_agc.errors import AGCError
from sb3_agc.search import PRESETS, GuidedMCTS, Planner, SearchConfig, preset
from sb3_agc.search.mcts import gauss_newton_step
from sb3_agc.search.tree import Trees, widen_limit
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import read_segment
from sb3_agc.sim.warmup import shipped


def test_widening_follows_the_formula():
    visits = np.arange(0, 50)
    for k, alpha in [(2.0, 0.5), (1.0, 0.7), (3.0, 0.3)]:
        expected = [max(1, int(np.floor(k * n**alpha))) for n in visits]
        assert widen_limit(visits, k, alpha).tolist() == expected


@pytest.mark.parametrize("name", ["paper", "mcts", "ablation-no-rollouts"])
def test_visit_counts_add_up(task, name):
    config = preset(name, simulations=12, wave=4, depth=3)
    search = GuidedMCTS(config)
    trees_seen = []
    original = search._result

    def keep(trees, rows):
        trees_seen.append(trees)
        return original(trees, rows)

    search._result = keep
    result = search.search(task)
    trees: Trees = trees_seen[0]
    assert (trees.visits[:, 0] == 12).all()
    assert (result.visits.sum(axis=1) == 12).all()
    assert (trees.pending == 0).all()
    # Root children never exceed the widening limit for the root's visits.
    n_root_children = (~np.isnan(result.actions)).sum(axis=1)
    assert (n_root_children <= widen_limit(np.array(12), config.widening_k, config.widening_alpha)).all()
    # Inside the tree, every simulation through an inner node went on to one of its children.
    for tree in range(trees.n):
        for node in range(1, trees.size[tree]):
            kids = trees.children[tree, node, : trees.n_children[tree, node]]
            if len(kids):
                assert trees.visits[tree, kids].sum() == trees.visits[tree, node]
    np.testing.assert_allclose(result.target.sum(axis=1), 1.0)
    assert result.model_rows == 3 * 12 * config.depth


def test_same_seed_same_actions(task):
    config = preset("paper", simulations=8, wave=4)
    a, b = GuidedMCTS(config).search(task), GuidedMCTS(config).search(task)
    np.testing.assert_array_equal(a.actions, b.actions)
    np.testing.assert_array_equal(a.action, b.action)
    c = GuidedMCTS(config.replace(seed=1)).search(task)
    assert not np.array_equal(a.actions, c.actions)


@pytest.mark.parametrize("name", ["paper", "guided-mcts"])
def test_sigma_zero_plays_exactly_the_pid(model, segment_files, reference, name):
    config = preset(name, sigma=0.0, simulations=4, wave=4, depth=2, horizon=3)
    if config.handover:  # the held plan is a candidate beside the draws: without it every candidate is the PID's
        config = config.replace(handover=False)
    results = evaluate(model, segment_files[:2], lambda sim: Planner(sim, config))
    for r in results:
        assert r["total_cost"] == pytest.approx(reference["pid"][r["name"]]["total_cost"], abs=1e-9)


def test_searching_leaves_the_official_stream_untouched(task, model, segment_files, reference):
    search = GuidedMCTS(preset("paper", simulations=6, wave=3, horizon=2))
    live = ControlTask.start(model, [read_segment(f) for f in segment_files[:2]])
    while not live.done:
        if live.sim.t % 50 == 0:
            search.search(live)
        live.step(live.expert_action())
    costs = live.sim.costs()["total_cost"]
    for i, f in enumerate(segment_files[:2]):
        assert costs[i] == pytest.approx(reference["pid"][f.name]["total_cost"], abs=1e-9)


def test_expected_transitions_are_the_mean_of_sampled_ones(task):
    before = task.sim.lataccel.copy()
    a, b = (task.branch(np.arange(3), np.random.default_rng(seed), expected=True) for seed in (1, 2))
    for _ in range(10):
        a.step(a.expert_action())
        b.step(b.expert_action())
    np.testing.assert_array_equal(a.sim.lataccel, b.sim.lataccel)  # no sampling noise, whatever the generator
    np.testing.assert_array_equal(task.sim.lataccel, before)

    draws = 4000
    sampled = task.branch(np.repeat(np.arange(3), draws), np.random.default_rng(0))
    expected = task.branch(np.arange(3), np.random.default_rng(0), expected=True)
    sampled.step(sampled.expert_action())
    expected.step(expected.expert_action())
    values = sampled.sim.current.reshape(3, draws)
    error = np.abs(values.mean(axis=1) - expected.sim.current)
    assert (error < 4 * values.std(axis=1) / np.sqrt(draws) + 1e-9).all()


def test_warm_start_offers_the_prior_then_the_previous_plan(task):
    search = GuidedMCTS(preset("guided-mcts-v1", simulations=5, wave=5, horizon=3))
    first = search.search(task)
    pid = task.expert_action()
    second = search.search(task)
    np.testing.assert_allclose(second.actions[:, 0], pid)
    np.testing.assert_allclose(second.actions[:, 1], np.clip(first.action, -2, 2))
    assert np.isfinite(second.actions).all() and (second.visits == 1).all()  # one deterministic visit per child
    assert (first.action != pid).any()  # the search does move off the PID


def test_the_default_plays_the_softmax_weighted_mean_of_its_root_actions(task):
    config = preset("guided-mcts", simulations=8, wave=8, horizon=3)
    assert config.choose == "mean"
    result = GuidedMCTS(config).search(task)
    weights = np.exp((result.q - result.q.max(axis=1, keepdims=True)) / config.temperature)
    expected = (weights * result.actions).sum(axis=1) / weights.sum(axis=1)
    np.testing.assert_allclose(result.action, expected, rtol=0, atol=1e-12)
    best = result.actions[np.arange(3), np.argmax(result.q, axis=1)]
    assert not np.allclose(result.action, best)  # not the argmax


def test_refine_draws_later_waves_around_the_best_child(task):
    config = preset("guided-mcts-v1", simulations=8, wave=4, horizon=3, refine=True, sigma=0.05)
    result = GuidedMCTS(config).search(task)
    first, later = slice(0, 4), slice(4, 8)
    best = result.actions[np.arange(3), np.argmax(result.q[:, first], axis=1)]
    assert (np.abs(result.actions[:, later] - best[:, None]) < 5 * config.sigma / 2).all()
    spread = GuidedMCTS(config.replace(refine=False)).search(task).actions[:, later]
    assert np.abs(spread - best[:, None]).max() > np.abs(result.actions[:, later] - best[:, None]).max()


def test_settings_are_checked():
    with pytest.raises(AGCError, match="unknown search setting"):
        preset("paper", sims=3)
    with pytest.raises(AGCError, match="unknown search preset"):
        preset("alphago")
    with pytest.raises(AGCError, match="depth"):
        SearchConfig(depth=0)
    with pytest.raises(AGCError, match="needs a policy"):
        GuidedMCTS(SearchConfig(prior="policy"))
    # a plan's offsets are from its prior's closed loop: offsets from the policy added to the PID's rollout diverged
    # (guided-mcts around a trained policy with PID rollouts: 32,757 on four training segments; 41.49 with its rollout)
    with pytest.raises(AGCError, match="rollout must be the prior's law"):
        preset("guided-mcts", prior="policy")
    assert preset("guided-mcts", prior="policy", rollout="policy", gradient_steps=0).rollout == "policy"
    with pytest.raises(AGCError, match="carry needs plan"):
        preset("guided-mcts", carry=2, warm_start=False)
    assert PRESETS["guided-mcts"] == PRESETS["guided-mcts-v10"]  # the default, under its versioned name too
    assert set(PRESETS) >= {
        "paper",
        "guided-mcts",
        "guided-mcts-v1",
        "guided-mcts-v2",
        "guided-mcts-v3",
        "guided-mcts-v4",
        "guided-mcts-v5",
        "guided-mcts-v6",
        "guided-mcts-v7",
        "guided-mcts-v8",
        "guided-mcts-v9",
        "guided-mcts-v10",
        "mcts",
        "ablation-no-sampling",
        "ablation-no-rollouts",
    }


def test_plans_warm_start_from_the_played_plan_shifted_by_one_step(task):
    config = preset("guided-mcts", plan=4, knots=2, simulations=6, wave=6, horizon=3)
    search = GuidedMCTS(config)
    first = search.search(task)
    played = search.previous.copy()
    np.testing.assert_array_equal(played[:, :-1], (first.target[:, :, None] * search.plans[:, 1:7]).sum(1)[:, 1:])
    second = search.search(task)
    np.testing.assert_allclose(second.actions[:, 0], task.expert_action())  # the prior's own plan: all zero offsets
    assert (search.plans[:, 1] == 0).all()
    np.testing.assert_allclose(search.plans[:, 2], played)  # then the last played plan, shifted by one step
    assert (np.abs(np.diff(search.plans[:, 3:7], axis=2)) > 0).all()  # draws are plans, not one held offset


def test_handover_centres_the_first_search_on_holding_the_estimated_last_warmup_steer(model, segment_files):
    task = ControlTask.start(model, [read_segment(f) for f in segment_files[:3]])
    config = preset("guided-mcts", simulations=4, wave=4, horizon=3, gradient_steps=0, gauss_newton=False, handover=True)
    search = GuidedMCTS(config)
    first = search.search(task)
    held = shipped()(task.sim.data, task.sim.seg)[:, -1]  # the estimate of the warm-up's last steer, step 99
    pid = task.expert_action()
    assert (np.abs(held - pid) > 0.1).any()  # the PID asks for another steer at the handover
    np.testing.assert_allclose(first.actions[:, 0], pid)  # the prior's own action first
    np.testing.assert_allclose(first.actions[:, 1], held)  # then the plan that holds the car's steer
    np.testing.assert_allclose(search.plans[:, 2], np.repeat((held - pid)[:, None], config.plan, axis=1))
    np.testing.assert_allclose(GuidedMCTS(config.replace(handover=False)).search(task).actions[:, 1], pid)
    task.step(first.action)
    second = search.search(task)  # later searches warm-start from the played plan as before
    assert not np.allclose(second.actions[:, 1], shipped()(task.sim.data, task.sim.seg)[:, -1])
    with pytest.raises(AGCError, match="handover needs"):
        preset("guided-mcts", handover=True, warmup_steers=False, warmup_offset=False)


def test_carry_offers_the_last_searchs_best_plans_again_shifted_by_one_step(task):
    config = preset("guided-mcts", plan=4, knots=2, simulations=8, wave=8, horizon=3, carry=3)
    search = GuidedMCTS(config)
    first = search.search(task)
    ranked = np.argsort(-np.nan_to_num(first.q, nan=-np.inf), axis=1)[:, :3]
    best = np.take_along_axis(first.plans, ranked[..., None], axis=1)
    search.search(task)
    np.testing.assert_allclose(search.plans[:, 3:6, :-1], best[:, :, 1:])  # after the prior and the played plan
    np.testing.assert_allclose(search.plans[:, 3:6, -1], best[:, :, -1])  # the last offset held
    plain = GuidedMCTS(config.replace(carry=0))
    plain.search(task)
    plain.search(task)
    assert not np.allclose(plain.plans[:, 3:6], search.plans[:, 3:6])


def test_the_result_holds_each_root_childs_plan(task):
    config = preset("guided-mcts", simulations=6, wave=3, horizon=3)
    result = GuidedMCTS(config).search(task)
    assert result.plans.shape == (*result.actions.shape, config.plan)
    pid = task.expert_action()[:, None]
    np.testing.assert_allclose(result.actions, np.clip(pid + result.plans[..., 0], -2, 2))  # a child plays its plan's first
    assert (result.plans[:, 0] == 0).all()  # the prior's own plan first
    assert (np.abs(np.diff(result.plans[:, 2], axis=1)) > 0).all()  # the draws vary along the plan


def test_recentre_narrows_later_waves_around_the_weighted_mean_plan(task):
    config = preset("guided-mcts", plan=4, simulations=12, wave=4, horizon=3, sigma=0.1, recentre=True, sigma_decay=0.25)
    narrow, wide = GuidedMCTS(config), GuidedMCTS(config.replace(recentre=False))
    narrow.search(task)
    wide.search(task)
    last = slice(9, 13)  # the third wave's children
    assert np.std(narrow.plans[:, last], axis=1).max() < np.std(wide.plans[:, last], axis=1).min()


@pytest.mark.parametrize("penalty", ["smooth_cost", "variance_cost"])
def test_penalties_lower_every_childs_q_in_proportion_to_their_weight(task, penalty):
    """The same children (the draws do not depend on the penalty), each Q lowered by weight x its own penalty sum."""
    q = {}
    for weight in (0.0, 1.0, 2.0):
        config = preset("guided-mcts", plan=4, simulations=6, wave=6, horizon=5, sigma=0.2, **{penalty: weight})
        result = GuidedMCTS(config).search(task)
        q[weight] = result.q
        assert np.isfinite(result.actions).all()
    drop = q[0.0] - q[1.0]
    assert (drop > 0).all()
    np.testing.assert_allclose(q[0.0] - q[2.0], 2 * drop, rtol=1e-9)


def test_leaf_value_adds_the_discounted_estimate_at_each_rollouts_end(task):
    """One wave, so the same children whatever the weight: each Q moves by weight x gamma^levels x the leaf's value."""
    config = preset("guided-mcts", plan=4, simulations=6, wave=6, horizon=5, sigma=0.2)
    levels = config.depth + config.horizon
    q = {}
    for weight in (0.0, 0.5, 1.0):
        search = GuidedMCTS(config.replace(leaf_value=weight), value=lambda obs: np.full(len(obs), -2.0))
        q[weight] = search.search(task).q
    for weight in (0.5, 1.0):
        np.testing.assert_allclose(q[weight] - q[0.0], weight * config.gamma**levels * -2.0, rtol=1e-9)
    with pytest.raises(AGCError, match="needs a value function"):
        GuidedMCTS(config.replace(leaf_value=1.0))
    with pytest.raises(AGCError, match="leaf_value adds to rollouts"):
        preset("paper", rollout="value", leaf_value=1.0)


def test_residuals_square_sum_to_minus_each_childs_return(task):
    config = preset("guided-mcts", plan=4, knots=2, simulations=8, wave=4, horizon=4, gradient_steps=0)
    search = GuidedMCTS(config)
    result = search.search(task)
    assert (result.visits == 1).all()  # one child per simulation: each Q is one return
    np.testing.assert_allclose((search.residuals[:, 1:9] ** 2).sum(axis=2), -result.q, rtol=1e-12, atol=1e-12)


def test_nearest_tokens_keep_the_expected_path_on_the_sampled_mean(task):
    """Fed back as the official tokenizer's token (the bin at or above the value), an expected-value PID rollout drifts
    above the mean of sampled ones; fed back as the nearest token, it stays near it (states at three times, steps 5-15
    of each rollout)."""
    samples, rng = 256, np.random.default_rng(0)
    walker = task.branch(np.arange(len(task)), rng)  # the fixture stays where it is
    drift = {False: [], True: []}
    for stop in (150, 250, 350):
        while walker.sim.t < stop:
            walker.step(walker.expert_action())
        sampled = walker.branch(np.repeat(np.arange(len(task)), samples), rng)
        expected = {n: walker.branch(np.arange(len(task)), rng, expected=True, nearest=n) for n in (False, True)}
        for step in range(15):
            for branch in (sampled, *expected.values()):
                branch.step(branch.expert_action())
            mean = sampled.sim.current.reshape(len(task), samples).mean(axis=1)
            for nearest, branch in expected.items():
                if step >= 5:
                    drift[nearest].append(branch.sim.current - mean)
    official, nearest = np.mean(drift[False]), np.mean(drift[True])
    assert official > 0.01
    assert abs(nearest) < official / 3


def test_gauss_newton_step_minimises_an_exactly_linear_model():
    rng = np.random.default_rng(0)
    g, r0 = rng.normal(size=(3, 12, 4)), rng.normal(size=(3, 12))
    coords = rng.normal(size=(3, 7, 4))
    coords[np.arange(3), [0, 2, 5]] = 0  # each root's reference child
    residuals = r0[:, None] + np.einsum("rjk,rmk->rmj", g, coords)
    seen = np.ones((3, 7), dtype=bool)
    step = gauss_newton_step(coords, residuals, seen, np.array([0, 2, 5]), damping=0.0)
    expected = np.stack([np.linalg.lstsq(g[i], -r0[i], rcond=None)[0] for i in range(3)])
    np.testing.assert_allclose(step, expected, rtol=1e-6, atol=1e-8)
    seen[:, 3:] = False  # four children cannot fit four knots: no step
    assert (gauss_newton_step(coords, residuals, seen, np.array([0, 2, 0]), damping=0.0) == 0).all()


def test_gauss_newton_offers_its_plans_first_in_later_waves(task):
    config = preset("guided-mcts", plan=4, knots=2, simulations=8, wave=4, horizon=4, gradient_steps=0)
    search = GuidedMCTS(config)
    search.search(task)
    newton, half = search.plans[:, 5], search.plans[:, 6]  # the second wave's first two children
    first_wave = search.plans[:, 1:5]
    assert not np.isclose(newton[:, None], first_wave).all(axis=2).any()  # a new plan, not a copy of a child
    q = -(search.residuals[:, 1:5] ** 2).sum(axis=2)
    best = first_wave[np.arange(len(first_wave)), np.argmax(q, axis=1)]
    np.testing.assert_allclose(half, (newton + best) / 2)
    with pytest.raises(AGCError, match="gauss_newton needs"):
        preset("guided-mcts", transitions="sample", gauss_newton=True)


@pytest.mark.parametrize("refine", ["none", "gauss_newton", "gradient"])
def test_a_root_searches_the_same_alone_or_beside_others(model, segment_files, refine):
    segments = [read_segment(f) for f in segment_files[:3]]
    settings = {"none": {"gauss_newton": False, "gradient_steps": 0}, "gauss_newton": {"gradient_steps": 0}, "gradient": {}}
    config = preset("guided-mcts", plan=3, simulations=6, wave=3, horizon=3, recentre=True, **settings[refine])
    results = []
    for group in (segments, segments[1:2]):
        task = ControlTask.start(model, group)
        results.append(GuidedMCTS(config).search(task))
    if refine != "gradient":
        np.testing.assert_array_equal(results[0].actions[1], results[1].actions[0])
        np.testing.assert_array_equal(results[0].q[1], results[1].q[0])
    else:  # torch's float32 kernels round by batch size: the twin's refined child agrees to its last bits only
        np.testing.assert_allclose(results[0].actions[1], results[1].actions[0], rtol=0, atol=1e-5)
        np.testing.assert_allclose(results[0].q[1], results[1].q[0], rtol=1e-5)
        first_wave = slice(0, config.wave)  # onnxruntime's children before the twin's refinement: the same bits
        np.testing.assert_array_equal(results[0].actions[1, first_wave], results[1].actions[0, first_wave])


def test_setting_types_are_checked():
    for bad, message in [
        ({"simulations": "many"}, "simulations must be an integer"),
        ({"recentre": "yes"}, "recentre must be true or false"),
        ({"sigma": "wide"}, "sigma must be a number"),
        ({"depth": True}, "depth must be an integer"),
    ]:
        with pytest.raises(AGCError, match=message):
            preset("guided-mcts", **bad)
    assert preset("guided-mcts", sigma=1).sigma == 1.0 and isinstance(preset("guided-mcts", sigma=1).sigma, float)
    with pytest.raises(AGCError, match="plans need"):
        preset("mcts", plan=4)
