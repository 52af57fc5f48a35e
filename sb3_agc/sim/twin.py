"""A differentiable torch twin of ``tinyphysics.onnx``, for planning.

:class:`TinyPhysicsTorch` is the same network as the ONNX graph (a pre-layernorm GPT: 4 causal self-attention blocks
of 4 heads, width 128, context 20, 1,024 output bins), with its weights read from the graph's initializers at load
time; no weights live in this repository. Its logits match onnxruntime's to float32 rounding, not bit for bit, so
scoring stays on the exact onnxruntime path (:class:`~sb3_agc.sim.model.PhysicsModel`); the twin is for planning:
it runs on CUDA where there is one and it has gradients.

:func:`expected_rollout` plays a sequence of steer actions from a start state on the **expected-value** plant: each
step's next lateral acceleration is the expectation, over the token distribution (softmax at the challenge's
temperature), of the prediction clipped as the simulator clips it. That departs from the sampled simulator, which draws
one token per step; the expected costs it returns are those of the expected path, not the expected cost of the
sampled plant. The fed-back lateral acceleration enters the next step's context as a token embedding, which is
piecewise constant in the value; the rollout relaxes it so gradients flow (see :data:`RELAXATIONS`).
"""

from __future__ import annotations

import math
import weakref
from pathlib import Path
from typing import NamedTuple

import numpy as np
import torch
import torch.nn.functional as F
from torch import nn

from sb3_agc.errors import AGCError
from sb3_agc.sim.batch import BatchSim, step_weights
from sb3_agc.sim.constants import (
    BINS,
    CONTEXT_LENGTH,
    LATACCEL_RANGE,
    MAX_ACC_DELTA,
    TEMPERATURE,
    VOCAB_SIZE,
)
from sb3_agc.sim.model import PhysicsModel

HEADS = 4
RELAXATIONS = ("blend", "straight", "nearest")
"""How a fed-back lateral acceleration becomes a token embedding in :func:`expected_rollout`:

- ``blend``: the linear blend of the embeddings of the two tokens whose ranges' centres lie around the value (the
  official tokenizer gives token ``i`` to ``(bins[i-1], bins[i]]``, so the blend is exact at the centre of each range);
- ``nearest``: the linear blend of the embeddings of the two tokens whose bin values lie around the value, exact at
  each bin value: the relaxation of an expected-value branch that feeds back nearest tokens (``nearest_tokens``), as
  the search's branches do since v4, where ``blend`` follows the official tokenizer's, half a bin high;
- ``straight``: the embedding of the official token of the value (digitize, as the exact expected-value search does
  with ``nearest_tokens=false``) in the forward pass, with the blend's gradient in the backward pass (a
  straight-through estimate).
"""


def _initializers(path: Path) -> dict[str, np.ndarray]:
    """The graph's weights by role: embeddings and layer norms by their names, each MatMul's weight by its node."""
    try:
        import onnx
        from onnx import numpy_helper
    except ImportError:
        raise AGCError("the torch twin reads tinyphysics.onnx with the onnx package: pip install onnx") from None
    if not path.is_file():
        raise AGCError(f"{path}: no such model file")
    try:
        graph = onnx.load(str(path)).graph
    except Exception:  # onnx raises several unrelated types for a bad file
        raise AGCError(f"{path}: not an ONNX model") from None
    values = {init.name: numpy_helper.to_array(init) for init in graph.initializer}
    weights = {name: value for name, value in values.items() if name.startswith("transformer.")}
    for node in graph.node:
        if node.op_type == "MatMul" and node.input[1] in values:
            # '/h.0/attn/c_attn/MatMul_output_0' -> 'h.0.attn.c_attn'; the head's output is named 'output'
            role = node.output[0].strip("/").removesuffix("/MatMul_output_0").replace("/", ".")
            weights[role] = values[node.input[1]]
    if "transformer.wt2_embedding.weight" not in weights or "output" not in weights:
        raise AGCError(f"{path}: not the TinyPhysics model")
    return weights


class TinyPhysicsTorch(nn.Module):
    """The TinyPhysics network in torch: ``net(states [b, 20, 4], tokens [b, 20]) -> logits [b, 20, 1024]``.

    Build it with :meth:`from_onnx`. Inputs and outputs are torch tensors (``states`` in the module's dtype, ``tokens``
    int64), as the ONNX model's are arrays.

    :param weights: the graph's weights by role (see :meth:`from_onnx`)
    """

    def __init__(self, weights: dict[str, np.ndarray]):
        super().__init__()

        def param(name: str) -> nn.Parameter:
            return nn.Parameter(torch.from_numpy(np.array(weights[name], dtype=np.float32)), requires_grad=False)

        self.state_weight = param("wt_embedding")  # [4, 64]
        self.state_bias = param("transformer.wt_embedding.bias")
        self.token_table = param("transformer.wt2_embedding.weight")  # [1024, 64]
        self.position = param("transformer.wp_embedding.weight")  # [20, 128]
        self.blocks = nn.ModuleList()
        for i in range(sum(1 for k in weights if k.endswith(".attn.c_attn"))):
            block = nn.Module()
            for role in ("attn.layer_norm", "mlp.layer_norm"):
                prefix = f"transformer.h.{i}.{role}"
                setattr(block, role.replace(".", "_") + "_weight", param(f"{prefix}.weight"))
                setattr(block, role.replace(".", "_") + "_bias", param(f"{prefix}.bias"))
            for role in ("attn.c_attn", "attn.c_proj", "mlp.c_fc", "mlp.c_proj"):
                setattr(block, role.replace(".", "_"), param(f"h.{i}.{role}"))
            self.blocks.append(block)
        self.final_weight = param("transformer.layer_norm_f.weight")
        self.final_bias = param("transformer.layer_norm_f.bias")
        self.head = param("output")  # [128, 1024]
        self.register_buffer("bins", torch.from_numpy(BINS.copy()).to(torch.float32))
        self.register_buffer("mask", torch.ones(CONTEXT_LENGTH, CONTEXT_LENGTH, dtype=torch.bool).tril())

    @classmethod
    def from_onnx(cls, path: str | Path, device: str | torch.device = "cpu") -> TinyPhysicsTorch:
        """The twin of the ONNX file at ``path``, in float32 on ``device`` (``"cpu"`` or ``"cuda"``), in eval mode."""
        device = torch.device(device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise AGCError("device cuda was asked for, but torch sees no CUDA device")
        return cls(_initializers(Path(path))).to(device).eval()

    @property
    def width(self) -> int:
        return self.position.shape[1]

    def embed_tokens(self, tokens: torch.Tensor) -> torch.Tensor:
        """The token embeddings ``[..., 64]`` of int64 ``tokens``."""
        return self.token_table[tokens]

    def embed_lataccel(self, lataccel: torch.Tensor, relaxation: str = "blend") -> torch.Tensor:
        """A differentiable token embedding ``[..., 64]`` of lateral accelerations (see :data:`RELAXATIONS`)."""
        lo, hi = LATACCEL_RANGE
        # digitize(right=True) gives token i to (bins[i-1], bins[i]]: position u = i - 1/2 is the centre of token i's range
        centre = 0.0 if relaxation == "nearest" else 0.5
        u = ((lataccel.clamp(lo, hi) - lo) * ((VOCAB_SIZE - 1) / (hi - lo)) + centre).clamp(0, VOCAB_SIZE - 1)
        below = u.detach().floor().clamp(0, VOCAB_SIZE - 2).long()
        w = (u - below.to(u.dtype)).unsqueeze(-1)
        blend = self.token_table[below] * (1 - w) + self.token_table[below + 1] * w
        if relaxation in ("blend", "nearest"):
            return blend
        if relaxation == "straight":
            token = torch.bucketize(lataccel.detach().clamp(lo, hi), self.bins.to(lataccel.dtype), right=False)
            return self.token_table[token] + (blend - blend.detach())
        raise AGCError(f"relaxation must be one of {', '.join(RELAXATIONS)}")

    def forward(self, states: torch.Tensor, tokens: torch.Tensor, last_only: bool = False) -> torch.Tensor:
        """Logits ``[b, T, 1024]`` of ``states [b, T, 4]`` and int64 ``tokens [b, T]`` (``T <= 20``), or those of the
        last position alone, ``[b, 1024]``, with ``last_only``."""
        return self.forward_embedded(states, self.embed_tokens(tokens), last_only)

    def forward_embedded(self, states: torch.Tensor, token_embedding: torch.Tensor, last_only: bool = False) -> torch.Tensor:
        """:meth:`forward` with the tokens given as embeddings ``[b, T, 64]`` (exact or relaxed)."""
        b, n, _ = states.shape
        x = torch.cat([states @ self.state_weight + self.state_bias, token_embedding], dim=-1) + self.position[:n]
        for i, block in enumerate(self.blocks):
            last = last_only and i == len(self.blocks) - 1
            x = self._attention(block, x, last)
            h = F.layer_norm(x, (self.width,), block.mlp_layer_norm_weight, block.mlp_layer_norm_bias, 1e-5)
            x = x + F.gelu(h @ block.mlp_c_fc, approximate="tanh") @ block.mlp_c_proj
        x = F.layer_norm(x, (self.width,), self.final_weight, self.final_bias, 1e-5) @ self.head
        return x[:, -1] if last_only else x

    def _attention(self, block: nn.Module, x: torch.Tensor, last_only: bool) -> torch.Tensor:
        """``x`` plus the block's causal self-attention; with ``last_only`` only the last position is kept."""
        b, n, width = x.shape
        h = F.layer_norm(x, (width,), block.attn_layer_norm_weight, block.attn_layer_norm_bias, 1e-5)
        q, k, v = (h @ block.attn_c_attn).split(width, dim=-1)
        if last_only:
            q, x = q[:, -1:], x[:, -1:]
        heads = [t.reshape(b, t.shape[1], HEADS, width // HEADS).transpose(1, 2) for t in (q, k, v)]
        scores = heads[0] @ heads[1].transpose(-1, -2) / math.sqrt(width // HEADS)
        scores = scores.masked_fill(~self.mask[n - scores.shape[2] : n, :n], float("-inf"))
        out = (scores.softmax(dim=-1) @ heads[2]).transpose(1, 2).reshape(b, q.shape[1], width)
        return x + out @ block.attn_c_proj


class Rollout(NamedTuple):
    """An expected-value rollout over ``H`` steps, each field ``[b, H]``.

    :param lataccel: the expected lateral acceleration after each step (the path fed back)
    :param variance: the variance of each step's clipped prediction under the token distribution
    :param lataccel_cost: the expected ``(target - lataccel)^2`` of each step, unweighted
    :param jerk_cost: the expected ``(lataccel - previous)^2`` of each step, unweighted, against the previous step's
        expected value
    """

    lataccel: torch.Tensor
    variance: torch.Tensor
    lataccel_cost: torch.Tensor
    jerk_cost: torch.Tensor


def expected_rollout(
    net: TinyPhysicsTorch,
    past_actions: torch.Tensor,
    exogenous: torch.Tensor,
    past_tokens: torch.Tensor,
    current: torch.Tensor,
    actions: torch.Tensor,
    targets: torch.Tensor,
    relaxation: str = "blend",
) -> Rollout:
    """Play ``actions`` on the expected-value plant from step ``t``, differentiably in ``actions`` (and ``current``).

    :param net: the twin
    :param past_actions: the steers of steps ``t-19 .. t-1``, ``[b, 19]``
    :param exogenous: ``(roll_lataccel, v_ego, a_ego)`` of steps ``t-19 .. t+H-1``, ``[b, 19 + H, 3]``
    :param past_tokens: the tokens of the lateral accelerations of steps ``t-20 .. t-1``, ``[b, 20]`` int64
    :param current: the lateral acceleration after step ``t-1``, ``[b]``
    :param actions: the steers of steps ``t .. t+H-1``, ``[b, H]`` (clipped to the steer range by the caller)
    :param targets: the target lateral accelerations of steps ``t .. t+H-1``, ``[b, H]``
    :param relaxation: how fed-back values enter the context, see :data:`RELAXATIONS`
    """
    horizon = actions.shape[1]
    window = CONTEXT_LENGTH
    steer = torch.cat([past_actions, actions], dim=1)
    states = torch.cat([steer.unsqueeze(-1), exogenous], dim=-1)
    embedded = net.embed_tokens(past_tokens)
    bins = net.bins.to(actions.dtype)
    previous = current
    fields: list[list[torch.Tensor]] = [[], [], [], []]
    for k in range(horizon):
        logits = net.forward_embedded(states[:, k : k + window], embedded[:, -window:], last_only=True)
        p = torch.softmax(logits.to(actions.dtype) / TEMPERATURE, dim=-1)
        values = torch.minimum(torch.maximum(bins, previous[:, None] - MAX_ACC_DELTA), previous[:, None] + MAX_ACC_DELTA)
        mean = (p * values).sum(-1)
        moments = (mean, (p * (values - mean[:, None]) ** 2).sum(-1))
        costs = ((p * (values - targets[:, k, None]) ** 2).sum(-1), (p * (values - previous[:, None]) ** 2).sum(-1))
        for field, value in zip(fields, (*moments, *costs), strict=True):
            field.append(value)
        embedded = torch.cat([embedded, net.embed_lataccel(mean, relaxation).unsqueeze(1)], dim=1)
        previous = mean
    return Rollout(*(torch.stack(field, dim=1) for field in fields))


def resolve_device(device: str) -> str:
    """``auto`` is ``cuda`` where torch sees a GPU and ``cpu`` elsewhere; ``cpu`` and ``cuda`` pass through."""
    if device not in ("auto", "cpu", "cuda"):
        raise AGCError(f"device must be auto, cpu or cuda, not {device!r}")
    if device == "auto":
        return "cuda" if torch.cuda.is_available() else "cpu"
    return device


class TorchPhysicsModel:
    """:class:`~sb3_agc.sim.model.PhysicsModel`'s interface on the twin, so that a :class:`~sb3_agc.sim.batch.BatchSim`
    (a search's branches) can run on it, plus counted differentiable rollouts from a batch's current step.

    Rows are counted as onnxruntime's are, one per context window evaluated; a backward pass through a rollout counts
    as two rows per window.

    :param path: the ``.onnx`` file the twin is read from
    :param device: ``cpu``, ``cuda`` or ``auto``
    :param counts_into: a model whose ``calls`` and ``rows`` count this one's too (see :func:`twin_of`)
    """

    def __init__(self, path: str | Path, device: str = "cpu", counts_into: PhysicsModel | None = None):
        self.path = Path(path)
        self.device = torch.device(resolve_device(device))
        self.net = TinyPhysicsTorch.from_onnx(self.path, self.device)
        self.counts_into = counts_into
        self.calls = 0
        self.rows = 0

    def count(self, windows: int, backward: bool = False) -> None:
        """Count one call of ``windows`` context windows (three rows each when a backward pass follows)."""
        rows = windows * (3 if backward else 1)
        for counter in (self, self.counts_into) if self.counts_into is not None else (self,):
            counter.calls += 1
            counter.rows += rows

    def logits(self, states: np.ndarray, tokens: np.ndarray) -> np.ndarray:
        """Last-step logits ``[b, 1024]`` float32, as :meth:`PhysicsModel.logits` gives them."""
        self.count(len(states))
        with torch.inference_mode():
            out = self.net(torch.from_numpy(states).to(self.device), torch.from_numpy(tokens).to(self.device), True)
        return out.cpu().numpy()

    def rollout_inputs(self, sim: BatchSim, horizon: int) -> dict[str, torch.Tensor]:
        """The arguments of :func:`expected_rollout` but ``actions``, for every row of ``sim`` at its step ``t``.

        Steps past the segment's end repeat its last row, so any horizon can be asked for.
        """
        t, s, d = sim.t, sim.seg, sim.data
        steps = np.minimum(np.arange(t - CONTEXT_LENGTH + 1, t + horizon), d.target.shape[1] - 1)
        arrays = {
            "past_actions": sim.action[:, t - CONTEXT_LENGTH + 1 : t],
            "exogenous": d.states32[s[:, None], steps[None]],
            "past_tokens": sim.tokens[:, t - CONTEXT_LENGTH : t],
            "current": sim.current,
            "targets": d.target[s[:, None], steps[None, CONTEXT_LENGTH - 1 :]],
        }
        return {
            name: torch.as_tensor(x, dtype=torch.int64 if name == "past_tokens" else torch.float32, device=self.device)
            for name, x in arrays.items()
        }

    def stats(self) -> dict[str, int]:
        return {"model_calls": self.calls, "model_rows": self.rows}


_TWINS: weakref.WeakKeyDictionary = weakref.WeakKeyDictionary()


def twin_of(model: PhysicsModel, device: str = "auto") -> TorchPhysicsModel:
    """The twin of ``model``'s file on ``device``, built once per model and device; its rows count into ``model``'s
    too, so a search on the twin reports its budget where an onnxruntime search would."""
    twins = _TWINS.setdefault(model, {})
    device = resolve_device(device)
    if device not in twins:
        twins[device] = TorchPhysicsModel(model.path, device, counts_into=model)
    return twins[device]


def step_costs(rollout: Rollout, t: int) -> torch.Tensor:
    """Each step's expected share of the official total cost, ``[b, H]``, for a rollout that starts at step ``t``
    (zero outside the cost window, and no jerk on its first step, as :meth:`BatchSim.expected_step_cost`)."""
    like = rollout.lataccel
    lataccel, jerk = (
        torch.as_tensor(w, dtype=like.dtype, device=like.device) for w in step_weights(np.arange(t, t + like.shape[1]))
    )
    return lataccel * rollout.lataccel_cost + jerk * rollout.jerk_cost
