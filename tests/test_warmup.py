"""The warm-up steer estimator: it reads only what a controller is shown, it estimates, and the search plans on it."""

import dataclasses

import numpy as np
import pytest

from sb3_agc.algos import AlphaGoControl
from sb3_agc.envs import TinyPhysicsVecEnv
from sb3_agc.envs.task import WARMUP_SHOWN, ControlTask, warmup_estimates
from sb3_agc.errors import AGCError
from sb3_agc.search import GuidedMCTS, mcts, preset
from sb3_agc.sim.constants import CONTROL_START_IDX
from sb3_agc.sim.segments import SegmentBatch, read_segment
from sb3_agc.sim.warmup import ESTIMATED, OFFSET_SD, SteerEstimator, fit, offset_posterior, refine


@pytest.fixture(scope="module")
def segments(segment_files):
    return [read_segment(f) for f in segment_files]


def test_the_shipped_estimator_estimates_the_logged_steers(segments):
    data = SegmentBatch.stack(segments)
    steer = data.steer[:, ESTIMATED]
    estimate = SteerEstimator.load()(data, np.arange(len(segments)))
    assert estimate.shape == steer.shape
    # fitted on the training segments, never on these: within a third of the steers' own spread
    assert np.sqrt(np.mean((estimate - steer) ** 2)) < 0.35 * np.sqrt(np.mean(steer**2))


def test_an_estimate_reads_neither_a_steer_nor_a_step_that_the_first_control_step_does_not_show(segments):
    estimator = fit(segments[:8])
    data = SegmentBatch.stack(segments[8:])
    rows = np.arange(len(segments) - 8)
    hidden = dataclasses.replace(
        data,
        steer=np.zeros_like(data.steer),
        **{
            c: np.where(np.arange(data.target.shape[1]) > CONTROL_START_IDX + 49, 9.0, getattr(data, c))
            for c in ("target", "roll_lataccel", "v_ego", "a_ego")
        },
    )
    np.testing.assert_array_equal(estimator(hidden, rows), estimator(data, rows))
    shown = dataclasses.replace(data, target=data.target + (np.arange(data.target.shape[1]) == CONTROL_START_IDX + 5))
    assert not np.array_equal(estimator(shown, rows), estimator(data, rows))  # the plan's early steps are read


def test_the_search_branches_hold_the_estimates_while_the_warm_up_is_in_the_context(model, segments):
    task = ControlTask.start(model, segments[:2])
    played = task.sim.action.copy()
    search = GuidedMCTS(preset("guided-mcts", warmup_steers=True, simulations=2, wave=2, horizon=2))
    search.search(task)
    np.testing.assert_array_equal(task.sim.action, played)  # the real simulator keeps the logged steers it played
    np.testing.assert_array_equal(search.warmup[:, 0], SteerEstimator.load()(task.sim.data, task.sim.seg))
    branch = task.branch(np.array([1, 0]), np.random.default_rng(0), warmup=search.warmup[[1, 0], 0])
    np.testing.assert_array_equal(branch.sim.action[:, ESTIMATED], search.warmup[[1, 0], 0])
    while task.sim.t < CONTROL_START_IDX + 20:
        task.step(task.expert_action())
    search.search(task)
    assert search.warmup is None  # the warm-up steers have left the context


def test_the_simulators_outputs_refine_the_estimates_without_a_logged_steer(model, segments):
    task = ControlTask.start(model, segments)
    estimates = SteerEstimator.load()(task.sim.data, task.sim.seg)
    first, weights = refine(task.sim, estimates)
    np.testing.assert_array_equal(first[:, 0], estimates)  # nothing observed yet at the first step
    np.testing.assert_array_equal(weights, [1.0])
    while task.sim.t < CONTROL_START_IDX + 10:
        task.step(task.expert_action())
    rows = model.rows
    refined = refine(task.sim, estimates)[0][:, 0]
    assert model.rows - rows == len(segments) * 25 * 10  # every offset of the grid on each observed step, counted
    logged = task.sim.data.steer[:, ESTIMATED]
    assert np.sqrt(np.mean((refined - logged) ** 2)) < 0.5 * np.sqrt(np.mean((estimates - logged) ** 2))
    offsets = (refined - estimates)[:, 0]
    np.testing.assert_allclose(refined - estimates, np.repeat(offsets[:, None], len(ESTIMATED), axis=1), atol=1e-12)
    task.sim.action[:, :CONTROL_START_IDX] = 0.0  # what the simulator played in the warm-up is never read
    task.sim.data = dataclasses.replace(task.sim.data, steer=np.zeros_like(task.sim.data.steer))
    np.testing.assert_array_equal(refine(task.sim, estimates)[0][:, 0], refined)


def test_draws_of_the_offset_span_its_posterior_and_narrow_as_the_simulator_answers(model, segments):
    task = ControlTask.start(model, segments)
    estimates = SteerEstimator.load()(task.sim.data, task.sim.seg)
    mean, sd = offset_posterior(task.sim, estimates)
    np.testing.assert_array_equal(mean, 0.0)
    np.testing.assert_allclose(sd, OFFSET_SD, rtol=0.01)  # the prior on its grid
    draws, weights = refine(task.sim, estimates, draws=3)
    assert draws.shape == (len(segments), 3, len(ESTIMATED))
    np.testing.assert_allclose(weights, [1 / 6, 2 / 3, 1 / 6])
    nodes = sd[:, None, None] * np.array([-(3**0.5), 0, 3**0.5])[:, None]  # the 3-point rule's nodes, in sds
    np.testing.assert_allclose(draws - estimates[:, None], np.broadcast_to(nodes, draws.shape), atol=1e-12)
    while task.sim.t < CONTROL_START_IDX + 10:
        task.step(task.expert_action())
    later_mean, later_sd = offset_posterior(task.sim, estimates)
    assert np.all(later_sd < 0.5 * OFFSET_SD)
    draws, weights = refine(task.sim, estimates, draws=3)
    centre = refine(task.sim, estimates)[0][:, 0]
    np.testing.assert_allclose(draws[:, 1], centre)  # the middle node is the posterior mean
    assert np.all(draws[:, 0, 0] <= centre[:, 0]) and np.all(draws[:, 2, 0] >= centre[:, 0])


def test_a_bad_estimator_file_is_one_error(tmp_path):
    bad = tmp_path / "bad.npz"
    bad.write_text("not numpy")
    with pytest.raises(AGCError, match="not a warm-up steer estimator"):
        SteerEstimator.load(bad)


def test_observations_can_show_the_estimates_in_place_of_the_hidden_warm_up_steers(model, segments):
    plain = ControlTask.start(model, segments[:3])
    task = ControlTask.start(model, segments[:3], warmup_steers=True)
    steers = slice(201, 251)  # the observation's last 50 steers (sb3_agc.envs.features)
    estimates = SteerEstimator.load()(task.sim.data, task.sim.seg, WARMUP_SHOWN)
    np.testing.assert_array_equal(task.observe()[:, steers], estimates.astype(np.float32))
    assert not plain.observe()[:, steers].any()  # the default shows 0 there, as models trained on it expect
    others = np.delete(np.arange(task.observe().shape[1]), np.arange(201, 251))
    np.testing.assert_array_equal(task.observe()[:, others], plain.observe()[:, others])
    for _ in range(30):
        task.step(task.expert_action())
    obs = task.observe()[:, steers]
    np.testing.assert_array_equal(obs[:, :20], estimates[:, 30:].astype(np.float32))  # they slide out of the history
    np.testing.assert_array_equal(obs[:, 20:], task.sim.action[:, CONTROL_START_IDX : task.sim.t].astype(np.float32))
    branch = task.branch(np.array([2, 0]), np.random.default_rng(0))
    np.testing.assert_array_equal(branch.observe(), task.observe()[[2, 0]])


def test_a_learner_and_its_env_must_agree_on_the_observation(model):
    env = TinyPhysicsVecEnv(2, model=model, warmup_steers=True)
    np.testing.assert_array_equal(env.reset()[:, 201:251], warmup_estimates(env.task.sim).astype(np.float32))
    assert AlphaGoControl("ResidualPolicy", env, n_workers=2).warmup_steers  # by default it follows its env
    assert not AlphaGoControl("ResidualPolicy", TinyPhysicsVecEnv(2, model=model), n_workers=2).warmup_steers
    with pytest.raises(ValueError, match="warmup_steers"):
        AlphaGoControl("ResidualPolicy", TinyPhysicsVecEnv(2, model=model), warmup_steers=True, n_workers=2)
    learner = AlphaGoControl("ResidualPolicy", env, n_workers=2)
    learner.set_env(TinyPhysicsVecEnv(2, model=model))
    with pytest.raises(AGCError, match="warmup_steers"):  # an env swapped in later is checked when it learns
        learner.learn(2)


def test_a_search_over_draws_of_the_offset_backs_up_their_weighted_mean(model, segments, monkeypatch):
    task = ControlTask.start(model, segments[:2])
    while task.sim.t < CONTROL_START_IDX + 3:
        task.step(task.expert_action())
    config = preset("guided-mcts", simulations=4, wave=2, horizon=2, gradient_steps=0)  # the twin refines on one draw
    single = GuidedMCTS(config).search(task)
    draws = GuidedMCTS(config.replace(warmup_draws=3)).search(task)
    assert not np.array_equal(draws.q, single.q)  # the plans are scored on other warm-up steers too
    # three copies of the posterior mean: the weighted mean of equal returns is the one draw's return
    monkeypatch.setattr(mcts, "refine", lambda sim, est, n: (np.repeat(refine(sim, est)[0], n, axis=1), np.full(n, 1 / n)))
    rows = model.rows
    copies = GuidedMCTS(config.replace(warmup_draws=3)).search(task)
    np.testing.assert_allclose(copies.q, single.q, rtol=1e-12)
    refine_rows = 2 * 25 * 3  # the posterior's grid on each of the three observed steps
    assert copies.model_rows - refine_rows == 3 * (single.model_rows - refine_rows)
    assert model.rows - rows == copies.model_rows
