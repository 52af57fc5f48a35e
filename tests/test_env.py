"""TinyPhysics-v0 and the batched VecEnv: the SB3 contract, exact returns, the PID prior and the layout."""

import gymnasium as gym
import numpy as np
import pytest
import torch as th
from stable_baselines3 import PPO
from stable_baselines3.common.env_checker import check_env

import sb3_agc  # noqa: F401  (registers the env)
from sb3_agc.controllers import OFFICIAL_GAINS
from sb3_agc.envs import EPISODE_STEPS, OBS_SIZE, TinyPhysicsVecEnv
from sb3_agc.envs.features import INTEGRAL_SCALE, PLAN_STEPS


def run_expert(env):
    obs, info = env.reset(seed=0)
    ret, steps, done = 0.0, 0, False
    while not done:
        obs, reward, done, truncated, info = env.step(env.unwrapped.expert_action())
        ret += reward
        steps += 1
        assert not truncated
    return ret, steps, info


def test_check_env():
    env = gym.make("TinyPhysics-v0", segment="00001.csv")
    with pytest.warns(UserWarning, match="symmetric"):  # the challenge's steer range is [-2, 2]
        check_env(env.unwrapped)
    assert env.observation_space.shape == (OBS_SIZE,) == (304,)
    assert env.action_space.low.tolist() == [-2.0] and env.action_space.high.tolist() == [2.0]


def test_expert_episode_return_is_minus_the_official_cost(reference):
    env = gym.make("TinyPhysics-v0", segment="00000.csv")
    ret, steps, info = run_expert(env)
    official = reference["pid"]["00000.csv"]
    assert steps == EPISODE_STEPS == 400
    assert info["cost"] == pytest.approx(official, abs=1e-9)
    assert ret == pytest.approx(-official["total_cost"], abs=1e-9)


def test_reset_samples_segments():
    env = gym.make("TinyPhysics-v0")
    names = {env.reset(seed=s)[1]["segment"] for s in range(8)}
    assert len(names) > 2
    assert env.reset(seed=3)[1]["segment"] == env.reset(seed=3)[1]["segment"]


def test_pid_is_linear_in_the_last_features():
    env = gym.make("TinyPhysics-v0", segment="00002.csv")
    obs, _ = env.reset(seed=0)
    for _ in range(30):
        error, integral, prev_error = obs[301], obs[302] / INTEGRAL_SCALE, obs[303]
        p, i, d = OFFICIAL_GAINS
        assert env.unwrapped.expert_action()[0] == pytest.approx(p * error + i * integral + d * (error - prev_error), abs=1e-5)
        assert obs[0] - obs[1] == pytest.approx(error, abs=1e-6)
        obs, *_ = env.step(np.array([0.1], dtype=np.float32))


def test_vec_env_expert_matches_reference(reference):
    env = TinyPhysicsVecEnv(6, seed=0)
    env.reset()
    names = list(env.task.sim.data.names)
    calls = env.model.calls
    for step in range(EPISODE_STEPS):
        obs, rewards, dones, infos = env.step(env.expert_action())
        assert dones.all() == (step == EPISODE_STEPS - 1)
    for name, info in zip(names, infos, strict=True):
        assert info["cost"]["total_cost"] == pytest.approx(reference["pid"][name]["total_cost"], abs=1e-9)
        assert info["terminal_observation"].shape == (OBS_SIZE,)
    # One model call per step for all six rows (the reset's warm-up of the next episode included).
    assert env.model.calls - calls == EPISODE_STEPS + 80
    assert obs.shape == (6, OBS_SIZE)


def test_ppo_learns_on_the_vec_env():
    env = TinyPhysicsVecEnv(4, seed=0)
    model = PPO("MlpPolicy", env, n_steps=16, batch_size=32, n_epochs=1, seed=0)
    before = [p.detach().clone() for p in model.policy.parameters()]
    model.learn(64)
    assert model.num_timesteps == 64
    assert any(not th.equal(old, new) for old, new in zip(before, model.policy.parameters(), strict=True))  # it updated
    action, _ = model.predict(env.reset(), deterministic=True)
    assert action.shape == (4, 1) and np.isfinite(action).all() and (np.abs(action) <= 2).all()


TARGETS = slice(5, 5 + PLAN_STEPS)  # the observation's future-plan targets


def test_a_branch_is_shown_no_data_past_its_roots_future_plan(task):
    """A search's imagined steps see the future plan the controller was given at the root, its last row repeated
    (as a challenge controller, which has only that plan, sees it), never the segment's later rows."""
    t, rows = task.sim.t, np.arange(len(task))
    own = task.sim.data.target[task.sim.seg, t + 1 : t + 1 + PLAN_STEPS]
    np.testing.assert_array_equal(task.observe()[:, TARGETS], own.astype(np.float32))  # observations are float32
    branch = task.branch(rows, np.random.default_rng(0))
    for _ in range(5):
        branch.replay(branch.expert_action(), branch.sim.current)
    shown = branch.sim.data.target[branch.sim.seg, t + 6 : t + 1 + PLAN_STEPS]
    last = branch.sim.data.target[branch.sim.seg, t + PLAN_STEPS]
    expected = np.concatenate([shown, np.repeat(last[:, None], 5, 1)], 1)
    np.testing.assert_array_equal(branch.observe()[:, TARGETS], expected.astype(np.float32))
    deeper = branch.branch(rows, np.random.default_rng(1))  # a branch of a branch keeps the root's plan
    np.testing.assert_array_equal(deeper.observe(), branch.observe())
    assert (task.sim.data.target[task.sim.seg, t + PLAN_STEPS + 1 : t + PLAN_STEPS + 6] != last[:, None]).any()
