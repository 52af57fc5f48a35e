"""The batched, exact TinyPhysics simulator: many rows in lockstep, one model call per step."""

import copy
from typing import NamedTuple

import numpy as np

from sb3_agc.sim.constants import (
    BINS,
    CONTEXT_LENGTH,
    CONTROL_START_IDX,
    COST_END_IDX,
    DEL_T,
    FUTURE_PLAN_STEPS,
    LAT_ACCEL_COST_MULTIPLIER,
    MAX_ACC_DELTA,
    STEER_RANGE,
    TEMPERATURE,
    encode,
    nearest_token,
)
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import SegmentBatch

# Weights that split the official total cost into per-step terms over the cost window.
LATACCEL_WEIGHT = LAT_ACCEL_COST_MULTIPLIER * 100 / (COST_END_IDX - CONTROL_START_IDX)
JERK_WEIGHT = 100 / (COST_END_IDX - CONTROL_START_IDX - 1) / DEL_T**2


def step_weights(steps: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """The lataccel and jerk weights of each step's share of the official total cost: zero outside the cost window,
    and no jerk on its first step (the weights :meth:`BatchSim.step_cost` applies)."""
    inside = (steps >= CONTROL_START_IDX) & (steps < COST_END_IDX)
    return LATACCEL_WEIGHT * inside, JERK_WEIGHT * (inside & (steps > CONTROL_START_IDX))


class State(NamedTuple):
    """The vehicle state handed to a controller (arrays in the batched form, floats in the official one)."""

    roll_lataccel: np.ndarray
    v_ego: np.ndarray
    a_ego: np.ndarray


class FuturePlan(NamedTuple):
    """The next rows' plan, ``t+1 .. t+49`` (``[rows, 49]`` arrays in the batched form, lists in the official one)."""

    lataccel: np.ndarray
    roll_lataccel: np.ndarray
    v_ego: np.ndarray
    a_ego: np.ndarray


def outcomes(previous: np.ndarray) -> np.ndarray:
    """Every token's lateral acceleration after the step's clip to ``previous +- MAX_ACC_DELTA``, ``[rows, 1024]``."""
    return np.clip(BINS, previous[:, None] - MAX_ACC_DELTA, previous[:, None] + MAX_ACC_DELTA)


def softmax(x: np.ndarray) -> np.ndarray:
    """The official softmax over the last axis, in the input's dtype."""
    e = np.exp(x - np.max(x, axis=-1, keepdims=True))
    return e / np.sum(e, axis=-1, keepdims=True)


class BatchSim:
    """Rows of segments stepped in lockstep from step CONTEXT_LENGTH on, each bit-identical to the official rollout.

    Every history is a ``[rows, T]`` array indexed by step; ``t`` is the next step to simulate. Each row draws its
    token from its segment's official RNG stream, unless the batch is a branch, which draws from its own generator.

    :param model: the TinyPhysics model
    :param data: the segments the rows refer to
    :param seg: for each row, the index of its segment in ``data`` (default: one row per segment)
    """

    def __init__(self, model: PhysicsModel, data: SegmentBatch, seg: np.ndarray | None = None):
        self.model = model
        self.data = data
        self.seg = np.arange(len(data.names)) if seg is None else np.asarray(seg)
        shape = (len(self.seg), data.target.shape[1])
        self.action = np.zeros(shape)
        self.requested = np.zeros(shape)  # the controller's outputs, warm-up included (where the logged steer is played)
        self.lataccel = np.zeros(shape)
        self.tokens = np.zeros(shape, dtype=np.int64)
        head = slice(0, CONTEXT_LENGTH)
        self.action[:, head] = data.steer[self.seg, head]
        self.lataccel[:, head] = data.target[self.seg, head]
        self.tokens[:, head] = encode(self.lataccel[:, head])
        self.t = CONTEXT_LENGTH
        self.rng: np.random.Generator | None = None
        self.expected = False  # a branch may step on expected values instead of sampled tokens
        self.nearest = False  # an expected-value branch may feed its values back as their nearest tokens
        self.probs: np.ndarray | None = None  # the last step's token distribution

    def __len__(self) -> int:
        return len(self.seg)

    @property
    def current(self) -> np.ndarray:
        """The current lateral acceleration of each row (the result of step ``t - 1``)."""
        return self.lataccel[:, self.t - 1]

    def target_at(self, t: int) -> np.ndarray:
        return self.data.target[self.seg, t]

    def inputs(self) -> tuple[np.ndarray, np.ndarray, State, FuturePlan]:
        """The official controller arguments for step ``t``: target, current lataccel, state and future plan."""
        t, s, d = self.t, self.seg, self.data
        plan = slice(t + 1, t + FUTURE_PLAN_STEPS)
        state = State(d.roll_lataccel[s, t], d.v_ego[s, t], d.a_ego[s, t])
        future = FuturePlan(d.target[s, plan], d.roll_lataccel[s, plan], d.v_ego[s, plan], d.a_ego[s, plan])
        return d.target[s, t], self.current, state, future

    def step(self, action: np.ndarray, uniforms: np.ndarray | None = None) -> np.ndarray:
        """Play ``action`` (ignored in warm-up, where the logged steer is used) and simulate step ``t``.

        :param action: one steer per row
        :param uniforms: one draw in [0, 1) per row for the token sample; default: the row's stream (unused by an
            expected-value branch, whose new lateral acceleration is the expectation of the clipped prediction)
        :return: the new current lateral acceleration of each row
        """
        t, s, d = self.t, self.seg, self.data
        self._play(action)
        probs = self.distribution(t)
        self.probs = probs

        current = self.current
        if self.expected:
            p = probs.astype(np.float64)
            pred = np.sum(p * outcomes(current), axis=1) / np.sum(p, axis=1)
        else:
            if uniforms is None:
                uniforms = d.uniforms[s, t] if self.rng is None else self.rng.random(len(s))
            # np.random.choice(p=probs): a right-sided search of one uniform in the normalised float64 CDF.
            cdf = np.cumsum(probs.astype(np.float64), axis=1)
            cdf /= cdf[:, -1:]
            token = np.count_nonzero(cdf <= uniforms[:, None], axis=1)
            pred = np.clip(BINS[token], current - MAX_ACC_DELTA, current + MAX_ACC_DELTA)
        new = pred if t >= CONTROL_START_IDX else d.target[s, t]
        self._record(new)
        return new

    def replay(self, action: np.ndarray, lataccel: np.ndarray) -> None:
        """Step ``t`` as :meth:`step` would, with ``lataccel`` as its outcome instead of the model's (no model call):
        a path found elsewhere, such as on the torch twin, written into the histories."""
        self._play(action)
        self.probs = None  # no distribution was computed for this step
        self._record(np.asarray(lataccel, dtype=np.float64))

    def _play(self, action: np.ndarray) -> None:
        t = self.t
        self.requested[:, t] = np.clip(action, *STEER_RANGE)
        self.action[:, t] = (
            np.clip(self.data.steer[self.seg, t], *STEER_RANGE) if t < CONTROL_START_IDX else self.requested[:, t]
        )

    def _record(self, lataccel: np.ndarray) -> None:
        t = self.t
        self.lataccel[:, t] = lataccel
        self.tokens[:, t] = nearest_token(lataccel) if self.expected and self.nearest else encode(lataccel)
        self.t += 1

    def distribution(self, t: int) -> np.ndarray:
        """The model's token distribution for step ``t`` from the histories as they stand, ``[rows, 1024]`` float32
        (one model call; what :meth:`step` samples from)."""
        window = slice(t - CONTEXT_LENGTH + 1, t + 1)
        states = np.empty((len(self.seg), CONTEXT_LENGTH, 4), dtype=np.float32)
        states[..., 0] = self.action[:, window]
        states[..., 1:] = self.data.states32[self.seg, window]
        return softmax(self.model.logits(states, self.tokens[:, t - CONTEXT_LENGTH : t]) / TEMPERATURE)

    def step_cost(self, t: int) -> np.ndarray:
        """Each row's share of the official total cost earned at step ``t`` (zero outside the cost window).

        Summed over an episode the shares give ``total_cost`` up to float rounding.
        """
        if not CONTROL_START_IDX <= t < COST_END_IDX:
            return np.zeros(len(self))
        cost = LATACCEL_WEIGHT * (self.target_at(t) - self.lataccel[:, t]) ** 2
        if t > CONTROL_START_IDX:
            cost += JERK_WEIGHT * (self.lataccel[:, t] - self.lataccel[:, t - 1]) ** 2
        return cost

    def expected_step_cost(self, t: int) -> np.ndarray:
        """The expectation of :meth:`step_cost` over the token distribution of the last step, ``t = self.t - 1``.

        Given the history it is an unbiased, lower-variance estimate of the sampled step's cost (Rao-Blackwellised),
        which a search can use without feeding expected values back into the history.
        """
        if t != self.t - 1:
            raise ValueError("the expected cost is only known for the step just simulated")
        if not CONTROL_START_IDX <= t < COST_END_IDX:
            return np.zeros(len(self))
        previous = self.lataccel[:, t - 1, None]
        values = outcomes(previous[:, 0])
        p = self.probs.astype(np.float64)
        p /= p.sum(axis=1, keepdims=True)
        cost = LATACCEL_WEIGHT * np.sum(p * (self.target_at(t)[:, None] - values) ** 2, axis=1)
        if t > CONTROL_START_IDX:
            cost += JERK_WEIGHT * np.sum(p * (values - previous) ** 2, axis=1)
        return cost

    def step_variance(self) -> np.ndarray:
        """The variance of the last step's clipped prediction under its token distribution, one per row."""
        values = outcomes(self.lataccel[:, self.t - 2])
        p = self.probs.astype(np.float64)
        p /= p.sum(axis=1, keepdims=True)
        mean = np.sum(p * values, axis=1, keepdims=True)
        return np.sum(p * (values - mean) ** 2, axis=1)

    def costs(self) -> dict[str, np.ndarray]:
        """The official costs of each row; needs every step of the cost window simulated."""
        if self.t < COST_END_IDX:
            raise ValueError(f"costs need steps up to {COST_END_IDX - 1}; the batch is at step {self.t}")
        window = slice(CONTROL_START_IDX, COST_END_IDX)
        target = self.data.target[self.seg, window]
        pred = self.lataccel[:, window]
        lataccel_cost = np.mean((target - pred) ** 2, axis=1) * 100
        jerk_cost = np.mean((np.diff(pred, axis=1) / DEL_T) ** 2, axis=1) * 100
        total_cost = lataccel_cost * LAT_ACCEL_COST_MULTIPLIER + jerk_cost
        return {"lataccel_cost": lataccel_cost, "jerk_cost": jerk_cost, "total_cost": total_cost}

    def branch(
        self,
        rows: np.ndarray,
        rng: np.random.Generator,
        expected: bool = False,
        model=None,
        nearest: bool = False,
        warmup: np.ndarray | None = None,
    ) -> "BatchSim":
        """A new batch holding copies of the chosen rows (repeats allowed) that draws from ``rng``.

        The branch shares the read-only segment data; its histories are its own, and it never advances the segments'
        official streams. It is what a controller can know: the logged warm-up steers, which the official interface
        never shows, are replaced in its action history by the controller's own warm-up outputs (:attr:`requested`).

        :param expected: step on the expected next lateral acceleration instead of a sampled token (deterministic)
        :param nearest: with ``expected``, each expected value enters the model's history as its nearest token, not
            the official tokenizer's (the bin at or above it, half a bin high on average: along an expected-value
            rollout the bias feeds back into the model and the path drifts above the sampled plant's mean)
        :param model: the model the branch steps with (default: this batch's); anything with
            :meth:`PhysicsModel.logits`, such as the torch twin's :class:`~sb3_agc.sim.twin.TorchPhysicsModel`
        :param warmup: the controller's estimates of the logged steers of the last 20 warm-up steps, one row per
            branch row (see :mod:`sb3_agc.sim.warmup`), in place of its own warm-up outputs
        """
        new = copy.copy(self)
        new.model = self.model if model is None else model
        new.seg = self.seg[rows]
        new.action = self.action[rows]
        new.action[:, :CONTROL_START_IDX] = self.requested[rows, :CONTROL_START_IDX]
        if warmup is not None:
            new.action[:, CONTROL_START_IDX - CONTEXT_LENGTH : CONTROL_START_IDX] = warmup
        new.requested = new.action
        new.lataccel = self.lataccel[rows]
        new.tokens = self.tokens[rows]
        new.rng = rng
        new.expected = expected
        new.nearest = nearest
        return new
