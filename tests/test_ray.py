"""Ray scale-out on a local cluster started here: sharded evaluation and the collector give the local run's numbers,
a killed actor costs only its batch, and a killed driver's evaluation resumes."""

import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch as th
from agc_zoo.main import app
from stable_baselines3.common.callbacks import BaseCallback
from typer.testing import CliRunner

from sb3_agc.actors import RETRIES, map_actors, start_actors, stop_actors
from sb3_agc.algos import AlphaGoControl
from sb3_agc.envs import TinyPhysicsVecEnv
from sb3_agc.errors import AGCError

runner = CliRunner()
CLI = [sys.executable, "-c", "from agc_zoo.main import main; main()"]
SEARCH = {"n_workers": 2, "episode_steps": 2, "batch_size": 8, "n_epochs": 1, "mcts_simulations": 3, "mcts_depth": 2}
SEARCH |= {"search_kwargs": {"samples": 2, "horizon": 2}, "prior_handover": 1}  # the policy guides the second search

# A challenge controller whose first run kills its process part-way through a batch; every batch it starts is logged.
CRASHING = """
import os
from pathlib import Path

from . import BaseController

HERE = Path(__file__).parent


class Controller(BaseController):
    def __init__(self):
        self.calls = 0
        with open(HERE / "starts.log", "a") as f:
            f.write("start\\n")

    def update(self, target_lataccel, current_lataccel, state, future_plan):
        self.calls += 1
        if self.calls == 150 and not (HERE / "crashed").exists():
            (HERE / "crashed").touch()
            os._exit(1)
        return 0.3 * (target_lataccel - current_lataccel)
"""


@pytest.fixture(scope="module")
def cluster():
    ray = pytest.importorskip("ray", reason='the ray extra is not installed (pip install "sb3-agc[ray]")')
    ray.init(num_cpus=2, include_dashboard=False, log_to_driver=False, object_store_memory=100 * 2**20)
    yield ray.get_runtime_context().gcs_address
    ray.shutdown()


def evaluation(*args: str) -> dict:
    result = runner.invoke(app, ["eval", *args], catch_exceptions=False)
    assert result.exit_code == 0, result.output
    return result


def lines(path) -> list[dict]:
    return [json.loads(line) for line in path.read_text().splitlines()]


def test_sharded_evaluation_gives_the_local_files(cluster, tmp_path):
    for name, extra in (("local", []), ("ray", ["--ray", "--ray-actors", "2"])):
        evaluation(
            "pid",
            "--num-segs",
            "3",
            "--json",
            str(tmp_path / f"{name}.json"),
            "--jsonl",
            str(tmp_path / f"{name}.jsonl"),
            *extra,
        )
    local, ray = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("local", "ray"))
    assert ray["segments"] == local["segments"] and ray["mean"] == local["mean"]  # bit for bit: floats compared exactly
    assert ray["stats"]["model_rows"] == local["stats"]["model_rows"] and ray["data"] == local["data"]
    local_lines, ray_lines = lines(tmp_path / "local.jsonl"), lines(tmp_path / "ray.jsonl")
    assert ray_lines[0] == local_lines[0]  # the same header: either run resumes the other's file
    assert sorted(ray_lines[1:], key=lambda r: r["name"]) == local_lines[1:]


def test_a_killed_actor_costs_only_its_batch(cluster, tmp_path):
    controller = tmp_path / "crashing.py"
    controller.write_text(CRASHING)
    log = tmp_path / "ray.jsonl"
    evaluation(
        str(controller),
        "--num-segs",
        "4",
        "--ray",
        "--ray-actors",
        "2",
        "--jsonl",
        str(log),
        "--json",
        str(tmp_path / "ray.json"),
    )
    assert (tmp_path / "crashed").exists(), "an actor should have died mid-batch"
    assert len((tmp_path / "starts.log").read_text().split()) == 4 + 2  # the two shards, then the killed one again
    evaluation(str(controller), "--num-segs", "4", "--json", str(tmp_path / "local.json"))
    ray, local = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("ray", "local"))
    assert ray["segments"] == local["segments"]
    assert sorted(r["name"] for r in lines(log)[1:]) == [r["name"] for r in local["segments"]]  # each one once


def test_a_killed_driver_resumes(cluster, tmp_path):
    evaluation("pid", "--num-segs", "5", "--json", str(tmp_path / "full.json"))
    log = tmp_path / "part.jsonl"
    args = ["eval", "pid", "--num-segs", "5", "--batch-size", "1", "--ray", "--ray-actors", "1", "--jsonl", str(log)]
    driver = subprocess.Popen([*CLI, *args], env={**os.environ, "RAY_ADDRESS": cluster}, stderr=subprocess.DEVNULL)
    deadline = time.monotonic() + 120
    while not (log.is_file() and len(log.read_text().splitlines()) >= 2) and time.monotonic() < deadline:
        time.sleep(0.02)
    driver.send_signal(signal.SIGKILL)
    driver.wait()
    kept = len(lines(log)) - 1
    assert 1 <= kept < 5, "the kill should land mid-evaluation"
    evaluation(*args[1:], "--resume", "--json", str(tmp_path / "resumed.json"))
    resumed, full = (json.loads((tmp_path / f"{name}.json").read_text()) for name in ("resumed", "full"))
    assert resumed["segments"] == full["segments"] and resumed["stats"]["resumed_segments"] == kept
    assert sorted(r["name"] for r in lines(log)[1:]) == [r["name"] for r in full["segments"]]


class KillAnActor(BaseCallback):
    """Kills the first search actor before the second iteration's search, as a lost node would (Ray restarts it), and
    asks each actor after that search whether Ray restarted it."""

    def _on_rollout_start(self) -> None:
        if self.model.iterations == 1:
            self.collector = self.model._ray
            self.collector.ray.kill(self.collector.actors[0], no_restart=False)

    def _on_rollout_end(self) -> None:
        if self.model.iterations == 1:
            ray = self.collector.ray
            asked = [
                a.__ray_call__.remote(lambda _: ray.get_runtime_context().was_current_actor_reconstructed)
                for a in self.collector.actors
            ]
            self.restarted = ray.get(asked)

    def _on_step(self) -> bool:
        return True


def weights(callback=None, **kwargs) -> tuple[np.ndarray, AlphaGoControl]:
    model = AlphaGoControl("ResidualPolicy", TinyPhysicsVecEnv(1, seed=0), seed=0, **{**SEARCH, **kwargs})
    model.learn(8, callback=callback)  # two iterations of search and distillation
    assert model.num_timesteps == 8 and model.model_rows > 0
    return th.cat([p.detach().flatten() for p in model.policy.parameters()]).numpy(), model


def test_the_collector_on_ray_learns_the_same_weights(cluster):
    local, local_model = weights()
    one, one_model = weights(ray_actors=1)
    assert np.array_equal(one, local) and one_model.model_rows == local_model.model_rows  # one actor: the local run's
    two, _ = weights(ray_actors=2, n_workers=1)
    kill = KillAnActor()
    again, _ = weights(kill, ray_actors=2, n_workers=1)  # an actor lost: its part is searched again
    assert kill.restarted == [True, False]  # the killed actor was restarted, the other kept
    assert np.array_equal(two, again)  # same seed, same actor count: same weights


def test_a_task_that_keeps_killing_its_actor_is_an_error(cluster, tmp_path):
    class Flaky:
        """An actor whose task dies, raises or answers, as asked (defined here, so Ray ships it by value)."""

        def __init__(self, log: str):
            with open(log, "a") as f:
                f.write("start\n")

        def run(self, how: str) -> str:
            if how == "die":
                os._exit(1)
            if how == "raise":
                raise KeyError("the task's own")
            return how

    log = tmp_path / "starts.log"
    actors = start_actors(Flaky, (str(log),), 1)
    try:
        with pytest.raises(KeyError, match="the task's own") as raised:
            list(map_actors(actors, "run", [("raise",)]))
        assert type(raised.value) is KeyError  # the task's exception as it raised it, not Ray's wrapper
        with pytest.raises(AGCError, match=f"{RETRIES + 1} times"):
            list(map_actors(actors, "run", [("die",)]))
        assert list(map_actors(actors, "run", [("a",), ("b",)])) == ["a", "b"]  # the actor lives on for other tasks
        assert len(log.read_text().split()) == 1 + RETRIES + 1  # the first start, then a restart after each death
    finally:
        stop_actors(actors)


def test_without_ray_a_one_line_error(monkeypatch, tmp_path):
    monkeypatch.setitem(sys.modules, "ray", None)  # as if the extra were not installed
    result = runner.invoke(app, ["eval", "pid", "--num-segs", "1", "--ray"])
    assert result.exit_code != 0 and 'pip install "sb3-agc[ray]"' in str(result.exception)
    model = AlphaGoControl("MlpPolicy", TinyPhysicsVecEnv(1, seed=0), seed=0, ray_actors=1, **SEARCH)
    with pytest.raises(AGCError, match="sb3-agc\\[ray\\]"):
        model.learn(4)
