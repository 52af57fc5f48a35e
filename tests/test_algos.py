"""The algorithms through SB3's contract: tiny end-to-end training, save/load, predict and evaluate_policy."""

import json
import subprocess
import sys

import numpy as np
import pytest
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_agc.algos import AlphaGoControl, AlphaZeroControl
from sb3_agc.envs import TinyPhysicsVecEnv
from sb3_agc.errors import AGCError
from sb3_agc.zoo import ALGOS, canonical, get_algo

SEARCH = {"n_workers": 2, "episode_steps": 4, "batch_size": 8, "n_epochs": 1, "mcts_simulations": 3, "mcts_depth": 2}
TINY = {
    "AlphaGoControl": {**SEARCH, "bc_steps": 2, "search_kwargs": {"samples": 2, "horizon": 2, "common_noise": True}},
    "AlphaZeroControl": SEARCH,
    "PPO": {"n_steps": 8, "batch_size": 16, "n_epochs": 1},
    "SAC": {"learning_starts": 4, "batch_size": 8},
    "TD3": {"learning_starts": 4, "batch_size": 8},
}


@pytest.fixture(scope="module")
def env():
    return TinyPhysicsVecEnv(2, seed=0)


@pytest.mark.parametrize("name", list(ALGOS))
def test_trains_saves_and_loads(name, env, tmp_path):
    cls = get_algo(name)
    model = cls("MlpPolicy", env, seed=0, **TINY[name])
    model.learn(16)
    assert model.num_timesteps >= 16
    obs = env.reset()
    actions, _ = model.predict(obs, deterministic=True)
    assert actions.shape == (2, 1) and np.isfinite(actions).all()

    path = tmp_path / "model.zip"
    model.save(path)
    np.save(tmp_path / "obs.npy", obs)
    # A fresh process with no env: load and predict from the .zip alone.
    code = (
        "import sys, json, numpy as np; import sb3_agc.zoo as z; "
        f"m = z.get_algo({name!r}).load(sys.argv[1]); "
        "a, _ = m.predict(np.load(sys.argv[2]), deterministic=True); print(json.dumps(a.tolist()))"
    )
    out = subprocess.run([sys.executable, "-c", code, str(path), str(tmp_path / "obs.npy")], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    np.testing.assert_array_equal(np.array(json.loads(out.stdout.strip().splitlines()[-1]), dtype=np.float32), actions)

    mean, _ = evaluate_policy(cls.load(path), env, n_eval_episodes=2)
    assert np.isfinite(mean) and mean < 0


def test_search_learner_counts_env_steps_and_rows(env):
    model = AlphaGoControl("MlpPolicy", env, seed=0, **TINY["AlphaGoControl"])
    rows = env.model.rows
    model.learn(8)
    assert model.num_timesteps == 8  # 2 workers x 4 searched control steps
    assert model.model_rows > 8 * 3 * 2  # every simulation's rows count against the learner
    assert env.model.rows - rows >= model.model_rows
    config = model.search_config()
    assert (config.prior, config.rollout, config.guided_tree) == ("pid", "pid", True)
    assert model.policy.log_std.detach().numpy().tolist() == pytest.approx([-2.0], abs=0.1)


def test_search_state_is_not_saved(env, tmp_path):
    model = AlphaGoControl("MlpPolicy", env, seed=0, **TINY["AlphaGoControl"])
    model.learn(8)
    model.save(tmp_path / "m.zip")
    loaded = AlphaGoControl.load(tmp_path / "m.zip")
    assert loaded.buffer is None and loaded.env is None
    assert loaded.search_config() == model.search_config()


def test_alphazero_uses_no_pid(env):
    config = AlphaZeroControl("MlpPolicy", env, **SEARCH).search_config()
    assert (config.prior, config.rollout, config.guided_tree) == ("policy", "value", False)
    with pytest.raises(ValueError, match="no PID"):
        AlphaZeroControl("MlpPolicy", env, rollout="pid")


def test_registry_names():
    assert canonical("alphagocontrol") == canonical("AGC") == "AlphaGoControl"
    assert canonical("a0c") == "AlphaZeroControl"
    assert canonical("ppo") == "PPO"
    with pytest.raises(AGCError, match="unknown algorithm"):
        canonical("dqn")
