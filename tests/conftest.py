"""Shared fixtures: the assets come from AGC_MODEL / AGC_DATA (``.ci/run`` points them at ../shared)."""

import json
import os
from pathlib import Path

import pytest
import torch

ROOT = Path(__file__).resolve().parents[1]
SHARED = ROOT.parent / "shared"
os.environ.setdefault("AGC_MODEL", str(SHARED / "models" / "tinyphysics.onnx"))
os.environ.setdefault("AGC_DATA", str(SHARED / "data" / "segments"))
# One thread per test process (and the CLI processes the tests start): the tests' models and nets are small, and
# intra-op threads that wait on a busy core cost up to 60 times the work (pytest-xdist runs a process per core).
os.environ.setdefault("AGC_THREADS", "1")
os.environ.setdefault("OMP_NUM_THREADS", "1")
torch.set_num_threads(1)
MODEL_PATH = Path(os.environ["AGC_MODEL"])
DATA_DIR = Path(os.environ["AGC_DATA"])
REFERENCE = DATA_DIR.parent / "reference_costs.json"


@pytest.fixture(autouse=True)
def isolated_cache(tmp_path_factory, monkeypatch):
    """Each test gets an empty user cache, so nothing reads or writes ~/.cache."""
    monkeypatch.setenv("AGC_CACHE", str(tmp_path_factory.mktemp("cache")))


@pytest.fixture(scope="session")
def model():
    from sb3_agc.sim.model import PhysicsModel

    return PhysicsModel(MODEL_PATH)


@pytest.fixture(scope="session")
def segment_files() -> list[Path]:
    return sorted(DATA_DIR.glob("*.csv"))


@pytest.fixture(scope="session")
def reference() -> dict:
    return json.loads(REFERENCE.read_text())["costs"]


@pytest.fixture(scope="module")
def task(model, segment_files):
    """Three shared segments played by the PID to step 150, a state to search from (one per test module)."""
    from sb3_agc.envs.task import ControlTask
    from sb3_agc.sim.segments import read_segment

    task = ControlTask.start(model, [read_segment(f) for f in segment_files[:3]])
    while task.sim.t < 150:
        task.step(task.expert_action())
    return task
