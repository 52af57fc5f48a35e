"""The batched, exact TinyPhysics simulator."""

from sb3_agc.sim.batch import BatchSim, FuturePlan, State
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate, rollout
from sb3_agc.sim.segments import Segment, SegmentBatch, list_segments, read_segment

__all__ = [
    "BatchSim",
    "FuturePlan",
    "PhysicsModel",
    "Segment",
    "SegmentBatch",
    "State",
    "evaluate",
    "list_segments",
    "read_segment",
    "rollout",
]
