"""The warm-up steers that a controller is never shown, estimated from what it is shown.

Before ``CONTROL_START_IDX`` the official simulator plays the logged steer and shows the controller only the logged
lateral accelerations and states; from then on, the future plan shows the logged lateral accelerations ahead. The
model's context holds the last 20 steers, so for a planner's first 19 control steps it holds warm-up steers. A planner
that puts its own discarded warm-up outputs there (the PID's, near 0 because the warm-up error is 0) predicts its
first control steps for a car that was not steering, and plans on that.

:class:`SteerEstimator` is a ridge regression of the logged steer at step ``k`` on the lateral accelerations and roll
accelerations of steps ``k - 3 .. k + 6`` and on speed and acceleration (each term also divided by the speed, by its
square, and multiplied by it), fitted on training segments' warm-ups (:func:`fit`, ``bench/warmup_steer.py``). For the
steers of the context at the first control step it reads steps up to ``CONTROL_START_IDX + 5``, which the future plan
shows, and never a steer. The shipped coefficients (``warmup_steer.npz``) were fitted on the 300 training segments
``../shared/data/train`` (00100-00399).

The estimate's error is nearly one number per segment: on 100 held-out training segments its errors at the 20 steps
correlate 0.95 or more at every lag (RMSE 0.089). The simulator's own outputs from the first control step on were
drawn from the model with the logged steers in its context, so each one is evidence about that common error:
:func:`offset_posterior` weighs a common offset given the lateral accelerations the controller has been shown since
the first control step (a Gaussian prior of sd :data:`OFFSET_SD` on a grid of offsets, the model's exact token
likelihood), reading the controller's own steers from then on and never a logged one, and :func:`refine` shifts the
estimates by its mean, or by a few offsets that span it.

Before the first control step nothing identifies the offset (``bench/warmup_offset_evidence.py`` on the 300
training segments, the estimator's own fit set, where the error's RMSE is 0.085): neither the model's likelihood of
the warm-up's shown lateral accelerations under the shifted estimates (the posterior mean it gives correlates 0.05
with the error it should correct; shifting by it raises the RMSE to 0.118) nor a ridge regression of the error on
the warm-up's segment-level statistics (10-fold cross-validated: correlation -0.03, RMSE 0.087 or more).
"""

import functools
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from sb3_agc.errors import AGCError
from sb3_agc.sim.batch import BatchSim, softmax
from sb3_agc.sim.constants import CONTEXT_LENGTH, CONTROL_START_IDX, STEER_RANGE, TEMPERATURE
from sb3_agc.sim.segments import Segment, SegmentBatch

LAGS = np.arange(-3, 7)  # the steps around k whose lateral and roll accelerations a steer's estimate reads
ESTIMATED = np.arange(CONTROL_START_IDX - CONTEXT_LENGTH, CONTROL_START_IDX)  # the warm-up steps a context can hold
FIT_STEPS = np.arange(CONTEXT_LENGTH + 10, CONTROL_START_IDX)  # warm-up steps a fit learns from
SHIPPED = Path(__file__).with_name("warmup_steer.npz")
OFFSET_SD = 0.09  # the prior sd of the estimates' common error: their RMSE on 100 held-out training segments
OFFSETS = np.linspace(-0.3, 0.3, 25)  # the common offsets that refine() weighs, about 3.3 prior sds either side


def features(lataccel: np.ndarray, roll: np.ndarray, v_ego: np.ndarray, a_ego: np.ndarray, k: int) -> np.ndarray:
    """The regression's inputs for step ``k`` of rows of segment columns ``[rows, T]``: ``[rows, 86]``."""
    speed = np.maximum(v_ego[:, k], 1.0)[:, None]
    base = np.concatenate([lataccel[:, k + LAGS], roll[:, k + LAGS], a_ego[:, k, None]], axis=1)
    return np.concatenate([base, base / speed, base / speed**2, base * speed, speed, 1 / speed], axis=1)


def estimate(columns: tuple, steps, centre, scale, weights, bias) -> np.ndarray:
    """The estimated steers of ``steps`` for rows of segment columns ``(lataccel, roll, v_ego, a_ego)``, each
    ``[rows, T]``: ``[rows, len(steps)]``. A row-wise sum, not a matrix product, so that a row's estimate does not
    depend on the rows beside it. Like :func:`features` it needs only numpy: exported controllers copy both."""
    steer = [np.sum((features(*columns, k) - centre) / scale * weights, axis=1) + bias for k in steps]
    return np.clip(np.stack(steer, axis=1), *STEER_RANGE)


@dataclass(frozen=True)
class SteerEstimator:
    """``steer = ((features - centre) / scale) @ weights + bias``, clipped to the steer range.

    :param centre: the features' means on the fit's data
    :param scale: their standard deviations
    :param weights: the ridge weights on standardised features
    :param bias: the mean steer
    """

    centre: np.ndarray
    scale: np.ndarray
    weights: np.ndarray
    bias: float

    def __call__(self, data: SegmentBatch, seg: np.ndarray, steps: np.ndarray = ESTIMATED) -> np.ndarray:
        """The estimated steers of warm-up ``steps`` (default: those a context can hold) for rows ``seg`` of
        ``data``, ``[rows, len(steps)]``; every step's estimate reads steps up to ``CONTROL_START_IDX + 5`` at most."""
        if not (np.all(steps >= CONTEXT_LENGTH - LAGS[0]) and np.all(steps < CONTROL_START_IDX)):
            raise ValueError(f"warm-up steer estimates exist for steps {CONTEXT_LENGTH - LAGS[0]}..{CONTROL_START_IDX - 1}")
        columns = (data.target[seg], data.roll_lataccel[seg], data.v_ego[seg], data.a_ego[seg])
        return estimate(columns, steps, self.centre, self.scale, self.weights, self.bias)

    def save(self, path: Path) -> None:
        np.savez(path, centre=self.centre, scale=self.scale, weights=self.weights, bias=self.bias)

    @classmethod
    def load(cls, path: Path = SHIPPED) -> "SteerEstimator":
        try:
            with np.load(path) as f:
                return cls(f["centre"], f["scale"], f["weights"], float(f["bias"]))
        except (OSError, KeyError, ValueError):
            raise AGCError(f"{path}: not a warm-up steer estimator") from None


@functools.cache
def shipped() -> SteerEstimator:
    """The shipped estimator (``warmup_steer.npz``), read once per process: envs and searches ask for it per episode."""
    return SteerEstimator.load()


def fit(segments: list[Segment], ridge: float = 1.0) -> SteerEstimator:
    """Ridge-fit the logged steers of ``segments``' warm-ups (steps ``FIT_STEPS``).

    :param ridge: the penalty on the squared weights of standardised features, in summed squared errors
    """
    data = SegmentBatch.stack(segments)
    columns = (data.target, data.roll_lataccel, data.v_ego, data.a_ego)
    x = np.concatenate([features(*columns, k) for k in FIT_STEPS])
    y = np.concatenate([data.steer[:, k] for k in FIT_STEPS])
    centre, scale = x.mean(axis=0), x.std(axis=0) + 1e-9
    z = (x - centre) / scale
    weights = np.linalg.solve(z.T @ z + ridge * np.eye(z.shape[1]), z.T @ (y - y.mean()))
    return SteerEstimator(centre, scale, weights, float(y.mean()))


def offset_posterior(
    sim: BatchSim, estimates: np.ndarray, steps: np.ndarray = ESTIMATED, observed: np.ndarray | None = None
) -> tuple[np.ndarray, np.ndarray]:
    """The posterior mean and sd of the common error of ``estimates`` (of the steers of ``steps``, one row per row of
    ``sim``), given the lateral accelerations of ``observed`` steps (default: those that ``sim`` returned from
    ``CONTROL_START_IDX`` to its step ``t - 1`` whose contexts hold warm-up steers): ``[rows]`` each, the prior's
    where none is observed. Each such step's likelihood is the model's probability of its token, with the estimates
    plus an offset in place of the steers of ``steps`` and ``sim``'s own steers elsewhere; the model rows it evaluates
    (``len(OFFSETS)`` per row and observed step) count on ``sim``'s model.
    """
    if observed is None:
        observed = np.arange(CONTROL_START_IDX, min(sim.t, CONTROL_START_IDX + CONTEXT_LENGTH - 1))
    rows, grid, n = len(sim), len(OFFSETS), len(observed)
    log_posterior = np.broadcast_to(-(OFFSETS**2) / (2 * OFFSET_SD**2), (rows, grid))
    if n:
        steer = np.repeat(sim.action[:, None], grid, axis=1)  # [rows, grid, T]; warm-up columns are replaced below
        steer[:, :, steps] = estimates[:, None] + OFFSETS[None, :, None]
        windows = observed[:, None] + np.arange(1 - CONTEXT_LENGTH, 1)  # [n, 20] the steps each observed step reads
        states = np.empty((rows, grid, n, CONTEXT_LENGTH, 4), dtype=np.float32)
        states[..., 0] = steer[:, :, windows]
        states[..., 1:] = sim.data.states32[sim.seg][:, None, windows]
        tokens = np.broadcast_to(sim.tokens[:, None, windows - 1], (rows, grid, n, CONTEXT_LENGTH))
        logits = sim.model.logits(states.reshape(-1, CONTEXT_LENGTH, 4), tokens.reshape(-1, CONTEXT_LENGTH))
        probs = softmax(logits / TEMPERATURE).reshape(rows, grid, n, -1)
        drawn = np.take_along_axis(probs, sim.tokens[:, None, observed, None].repeat(grid, axis=1), axis=-1)[..., 0]
        log_posterior = log_posterior + np.log(np.maximum(drawn, 1e-30)).sum(axis=2)
    weights = np.exp(log_posterior - log_posterior.max(axis=1, keepdims=True))
    weights /= weights.sum(axis=1, keepdims=True)
    mean = weights @ OFFSETS if n else np.zeros(rows)  # the prior's, exactly 0 by its symmetry
    return mean, np.sqrt(np.maximum(weights @ OFFSETS**2 - mean**2, 0.0))


def refine(sim: BatchSim, estimates: np.ndarray, draws: int = 1) -> tuple[np.ndarray, np.ndarray]:
    """``estimates`` shifted by offsets drawn from :func:`offset_posterior`, ``[rows, draws, len(ESTIMATED)]``, and
    the draws' weights, ``[draws]``: the nodes and weights of a ``draws``-point Gauss-Hermite rule on the Gaussian of
    the posterior's mean and sd, so that a mean over the draws integrates over what the offset may be (one draw: the
    posterior mean; before any step is observed, the estimates themselves)."""
    mean, sd = offset_posterior(sim, estimates)
    nodes, weights = np.polynomial.hermite_e.hermegauss(draws)
    offsets = mean[:, None] + sd[:, None] * nodes if draws > 1 else mean[:, None]
    return np.clip(estimates[:, None] + offsets[..., None], *STEER_RANGE), weights / weights.sum()
