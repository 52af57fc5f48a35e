"""The baselines' head start (residual actors, PID cloning), normalisation, row budgets and data flags, on tiny budgets."""

import shutil

import numpy as np
import pytest
import yaml
from agc_zoo.main import app
from conftest import DATA_DIR
from stable_baselines3 import PPO
from typer.testing import CliRunner

from sb3_agc.algos.cloning import pid_rollouts
from sb3_agc.controllers import controller_factory
from sb3_agc.envs import TinyPhysicsVecEnv
from sb3_agc.envs.controller import PolicyController
from sb3_agc.errors import AGCError
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import read_segment
from sb3_agc.zoo.baselines import head_start, policy_class, saved_normalization
from sb3_agc.zoo.evaluation import load_trained, make_factory, policy_function
from sb3_agc.zoo.registry import get_algo

runner = CliRunner()
ALGOS = ["PPO", "SAC", "TD3"]
TINY = {
    "PPO": ["n_envs:2", "n_steps:8", "batch_size:16", "n_epochs:1", "eval_freq:16"],
    "SAC": ["n_envs:2", "batch_size:16", "gradient_steps:1", "eval_freq:16"],
    "TD3": ["n_envs:2", "batch_size:16", "gradient_steps:1", "eval_freq:16"],
}


@pytest.fixture(scope="module")
def folders(tmp_path_factory):
    """Training (four segments) and held-back (two others) folders."""
    root = tmp_path_factory.mktemp("data")
    files = sorted(DATA_DIR.glob("*.csv"))
    for name, chosen in (("train", files[2:6]), ("eval", files[:2])):
        (root / name).mkdir()
        for f in chosen:
            shutil.copy(f, root / name / f.name)
    return root / "train", root / "eval"


def train(tmp_path, algo: str, *options: str, params: tuple[str, ...] = ()):
    args = ["train", algo, "-n", "32", "-f", str(tmp_path / "logs"), "--synthetic", "0", *options]
    return runner.invoke(app, [*args, "-params", *TINY[algo], *params], catch_exceptions=False)


@pytest.mark.parametrize("algo", ALGOS)
def test_residual_policies_start_at_the_pid(algo, model, folders):
    segments = [read_segment(f) for f in sorted(folders[1].glob("*.csv"))]
    env = TinyPhysicsVecEnv(2, model=model, segments=segments)
    learner = get_algo(algo)(policy_class(algo, "ResidualPolicy"), env, seed=0)
    obs, expert = pid_rollouts(model, segments)
    actions, _ = learner.predict(obs, deterministic=True)
    np.testing.assert_allclose(actions[:, 0], np.clip(expert, -2, 2), atol=1e-5)
    policy = evaluate(model, segments, lambda sim: PolicyController(sim, policy_function(learner)))
    pid = evaluate(model, segments, controller_factory("pid"))
    for ours, theirs in zip(policy, pid, strict=True):
        assert ours["total_cost"] == pytest.approx(theirs["total_cost"], rel=1e-6)


@pytest.mark.parametrize("algo", ALGOS)
def test_cloning_the_pid_brings_a_plain_policy_to_it(algo, model, folders):
    segments = [read_segment(f) for f in sorted(folders[1].glob("*.csv"))]
    learner = get_algo(algo)("MlpPolicy", TinyPhysicsVecEnv(2, model=model, segments=segments), seed=0)
    obs, expert = pid_rollouts(model, segments)
    target = np.clip(expert, -2, 2)
    before = np.abs(learner.predict(obs, deterministic=True)[0][:, 0] - target).mean()
    head_start(learner, model, segments, epochs=20, batch_size=64)
    after = np.abs(learner.predict(obs, deterministic=True)[0][:, 0] - target).mean()
    assert after < 0.5 * before


def test_a_residual_ppo_trains_on_the_data_flags_and_loads_with_sb3(tmp_path, folders):
    train_dir, eval_dir = folders
    result = train(tmp_path, "PPO", "-c", "PPO-residual", "--data", str(train_dir), "--eval-data", str(eval_dir))
    assert result.exit_code == 0, result.output
    run = tmp_path / "logs" / "ppo" / "TinyPhysics-v0_1"
    args = yaml.safe_load((run / "TinyPhysics-v0" / "args.yml").read_text())
    assert args["eval_data"] == str(eval_dir) and args["eval_segs"] == 2 and args["model_rows"] > 0
    loaded = PPO.load(run / "TinyPhysics-v0.zip", device="cpu")
    assert type(loaded.policy).__name__ == "ResidualPolicy"
    stats = saved_normalization(run / "TinyPhysics-v0.zip")
    assert stats is not None and stats.norm_obs is False and stats.ret_rms.count > 1  # rewards normalised, obs raw


def test_normalisation_statistics_are_saved_and_used_in_eval(tmp_path, folders, model):
    train_dir, eval_dir = folders
    result = train(tmp_path, "PPO", "--data", str(train_dir), "--eval-data", str(eval_dir), params=("normalize:True",))
    assert result.exit_code == 0, result.output
    path = tmp_path / "logs" / "ppo" / "TinyPhysics-v0_1" / "TinyPhysics-v0.zip"
    stats = saved_normalization(path)
    assert stats is not None and stats.norm_obs and stats.obs_rms.count > 1
    learner, segments = load_trained(path), [read_segment(sorted(eval_dir.glob("*.csv"))[0])]
    obs, _ = pid_rollouts(model, segments)
    assert not np.allclose(learner.predict(stats.normalize_obs(obs))[0], learner.predict(obs)[0])
    evaluated = evaluate(model, segments, make_factory(str(path)))  # what agc-zoo eval plays
    normalised = evaluate(model, segments, lambda sim: PolicyController(sim, policy_function(learner, stats)))
    raw = evaluate(model, segments, lambda sim: PolicyController(sim, policy_function(learner)))
    assert evaluated[0]["total_cost"] == normalised[0]["total_cost"] != raw[0]["total_cost"]
    exported = runner.invoke(app, ["export", str(path), "--out", str(tmp_path / "p.onnx")])
    assert exported.exit_code != 0 and "normalised observations" in str(exported.exception)
    continued = train(
        tmp_path, "PPO", "-i", str(path), "--data", str(train_dir), "--eval-data", str(eval_dir), params=("normalize:True",)
    )
    assert continued.exit_code == 0, continued.output
    again = saved_normalization(tmp_path / "logs" / "ppo" / "TinyPhysics-v0_2" / "TinyPhysics-v0.zip")
    assert again.obs_rms.count > stats.obs_rms.count  # -i goes on with the saved statistics


@pytest.mark.parametrize("algo", ALGOS)
def test_the_row_budget_stops_training(tmp_path, folders, algo):
    train_dir, eval_dir = folders
    options = ("-c", f"{algo}-residual", "--data", str(train_dir), "--eval-data", str(eval_dir), "--max-model-rows", "200")
    result = train(tmp_path, algo, *options, "-n", "100000")
    assert result.exit_code == 0, result.output
    args = yaml.safe_load((tmp_path / "logs" / algo.lower() / "TinyPhysics-v0_1" / "TinyPhysics-v0" / "args.yml").read_text())
    assert args["stopped_at_budget"] and 200 <= args["model_rows"] <= 200 + 2 and args["total_timesteps"] < 100000


@pytest.mark.parametrize(
    "options, message",
    [
        (["--eval-data", "/nonexistent"], "no such data folder"),
        (["--data", "/nonexistent"], "no such data folder"),
        (["--eval-data", "{train}"], "shares 4 segment(s)"),
        (["-params", "normalize:maybe"], "normalize"),
        (["-c", "PPO-residual", "-params", "normalize:True"], "ResidualPolicy reads the PID off raw observations"),
        (["-params", "bc_epochs:-1"], "bc_epochs must be finite and at least 0"),
        (["-params", "actor_warmup:-1"], "actor_warmup must be finite and at least 0"),
        (["-params", "actor_warmup:100"], "actor_warmup: for SAC and TD3 only"),
        (["-params", "pid_anchor:-1"], "pid_anchor must be finite and at least 0"),
        (["-params", "pid_anchor:2.5"], "pid_anchor: for SAC and TD3 only"),
        (["-params", "noise_type:normal", "noise_std:0.1"], "bad hyperparameter"),
        (["-params", "noise_type:pink", "noise_std:0.1"], "noise_type must be one of"),
    ],
)
def test_bad_flags_give_one_line_errors(tmp_path, folders, options, message):
    train_dir, eval_dir = folders
    options = [o.format(train=train_dir) for o in options]
    args = ["train", "PPO", "-n", "16", "-f", str(tmp_path / "logs"), "--data", str(train_dir), "--synthetic", "0"]
    if "--eval-data" not in options:
        args += ["--eval-data", str(eval_dir)]
    if "-params" not in options:
        options += ["-params", *TINY["PPO"]]
    result = runner.invoke(app, [*args, *options])
    assert isinstance(result.exception, AGCError), result.output  # agc-zoo prints it as one line and exits with 2
    assert message in str(result.exception) and "\n" not in str(result.exception)
    assert not (tmp_path / "logs" / "ppo" / "TinyPhysics-v0_1").exists()


def test_the_baselines_keys_are_refused_for_a_search_learner(tmp_path):
    result = runner.invoke(app, ["train", "agc", "-f", str(tmp_path), "-params", "normalize:True"])
    assert isinstance(result.exception, AGCError) and "for PPO, SAC and TD3 only" in str(result.exception)


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_actor_warmup_holds_the_head_started_actor_while_the_critic_learns(tmp_path, folders, model, algo):
    train_dir, eval_dir = folders
    options = ("-c", f"{algo}-residual", "--data", str(train_dir), "--eval-data", str(eval_dir))
    obs, expert = pid_rollouts(model, [read_segment(sorted(eval_dir.glob("*.csv"))[0])])
    moved = {}
    for warmup in (0, 1000, 16):  # never held, held for the whole run (32 steps), held for its first 16
        result = train(tmp_path / str(warmup), algo, *options, params=("learning_starts:0", f"actor_warmup:{warmup}"))
        assert result.exit_code == 0, result.output
        run = tmp_path / str(warmup) / "logs" / algo.lower() / "TinyPhysics-v0_1"
        learner = get_algo(algo).load(run / "TinyPhysics-v0.zip", device="cpu")
        env, kwargs = TinyPhysicsVecEnv(2, model=model), learner.policy_kwargs
        fresh = get_algo(algo)(policy_class(algo, "ResidualPolicy"), env, seed=0, policy_kwargs=kwargs)
        critics = [dict(m.critic.named_parameters()) for m in (learner, fresh)]
        assert any(not np.allclose(critics[0][k].detach(), critics[1][k].detach()) for k in critics[0])  # the critic learnt
        moved[warmup] = np.abs(learner.predict(obs, deterministic=True)[0][:, 0] - np.clip(expert, -2, 2)).max()
    assert moved[1000] < 1e-5 < moved[16] and moved[0] > 1e-5  # held: still the PID; released: it moves


@pytest.mark.parametrize("algo", ["SAC", "TD3"])
def test_pid_anchor_keeps_the_head_started_actor_near_the_pid(tmp_path, folders, model, algo):
    train_dir, eval_dir = folders
    options = ("-c", f"{algo}-residual", "--data", str(train_dir), "--eval-data", str(eval_dir), "-n", "96")
    obs, expert = pid_rollouts(model, [read_segment(sorted(eval_dir.glob("*.csv"))[0])])
    moved = {}
    for alpha in (0, 0.01):  # no anchor, and one that weighs the distance from the PID 100 times the critic's gain
        params = ("learning_starts:0", "actor_warmup:0", f"pid_anchor:{alpha}", "learning_rate:0.003")
        result = train(tmp_path / str(alpha), algo, *options, params=params)
        assert result.exit_code == 0, result.output
        run = tmp_path / str(alpha) / "logs" / algo.lower() / "TinyPhysics-v0_1"
        learner = get_algo(algo).load(run / "TinyPhysics-v0.zip", device="cpu")
        moved[alpha] = np.sqrt(np.mean((learner.predict(obs, deterministic=True)[0][:, 0] - np.clip(expert, -2, 2)) ** 2))
    assert moved[0.01] < moved[0] / 3, moved


def test_pid_anchor_needs_raw_observations(tmp_path, folders):
    train_dir, eval_dir = folders
    params = ("pid_anchor:2.5", "normalize:True")
    with pytest.raises(AGCError, match="pid_anchor reads the PID off raw observations"):
        train(tmp_path, "SAC", "--data", str(train_dir), "--eval-data", str(eval_dir), params=params)


def test_bc_epochs_clones_the_pid_before_rl_and_records_its_loss(tmp_path, folders):
    train_dir, eval_dir = folders
    options = ("--data", str(train_dir), "--eval-data", str(eval_dir))
    result = train(tmp_path, "SAC", *options, params=("bc_epochs:2", "bc_segments:2", "learning_starts:0"))
    assert result.exit_code == 0, result.output
    args = yaml.safe_load((tmp_path / "logs" / "sac" / "TinyPhysics-v0_1" / "TinyPhysics-v0" / "args.yml").read_text())
    assert args["bc_loss"] > 0 and args["model_rows"] >= 2 * 480  # the cloned PID episodes count in the budget
