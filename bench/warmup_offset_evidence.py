"""Does anything a controller is shown before its first control step identify the warm-up estimates' common error?

    python bench/warmup_offset_evidence.py [--data DIR] [--num-segs 40] [--first 42]

The warm-up steer estimates (``sb3_agc.sim.warmup``) err by nearly one number per segment, and ``refine`` finds that
number from the simulator's outputs once control starts. This checks two earlier sources, against the logged steers
(read here only to score them): the model's likelihood of the warm-up's shown lateral accelerations (steps ``--first``
to 99) under the shifted estimates, and a cross-validated ridge regression of the error on the warm-up's segment-level
statistics. It prints each one's correlation with the error it should correct and the error's RMSE after it.
"""

import argparse

import numpy as np

from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTEXT_LENGTH, CONTROL_START_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import SegmentBatch, read_segment
from sb3_agc.sim.warmup import ESTIMATED, offset_posterior, shipped


def report(name: str, correction: np.ndarray, error: np.ndarray) -> None:
    rmse = np.sqrt(np.mean((error + correction) ** 2))
    print(f"{name}: correlation {np.corrcoef(correction, -error)[0, 1]:+.3f}, error RMSE after {rmse:.4f}")


def segment_statistics(data: SegmentBatch, estimates: np.ndarray) -> np.ndarray:
    """Standardised warm-up statistics per segment, and a constant."""
    w = slice(CONTEXT_LENGTH, CONTROL_START_IDX)
    lat, roll, v, a = data.target[:, w], data.roll_lataccel[:, w], data.v_ego[:, w], data.a_ego[:, w]
    x = np.stack(
        [lat.mean(1), lat.std(1), roll.mean(1), roll.std(1), v.mean(1), v.std(1), a.mean(1), (lat - roll).mean(1)]
        + [lat[:, -20:].mean(1), roll[:, -20:].mean(1), v[:, -1], (lat[:, -20:] / np.maximum(v[:, -20:], 1) ** 2).mean(1)]
        + [estimates.mean(1), estimates.std(1), estimates[:, -1]],
        axis=1,
    )
    return np.concatenate([(x - x.mean(0)) / (x.std(0) + 1e-9), np.ones((len(x), 1))], axis=1)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=40)
    parser.add_argument("--first", type=int, default=42, help="the first warm-up step whose lateral acceleration is weighed")
    args = parser.parse_args()
    model = PhysicsModel(resolve_model(args.model))
    data = SegmentBatch.stack([read_segment(s) for s in resolve_segments(args.data, args.num_segs)])
    rows = np.arange(len(data.names))
    steps = np.arange(args.first - CONTEXT_LENGTH + 1, CONTROL_START_IDX)  # the steers the observed steps read
    estimates = shipped()(data, rows, steps)
    error = (estimates - data.steer[:, steps])[:, -len(ESTIMATED) :].mean(axis=1)  # over the steps a context holds
    print(f"{len(rows)} segments: the estimates' common error has RMSE {np.sqrt(np.mean(error**2)):.4f}")
    likelihood = np.zeros(len(rows))
    for chunk in np.array_split(rows, max(1, len(rows) // 20)):  # the model's batch stays within memory
        sim = BatchSim(model, data, chunk)
        while sim.t < CONTROL_START_IDX:  # the warm-up plays the logged steers, whatever is asked, and shows the logged values
            sim.step(np.zeros(len(chunk)))
        observed = np.arange(args.first, CONTROL_START_IDX)
        likelihood[chunk] = offset_posterior(sim, estimates[chunk], steps, observed)[0]
    report(f"the model's likelihood of warm-up steps {args.first}-{CONTROL_START_IDX - 1}", likelihood, error)
    x = segment_statistics(data, estimates)
    fold = np.random.default_rng(0).permutation(len(rows)) % 10
    for ridge in (1.0, 10.0, 100.0):
        predicted = np.zeros(len(rows))
        for f in range(10):
            fit = fold != f
            weights = np.linalg.solve(x[fit].T @ x[fit] + ridge * np.eye(x.shape[1]), x[fit].T @ error[fit])
            predicted[~fit] = x[~fit] @ weights
        report(f"ridge {ridge:g} on segment statistics, 10-fold", -predicted, error)


if __name__ == "__main__":
    main()
