"""Fit the warm-up steer estimator (sb3_agc.sim.warmup) on training segments and print how well it estimates.

    python bench/warmup_steer.py [--data DIR] [--skip N] [--holdout N] [--ridge LAMBDA] [--out FILE]

Fits on the segments of ``--data`` after the first ``--skip`` ones (leave out the segments a planner is tuned on), but
the last ``--holdout``, and prints the estimate's RMSE and R^2 over the 20 warm-up steps that a planner's context
holds, on the fit's segments and on the held-out ones. ``--out`` writes the coefficients; the shipped ones are
``sb3_agc/sim/warmup_steer.npz``, fitted with ``--skip 0 --holdout 0`` on the 300 training segments.
"""

import argparse
from pathlib import Path

import numpy as np

from sb3_agc.sim.segments import SegmentBatch, read_segment
from sb3_agc.sim.warmup import ESTIMATED, fit


def report(name: str, estimator, segments) -> None:
    if not segments:
        return
    data = SegmentBatch.stack(segments)
    steer = data.steer[:, ESTIMATED]
    error = estimator(data, np.arange(len(segments))) - steer
    rmse, r2 = np.sqrt(np.mean(error**2)), 1 - np.var(error) / np.var(steer)
    print(f"{name}: {len(segments)} segments, steer rms {np.sqrt(np.mean(steer**2)):.4f}, RMSE {rmse:.4f}, R^2 {r2:.3f}")


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data", default="../shared/data/train")
    parser.add_argument("--skip", type=int, default=0)
    parser.add_argument("--holdout", type=int, default=50)
    parser.add_argument("--ridge", type=float, default=1.0)
    parser.add_argument("--out", type=Path)
    args = parser.parse_args()
    files = sorted(Path(args.data).glob("*.csv"))[args.skip :]
    if len(files) <= args.holdout:
        raise SystemExit(f"warmup_steer.py: {args.data} has {len(files)} segments after --skip, not more than --holdout")
    segments = [read_segment(f) for f in files]
    cut = len(segments) - args.holdout
    estimator = fit(segments[:cut], args.ridge)
    print(f"fitted on {files[0].stem}..{files[cut - 1].stem}, ridge {args.ridge:g}")
    report("fit", estimator, segments[:cut])
    report("held out", estimator, segments[cut:])
    if args.out:
        estimator.save(args.out)
        print(f"wrote {args.out}")


if __name__ == "__main__":
    main()
