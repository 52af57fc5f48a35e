"""The batched, exact TinyPhysics simulator, and its differentiable torch twin for planning (loaded on first use)."""

import importlib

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
    "TinyPhysicsTorch",
    "TorchPhysicsModel",
    "evaluate",
    "list_segments",
    "read_segment",
    "rollout",
]


def __getattr__(name: str):
    if name in ("TinyPhysicsTorch", "TorchPhysicsModel"):
        return getattr(importlib.import_module("sb3_agc.sim.twin"), name)
    raise AttributeError(f"module 'sb3_agc.sim' has no attribute {name!r}")
