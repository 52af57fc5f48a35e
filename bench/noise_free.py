"""A controller's cost on the sampled plant (the official simulator) and on the noise-free, expected-value plant.

    python bench/noise_free.py [--data DIR] [--num-segs N] [--method pid|PRESET] [--set key=value ...]

On the expected-value plant every step's lateral acceleration is the expectation of the clipped prediction instead of
a sampled token, fed back into the model's history as its nearest token, as the search's ``transitions=expected``
branches step (``nearest_tokens``): the official tokenizer's bin at or above the value is half a bin high on average,
and a path fed back so drifts above the sampled plant's mean, which every controller on it then pays to track. The gap
between the two costs is what the sampling noise costs this controller: a planner that is near-optimal on its own
model can still lose much of its gain to the noise.

On the sampled plant it also prints the noise floor of the controller's run: the cost of each step's own token
variance, in the lataccel and the jerk term. No controller removes it: a step's steer moves the next steps' lateral
acceleration, not its own (the model's response to this step's steer is about 0 in the same step, 0.5 one step
later, 0.8 two steps later), so each step's sampling noise lands in the cost as drawn.
"""

import sys
from pathlib import Path

import numpy as np

from sb3_agc.controllers import controller_factory
from sb3_agc.search import Planner, preset
from sb3_agc.sim.batch import BatchSim, step_weights
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import rollout
from sb3_agc.sim.segments import SegmentBatch, as_segment

sys.path.insert(0, str(Path(__file__).parent))  # the sibling module with the shared options
from options import planner_parser, resolve  # noqa: E402


def costs(model: PhysicsModel, segments: list, method: str, settings: dict, expected: bool) -> dict[str, float]:
    sim = BatchSim(model, SegmentBatch.stack([as_segment(s) for s in segments]))
    sim.expected = sim.nearest = expected
    controller = controller_factory("pid")(sim) if method == "pid" else Planner(sim, preset(method, **settings))
    floor = np.zeros(len(sim))

    def add_floor(_: int) -> None:  # after each step: its own variance, in both terms
        lataccel, jerk = step_weights(np.array([sim.t - 1]))
        floor[:] += (lataccel + jerk) * sim.step_variance()

    rollout(sim, controller, on_step=add_floor)
    return {**{k: float(np.mean(v)) for k, v in sim.costs().items()}, "floor": float(np.mean(floor))}


def main() -> None:
    args = planner_parser(__doc__, "pid").parse_args()
    model, segments, settings = resolve(args)
    for plant, expected in (("sampled", False), ("expected-value", True)):
        c = costs(model, segments, args.method, settings, expected)
        print(
            f"{args.method} on the {plant} plant, {len(segments)} segments: total {c['total_cost']:.2f} "
            f"(lataccel {c['lataccel_cost']:.3f}, jerk {c['jerk_cost']:.2f})"
            + ("" if expected else f"; noise floor {c['floor']:.2f} ({c['floor'] / c['total_cost']:.3f} of it)"),
            flush=True,
        )


if __name__ == "__main__":
    main()
