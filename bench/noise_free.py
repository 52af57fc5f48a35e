"""A controller's cost on the sampled plant (the official simulator) and on the noise-free, expected-value plant.

    python bench/noise_free.py [--data DIR] [--num-segs N] [--method pid|PRESET] [--set key=value ...]

On the expected-value plant every step's lateral acceleration is the expectation of the clipped prediction instead of
a sampled token (what the search's ``transitions=expected`` branches plan on). The gap between the two costs is what
the sampling noise costs this controller: a planner that is near-optimal on its own model can still lose much of
its gain to the noise.
"""

import argparse

import numpy as np

from sb3_agc.controllers import controller_factory
from sb3_agc.search import Planner, preset
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import rollout
from sb3_agc.sim.segments import Segment, SegmentBatch, read_segment
from sb3_agc.zoo.training import parse_params


def costs(model: PhysicsModel, segments: list, method: str, settings: dict, expected: bool) -> dict[str, float]:
    sim = BatchSim(model, SegmentBatch.stack([s if isinstance(s, Segment) else read_segment(s) for s in segments]))
    sim.expected = expected
    controller = controller_factory("pid")(sim) if method == "pid" else Planner(sim, preset(method, **settings))
    return {k: float(np.mean(v)) for k, v in rollout(sim, controller).costs().items()}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=4)
    parser.add_argument("--method", default="pid")
    parser.add_argument("--set", action="append", default=[], help="a search setting, key=value")
    args = parser.parse_args()
    model = PhysicsModel(resolve_model(args.model))
    segments = resolve_segments(args.data, args.num_segs)
    settings = parse_params(args.set, sep="=", what="search setting")
    for plant, expected in (("sampled", False), ("expected-value", True)):
        c = costs(model, segments, args.method, settings, expected)
        print(
            f"{args.method} on the {plant} plant, {len(segments)} segments: total {c['total_cost']:.2f} "
            f"(lataccel {c['lataccel_cost']:.3f}, jerk {c['jerk_cost']:.2f})",
            flush=True,
        )


if __name__ == "__main__":
    main()
