"""The algorithms through SB3's contract: tiny end-to-end training, save/load, predict and evaluate_policy."""

import json
import subprocess
import sys

import numpy as np
import pytest
import torch as th
from stable_baselines3.common.evaluation import evaluate_policy

from sb3_agc.algos import AlphaGoControl, AlphaZeroControl
from sb3_agc.envs import EPISODE_STEPS, TinyPhysicsVecEnv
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


@pytest.fixture(scope="module")
def saved(env, tmp_path_factory):
    """Each registered algorithm trained on a tiny budget and saved, with its predictions on fixed observations."""
    folder = tmp_path_factory.mktemp("models")
    obs = env.reset()
    np.save(folder / "obs.npy", obs)
    predictions, updated = {}, {}
    for name in ALGOS:
        model = get_algo(name)("MlpPolicy", env, seed=0, **TINY[name])
        before = {key: value.clone() for key, value in model.policy.state_dict().items()}
        model.learn(16)
        assert model.num_timesteps >= 16, name
        after = model.policy.state_dict()
        updated[name] = [key for key, value in before.items() if not th.equal(value, after[key])]
        predictions[name], _ = model.predict(obs, deterministic=True)
        model.save(folder / f"{name}.zip")
    return folder, predictions, updated


@pytest.mark.parametrize("name", list(ALGOS))
def test_trains_and_predicts(saved, name):
    actions = saved[1][name]
    assert actions.shape == (2, 1) and np.isfinite(actions).all() and (np.abs(actions) <= 2).all()
    assert saved[2][name], f"{name}: 16 steps of learn() changed none of the policy's weights"


def test_load_in_a_fresh_process_gives_identical_predictions(saved):
    folder, predictions, _ = saved
    code = (
        "import sys, json, numpy as np; import sb3_agc.zoo as z; obs = np.load(sys.argv[1] + '/obs.npy'); "
        "print(json.dumps({n: z.get_algo(n).load(f'{sys.argv[1]}/{n}.zip').predict(obs, deterministic=True)[0].tolist() "
        "for n in z.ALGOS}))"
    )
    out = subprocess.run([sys.executable, "-c", code, str(folder)], capture_output=True, text=True)
    assert out.returncode == 0, out.stderr
    loaded = json.loads(out.stdout.strip().splitlines()[-1])
    for name, actions in predictions.items():
        np.testing.assert_array_equal(np.array(loaded[name], dtype=np.float32), actions, err_msg=name)


@pytest.mark.parametrize("name", ["AlphaGoControl", "AlphaZeroControl"])
def test_evaluate_policy(saved, env, name):
    costs = []

    def on_step(local, _):  # each finished episode's official cost, as the env reports it
        if local["done"]:
            costs.append(local["info"]["cost"]["total_cost"])

    model = get_algo(name).load(saved[0] / f"{name}.zip")
    returns, lengths = evaluate_policy(model, env, n_eval_episodes=2, return_episode_rewards=True, callback=on_step)
    # SB3's evaluation reads the episode return as minus the official total cost (float32 rewards)
    assert len(returns) == 2 and lengths == [EPISODE_STEPS] * 2
    np.testing.assert_allclose(returns, -np.array(costs[:2]), rtol=1e-5)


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
    assert loaded.replay_buffer is None and loaded.env is None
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


@pytest.mark.parametrize("name", list(ALGOS))
def test_onnx_export_matches_predict(saved, name, tmp_path):
    import onnxruntime as ort

    from sb3_agc.zoo.export import export_onnx

    folder = saved[0]
    model = get_algo(name).load(folder / f"{name}.zip")
    obs = np.concatenate([np.load(folder / "obs.npy"), np.random.default_rng(0).normal(size=(30, 304))]).astype(np.float32)
    path = export_onnx(model, tmp_path / "policy.onnx")
    session = ort.InferenceSession(str(path), providers=["CPUExecutionProvider"])
    exported = session.run(None, {"obs": obs})[0]
    expected, _ = model.predict(obs, deterministic=True)
    assert exported.shape == expected.shape == (32, 1)
    np.testing.assert_allclose(exported, expected, atol=1e-5, rtol=0)
    assert np.ptp(expected) > 0  # the observations span different actions, so the check is not vacuous


@pytest.mark.parametrize("name", ["AlphaGoControl", "PPO"])
def test_same_seed_gives_same_weights_and_costs(name):
    runs = []
    for _ in range(2):
        env = TinyPhysicsVecEnv(2, seed=3)
        model = get_algo(name)("MlpPolicy", env, seed=3, **TINY[name]).learn(16)
        weights = {k: v.clone() for k, v in model.policy.state_dict().items()}
        runs.append((weights, evaluate_policy(model, env, n_eval_episodes=2, return_episode_rewards=True)[0]))
    (w1, costs1), (w2, costs2) = runs
    assert w1.keys() == w2.keys()
    for key in w1:
        assert (w1[key] == w2[key]).all(), key
    assert costs1 == costs2
    other = get_algo(name)("MlpPolicy", TinyPhysicsVecEnv(2, seed=4), seed=4, **TINY[name]).learn(16)
    assert any((other.policy.state_dict()[k] != w1[k]).any() for k in w1)  # the seed does matter


def test_residual_policy_starts_as_the_pid_and_learns_a_correction(env):
    from sb3_agc.algos.alphago_control.policies import ResidualPolicy

    model = AlphaGoControl("ResidualPolicy", env, seed=0, **TINY["AlphaGoControl"])
    venv = TinyPhysicsVecEnv(2, seed=5)
    obs = venv.reset()
    pid = venv.task.expert_action()
    actions, _ = model.predict(obs, deterministic=True)
    np.testing.assert_allclose(actions[:, 0], pid, atol=1e-6)
    model.learn(16)
    moved, _ = model.predict(obs, deterministic=True)
    assert not np.allclose(moved[:, 0], pid, atol=1e-6)  # distillation changed the residual
    assert isinstance(model.policy, ResidualPolicy)
    with pytest.raises(ValueError, match="no PID"):
        AlphaZeroControl(ResidualPolicy, env, **SEARCH)


@pytest.mark.parametrize("name", ["AlphaGoControl/v1-synthetic", "AlphaZeroControl"])
def test_models_saved_without_the_optimizer_state_still_load(name):
    from conftest import ROOT

    from sb3_agc.zoo.evaluation import load_trained

    path = ROOT / "zoo_results" / "models" / name / "TinyPhysics-v0.zip"
    model = get_algo(name.split("/")[0]).load(path, device="cpu")
    assert model.policy.optimizer.state_dict()["state"] == {}  # a fresh optimizer, as those models were saved
    assert type(load_trained(path)) is type(model)  # agc-zoo eval takes them too: they predate actor_solve and ridge


def test_dagger_rows_play_the_student_while_the_search_labels_their_states(model, segment_files):
    import torch as th

    from sb3_agc.algos.alphago_control.collector import search_episode
    from sb3_agc.algos.alphago_control.policies import pid_action
    from sb3_agc.envs.task import ControlTask
    from sb3_agc.search import GuidedMCTS, preset
    from sb3_agc.sim.segments import read_segment

    segments = [read_segment(f) for f in segment_files[:2]]
    student = lambda obs: pid_action(th.as_tensor(obs)).numpy().reshape(-1) + 0.5  # noqa: E731  (the PID, offset)
    config = preset("guided-mcts", simulations=4, wave=4, horizon=2, plan=3, knots=2)
    episode = list(search_episode(model, segments, GuidedMCTS(config), 8, student, np.array([True, False])))
    task = ControlTask.start(model, segments)
    student_rewards = np.array([task.step(task.expert_action() + 0.5) for _ in range(8)])
    rewards = np.array([r for _, r in episode])
    np.testing.assert_allclose(rewards[:, 0], student_rewards[:, 0], rtol=1e-5)  # the played row follows the student
    assert not np.allclose(rewards[:, 1], student_rewards[:, 1], rtol=1e-2)  # the other follows the search
    for batch, _ in episode:  # and the search labels both rows' states
        np.testing.assert_allclose(batch.target.sum(axis=1), 1.0, rtol=1e-6)


def test_feature_noise_jitters_only_the_past_lateral_accelerations(env):
    import torch as th

    from sb3_agc.algos.alphago_control.alphago_control import jitter_history
    from sb3_agc.envs.features import OBS_SIZE, PAST_LATACCEL

    obs = th.zeros(4000, OBS_SIZE)
    noisy = jitter_history(obs, 0.05)
    assert (obs == 0).all()  # a new tensor: the buffer's observations stay clean
    others = th.ones(OBS_SIZE, dtype=th.bool)
    others[PAST_LATACCEL] = False
    assert (noisy[:, others] == 0).all() and PAST_LATACCEL == slice(251, 301)
    assert abs(noisy[:, PAST_LATACCEL].std().item() - 0.05) < 0.002
    learnt = [AlphaGoControl("MlpPolicy", env, seed=0, feature_noise=f, **TINY["AlphaGoControl"]).learn(16) for f in (0, 0.1)]
    clean, jittered = (m.policy.state_dict() for m in learnt)
    assert any((clean[k] != jittered[k]).any() for k in clean)
    with pytest.raises(ValueError, match="policy_play"):
        AlphaGoControl("MlpPolicy", env, policy_play=1.5)


def policy_loss_gradients(policy, obs, actions, target):
    """The gradients of the policy loss (cross-entropy to the targets) on the actor's last layer and log std."""
    from sb3_agc.algos.alphago_control.policies import ResidualHead

    policy.zero_grad()
    log_prob = policy.get_distribution(obs).distribution.log_prob(actions)
    (-(target * log_prob).sum(dim=1).mean()).backward()
    layer = policy.action_net.linear if isinstance(policy.action_net, ResidualHead) else policy.action_net
    return [p.grad.abs().max().item() for p in (layer.weight, layer.bias, policy.log_std)]


@pytest.mark.parametrize("arch", [dict(pi=[], vf=[8]), dict(pi=[6], vf=[8])])
@pytest.mark.parametrize("policy_name", ["ResidualPolicy", "MlpPolicy"])
def test_solve_head_is_the_minimiser_of_the_policy_loss(env, policy_name, arch):
    import torch as th

    from sb3_agc.algos.alphago_control.policies import solve_head

    model = AlphaGoControl(policy_name, env, seed=0, policy_kwargs={"net_arch": arch}, **SEARCH)
    policy, rng = model.policy, np.random.default_rng(0)
    obs = th.as_tensor(rng.normal(size=(800, env.observation_space.shape[0])), dtype=th.float32)
    weights = rng.dirichlet(np.ones(5), size=800)
    spread = rng.normal(size=(800, 5)) * 0.1
    spread -= (weights * spread).sum(axis=1, keepdims=True)  # the weighted root action is then exactly obs[:, 0]
    actions = th.as_tensor(spread + obs[:, :1].numpy(), dtype=th.float32)
    target = th.as_tensor(weights, dtype=th.float32)
    before = policy_loss_gradients(policy, obs, actions, target)
    solve_head(policy, obs, actions, target, ridge=0.0)
    after = policy_loss_gradients(policy, obs, actions, target)
    assert max(before) > 0.05  # the untrained head is not the minimiser ...
    assert max(after) < 1e-3 * max(before)  # ... and the solved one is: the loss is flat in every head parameter
    if arch["pi"] == []:  # a linear actor fits the weighted root action exactly where it is linear in the observation
        np.testing.assert_allclose(policy.get_distribution(obs).distribution.mean[:, 0].detach(), obs[:, 0], atol=1e-3)


def test_actor_solve_sets_the_head_after_each_iteration(env):
    import torch as th

    kwargs = {"actor_solve": True, "ridge": 0.0, "policy_kwargs": {"net_arch": [4]}}
    model = AlphaGoControl("ResidualPolicy", env, seed=0, **kwargs, **SEARCH)
    model.learn(16)
    data, n = model.replay_buffer.data, len(model.replay_buffer)
    states = [th.as_tensor(getattr(data, f)[:n]) for f in ("obs", "actions", "target")]
    assert max(policy_loss_gradients(model.policy, *states)) < 1e-3
    with pytest.raises(ValueError, match="ridge"):
        AlphaGoControl("ResidualPolicy", env, ridge=-1.0, **SEARCH)


def test_a_handed_over_plan_search_rolls_out_the_policy_whose_closed_loop_its_plans_offset():
    from sb3_agc.zoo.evaluation import search_config

    assert search_config("model.zip", None, search=True).rollout == "policy"  # agc-zoo eval MODEL.zip --search
    plans = {"plan": 4, "knots": 2, "warm_start": True}
    for kwargs, rollout in (({"search_kwargs": plans}, "policy"), ({}, "pid")):
        learner = AlphaGoControl("ResidualPolicy", None, prior_handover=1, _init_setup_model=False, **kwargs)
        assert learner.search_config().prior == "pid"
        learner.iterations = 1
        config = learner.search_config()
        assert (config.prior, config.rollout) == ("policy", rollout)  # the paper's one-step form keeps PID rollouts
