"""How much of a controller's cost the simulator's sampling noise explains, and how the controller reacts to it.

    python bench/noise_shares.py [--data DIR] [--num-segs N] [--method pid|PRESET|MODEL.zip] [--set key=value ...]

Along the controller's run on the sampled plant (the official simulator), each control step's innovation is its
sampled lateral acceleration minus the expectation the model gave it from the same context. The script prints, in
cost units per segment:

- floor: the innovations' own cost, in the lataccel and the jerk term of their step (no controller removes it: a
  step's steer moves the next steps' lateral acceleration, not its own);
- propagated: the tracking cost of the planned error (target minus the step's expectation) that a least-squares fit
  on the previous 8 innovations explains: the noise that the model carries forward before the controller undoes it;
- residual: the rest of the planned error's tracking cost, the controller's own error;
- the fit's coefficients on the innovations 1-4 steps back, and the steer's reaction: the coefficient of a step's
  steer change on the previous step's innovation (the sign flipped: steer per unit of lateral acceleration).

The shares do not add up to the total: the fits leave out the first 10 control steps (the warm-up's transient), and
the jerk of the planned path is in none of them.
"""

import sys
from pathlib import Path

import numpy as np

from sb3_agc.sim.batch import JERK_WEIGHT, LATACCEL_WEIGHT, outcomes
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import make_factory

sys.path.insert(0, str(Path(__file__).parent))  # the sibling module with the shared options
from options import planner_parser, resolve  # noqa: E402

LAGS = 8  # innovations in the fit of the planned error
FIT_FROM = CONTROL_START_IDX + 10  # steps the fits use: past the first control steps' warm-up transient
REACT_LAGS = 4  # innovations in the fit of the steer's changes
SHOWN_LAGS = 4  # the planned error's coefficients printed


def lagged(x: np.ndarray, steps: np.ndarray, lags: int) -> np.ndarray:
    """``x`` at ``steps - 1 .. steps - lags``, ``[rows, steps, lags]``."""
    return np.stack([x[:, steps - k] for k in range(1, lags + 1)], axis=-1)


def fit(features: np.ndarray, y: np.ndarray) -> np.ndarray:
    """Least-squares coefficients of ``y`` on ``features`` and a constant (the constant last)."""
    flat = features.reshape(-1, features.shape[-1])
    return np.linalg.lstsq(np.c_[flat, np.ones(len(flat))], y.reshape(-1), rcond=None)[0]


def shares(target: np.ndarray, lataccel: np.ndarray, expected: np.ndarray, action: np.ndarray) -> dict:
    """The decomposition above from one run's ``[rows, T]`` histories: each row's floor, propagated and residual
    share (``[rows]``; the fits are over all rows), the planned error's lags and the steer's reaction."""
    innovation = lataccel - expected
    cost = slice(CONTROL_START_IDX, COST_END_IDX)
    jerk = slice(CONTROL_START_IDX + 1, COST_END_IDX)  # the first control step has no jerk term
    floor = LATACCEL_WEIGHT * np.sum(innovation[:, cost] ** 2, axis=1) + JERK_WEIGHT * np.sum(innovation[:, jerk] ** 2, axis=1)
    steps = np.arange(FIT_FROM, COST_END_IDX)
    planned = (target - expected)[:, steps]
    past = lagged(innovation, steps, LAGS)
    coef = fit(past, planned)
    explained = past @ coef[:LAGS]
    steer = np.arange(FIT_FROM + 10, COST_END_IDX)
    reaction = fit(lagged(innovation, steer, REACT_LAGS), action[:, steer] - action[:, steer - 1])
    return {
        "floor": floor,
        "propagated": LATACCEL_WEIGHT * np.sum(explained**2, axis=1),
        "residual": LATACCEL_WEIGHT * np.sum((planned - explained) ** 2, axis=1),
        "lags": coef[:SHOWN_LAGS],
        "reaction": float(-reaction[0]),
    }


def run(model: PhysicsModel, segments: list, method: str, settings: dict) -> tuple[list[dict], dict]:
    """The controller's per-segment results on ``segments`` (one batch) and its :func:`shares`."""
    kept: dict[str, np.ndarray] = {}

    def on_batch(_, sim) -> None:  # each step's expectation from its own realised context
        expected = np.zeros_like(sim.lataccel)
        for t in range(CONTROL_START_IDX, COST_END_IDX):
            p = sim.distribution(t).astype(np.float64)
            expected[:, t] = np.sum(p * outcomes(sim.lataccel[:, t - 1]), axis=1) / np.sum(p, axis=1)
        kept.update(target=sim.data.target[sim.seg], lataccel=sim.lataccel, expected=expected, action=sim.action)

    results = evaluate(model, segments, make_factory(method, settings or None), len(segments), on_batch)
    return results, shares(**kept)


def main() -> None:
    args = planner_parser(__doc__, "pid").parse_args()
    model, segments, settings = resolve(args)
    results, s = run(model, segments, args.method, settings)
    total, floor, propagated, residual = (
        np.mean(x) for x in ([r["total_cost"] for r in results], s["floor"], s["propagated"], s["residual"])
    )
    print(
        f"{args.method} {settings or ''} on {len(segments)} segments: total {total:.2f}; floor {floor:.2f}, "
        f"propagated {propagated:.2f}, residual {residual:.2f}; planned error on the innovations 1-4 steps "
        f"back {np.round(s['lags'], 2).tolist()}; steer reaction {s['reaction']:.2f} per unit innovation"
    )


if __name__ == "__main__":
    main()
