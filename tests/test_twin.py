"""The torch twin computes onnxruntime's logits, its rollouts follow the exact expected-value search, and its
gradients are those of its own forward pass."""

import os
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from sb3_agc.controllers import controller_factory
from sb3_agc.envs.task import ControlTask
from sb3_agc.errors import AGCError
from sb3_agc.search import GuidedMCTS, preset
from sb3_agc.sim import TinyPhysicsTorch
from sb3_agc.sim.batch import BatchSim, outcomes, softmax
from sb3_agc.sim.constants import BINS, CONTEXT_LENGTH, TEMPERATURE, nearest_token
from sb3_agc.sim.rollout import rollout
from sb3_agc.sim.segments import SegmentBatch, read_segment
from sb3_agc.sim.twin import TorchPhysicsModel, expected_rollout, step_costs, twin_of

MODEL_PATH = Path(os.environ["AGC_MODEL"])  # set by conftest


@pytest.fixture(scope="module")
def net() -> TinyPhysicsTorch:
    return TinyPhysicsTorch.from_onnx(MODEL_PATH, device="cpu")


@pytest.fixture(scope="module")
def pid_sim(model, segment_files) -> BatchSim:
    """The 12 shared segments played by the PID up to step 180."""
    sim = BatchSim(model, SegmentBatch.stack([read_segment(f) for f in segment_files]))
    return rollout(sim, controller_factory("pid")(sim), until=180)


@pytest.fixture(scope="module")
def windows(pid_sim) -> tuple[np.ndarray, np.ndarray]:
    """64 real model inputs: the context windows of the 12 segments at steps 120 .. 179, taken in turn."""
    rows = np.arange(64) % 12
    steps = 120 + (np.arange(64) * 7) % 60
    span = np.arange(-CONTEXT_LENGTH + 1, 1)
    cols = steps[:, None] + span
    states = np.empty((64, CONTEXT_LENGTH, 4), dtype=np.float32)
    states[..., 0] = pid_sim.action[rows[:, None], cols]
    states[..., 1:] = pid_sim.data.states32[pid_sim.seg[rows][:, None], cols]
    tokens = pid_sim.tokens[rows[:, None], cols - 1]
    return states, tokens


@pytest.mark.parametrize("batch", [1, 7, 64])
def test_logits_equal_onnxruntime(net, model, windows, batch):
    states, tokens = windows[0][:batch], windows[1][:batch]
    expected = model.session.run(None, {"states": states, "tokens": tokens})[0]
    with torch.no_grad():
        full = net(torch.from_numpy(states), torch.from_numpy(tokens))
        last = net(torch.from_numpy(states), torch.from_numpy(tokens), last_only=True)
    assert full.shape == (batch, CONTEXT_LENGTH, 1024) and last.shape == (batch, 1024)
    assert np.abs(full.numpy() - expected).max() < 1e-4
    assert np.abs(last.numpy() - expected[:, -1]).max() < 1e-4
    assert np.abs(expected).max() > 1  # the logits are not trivially small


def test_expected_next_lataccel_equals_onnxruntimes(net, model, pid_sim):
    t = pid_sim.t
    twin = TorchPhysicsModel(MODEL_PATH)
    inputs = twin.rollout_inputs(pid_sim, horizon=1)
    action = torch.as_tensor(pid_sim.action[:, t - 1 : t], dtype=torch.float32)  # any steer will do
    with torch.no_grad():
        mean = expected_rollout(twin.net, actions=action, **inputs).lataccel[:, 0].numpy()
    states = np.empty((len(pid_sim), CONTEXT_LENGTH, 4), dtype=np.float32)
    states[..., 0] = np.concatenate([pid_sim.action[:, t - CONTEXT_LENGTH + 1 : t], pid_sim.action[:, t - 1 : t]], axis=1)
    states[..., 1:] = pid_sim.data.states32[pid_sim.seg, t - CONTEXT_LENGTH + 1 : t + 1]
    p = softmax(model.logits(states, pid_sim.tokens[:, t - CONTEXT_LENGTH : t]) / TEMPERATURE).astype(np.float64)
    exact = np.sum(p * outcomes(pid_sim.current), axis=1) / p.sum(axis=1)
    assert np.abs(mean - exact).max() < 1e-5


def test_straight_through_rollout_follows_the_exact_expected_value_search(pid_sim):
    """Its forward pass is the search's expected-value branch on onnxruntime: same path, same expected step costs."""
    horizon = 10
    twin = TorchPhysicsModel(MODEL_PATH)
    actions = np.clip(pid_sim.action[:, pid_sim.t - 1 : pid_sim.t] + np.linspace(-0.3, 0.3, horizon), -2, 2)
    inputs = twin.rollout_inputs(pid_sim, horizon)
    with torch.no_grad():
        out = expected_rollout(
            twin.net, actions=torch.as_tensor(actions, dtype=torch.float32), relaxation="straight", **inputs
        )
        costs = step_costs(out, pid_sim.t).numpy()
    branch = pid_sim.branch(np.arange(len(pid_sim)), np.random.default_rng(0), expected=True)
    path, exact = [], []
    for k in range(horizon):
        path.append(branch.step(actions[:, k]))
        exact.append(branch.expected_step_cost(branch.t - 1))
    assert np.abs(out.lataccel.numpy() - np.stack(path, axis=1)).max() < 1e-4
    assert np.abs(costs - np.stack(exact, axis=1)).max() < 1e-3 * max(1.0, np.abs(costs).max())
    # each step's expected tracking cost splits into its mean's error and the prediction's variance
    targets = inputs["targets"].numpy()
    split = out.variance.numpy() + (out.lataccel.numpy() - targets) ** 2
    assert (out.variance.numpy() > 0).all() and np.abs(out.lataccel_cost.numpy() - split).max() < 1e-4
    assert pid_sim.t == 180  # the branch left the batch alone


def test_nearest_relaxation_follows_the_nearest_token_search(net, pid_sim):
    """Exact at each bin value, and its rollout stays on the expected-value branch that feeds back nearest tokens
    (the search's since v4), which the official tokenizer's blend leaves, half a bin high at every step."""
    values = BINS[[3, 300, 512, 700]]
    embedded = net.embed_lataccel(torch.as_tensor(values, dtype=torch.float32), "nearest")
    np.testing.assert_allclose(embedded.numpy(), net.token_table[nearest_token(values)].numpy(), atol=1e-5)
    horizon = 10
    twin = TorchPhysicsModel(MODEL_PATH)
    actions = np.clip(pid_sim.action[:, pid_sim.t - 1 : pid_sim.t] + np.linspace(-0.3, 0.3, horizon), -2, 2)
    inputs = twin.rollout_inputs(pid_sim, horizon)
    branch = pid_sim.branch(np.arange(len(pid_sim)), np.random.default_rng(0), expected=True, nearest=True)
    path = np.stack([branch.step(actions[:, k]) for k in range(horizon)], axis=1)
    errors = {}
    for relaxation in ("nearest", "blend"):
        with torch.no_grad():
            out = expected_rollout(
                twin.net, actions=torch.as_tensor(actions, dtype=torch.float32), relaxation=relaxation, **inputs
            )
        errors[relaxation] = np.abs(out.lataccel.numpy() - path).mean()
    assert errors["nearest"] < 0.01 and errors["nearest"] < errors["blend"] / 3  # measured: 0.0034 against 0.017


def float64_rollout(pid_sim, horizon: int, rows: int):
    twin = TorchPhysicsModel(MODEL_PATH)
    net = twin.net.to(torch.float64)
    inputs = {
        k: v[:rows].to(torch.float64) if v.is_floating_point() else v[:rows]
        for k, v in twin.rollout_inputs(pid_sim, horizon).items()
    }
    start = torch.as_tensor(pid_sim.action[:rows, pid_sim.t - 1 : pid_sim.t], dtype=torch.float64)
    actions = (start + torch.linspace(-0.2, 0.2, horizon, dtype=torch.float64)).requires_grad_(True)
    return net, inputs, actions


def test_relaxed_rollout_passes_gradcheck(pid_sim):
    net, inputs, actions = float64_rollout(pid_sim, horizon=3, rows=2)

    def f(a):
        out = expected_rollout(net, actions=a, **inputs)
        return out.lataccel, step_costs(out, pid_sim.t)

    assert torch.autograd.gradcheck(f, (actions,), eps=1e-6, atol=1e-5)


def test_ten_step_cost_gradient_matches_central_differences(pid_sim):
    net, inputs, actions = float64_rollout(pid_sim, horizon=10, rows=3)

    def total(a):
        return step_costs(expected_rollout(net, actions=a, **inputs), pid_sim.t).sum()

    (grad,) = torch.autograd.grad(total(actions), actions)
    numeric = torch.zeros_like(actions)
    eps = 1e-5
    with torch.no_grad():
        for i in range(actions.shape[0]):
            for j in range(actions.shape[1]):
                bump = torch.zeros_like(actions)
                bump[i, j] = eps
                numeric[i, j] = (total(actions + bump) - total(actions - bump)) / (2 * eps)
    assert grad.abs().max() > 1e-3  # the actions move the cost
    assert torch.allclose(grad, numeric, rtol=1e-4, atol=1e-6)


def test_torch_backend_search_counts_its_rows_and_agrees_with_onnx(model, segment_files):
    def search(backend):
        task = ControlTask.start(model, [read_segment(f) for f in segment_files[:3]])
        before = model.rows
        result = GuidedMCTS(preset("guided-mcts", backend=backend, device="cpu")).search(task)
        return result, model.rows - before

    (onnx_result, onnx_rows), (torch_result, torch_rows) = search("onnx"), search("torch")
    assert onnx_result.model_rows == onnx_rows and torch_result.model_rows == torch_rows
    assert torch_rows == onnx_rows  # the same rows counted the same way, on the twin
    twin = twin_of(model, "cpu")
    assert twin.rows >= torch_rows
    before, own = model.rows, twin.rows
    twin.count(10, backward=True)  # a differentiable rollout's 10 windows and their backward pass
    assert twin.rows - own == 30 and model.rows - before == 30
    np.testing.assert_allclose(torch_result.q, onnx_result.q, rtol=1e-3, atol=1e-3)
    np.testing.assert_allclose(torch_result.action, onnx_result.action, atol=1e-3)


def test_missing_onnx_package_is_one_clear_error(monkeypatch):
    monkeypatch.setitem(sys.modules, "onnx", None)
    with pytest.raises(AGCError, match="pip install onnx"):
        TinyPhysicsTorch.from_onnx(MODEL_PATH)


def test_bad_files_and_devices_are_clear_errors(tmp_path):
    with pytest.raises(AGCError, match="no such model file"):
        TinyPhysicsTorch.from_onnx(tmp_path / "missing.onnx")
    (tmp_path / "junk.onnx").write_bytes(b"not a graph")
    with pytest.raises(AGCError, match="not an ONNX model"):
        TinyPhysicsTorch.from_onnx(tmp_path / "junk.onnx")
    with pytest.raises(AGCError, match="device must be"):
        TorchPhysicsModel(MODEL_PATH, device="tpu")
    if not torch.cuda.is_available():
        with pytest.raises(AGCError, match="no CUDA device"):
            TinyPhysicsTorch.from_onnx(MODEL_PATH, device="cuda")
