"""rl-zoo3's own train and enjoy scripts on TinyPhysics-v0 with the search learners, through ``agc-rl-zoo3``."""

import importlib.util
import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml
from agc_zoo.rl_zoo import with_config
from conftest import DATA_DIR

from sb3_agc.zoo.training import CONFIGS

AGC_RL_ZOO3 = shutil.which("agc-rl-zoo3", path=os.path.dirname(sys.executable))
needs_zoo = pytest.mark.skipif(
    importlib.util.find_spec("rl_zoo3") is None, reason="rl_zoo3 is not installed (pip install -e '.[zoo]')"
)
TINY = ["-params", "n_workers:2", "episode_steps:4", "batch_size:8", "mcts_simulations:2"]


def zoo(*args: str, cwd: Path) -> subprocess.CompletedProcess:
    result = subprocess.run([AGC_RL_ZOO3, *args], cwd=cwd, capture_output=True, text=True, timeout=300)
    assert result.returncode == 0, result.stdout[-2000:] + result.stderr[-4000:]
    return result


def test_a_tinyphysics_train_without_a_config_gets_the_shipped_one(tmp_path):
    argv = ["train", "--algo", "agc", "--env", "TinyPhysics-v0", "-n", "8"]
    given = with_config(argv, tmp_path)
    assert given[: len(argv)] == argv and given[len(argv)] == "--conf-file"
    config = yaml.safe_load(Path(given[-1]).read_text())["TinyPhysics-v0"]
    shipped = yaml.safe_load((CONFIGS / "AlphaGoControl.yml").read_text())
    # the shipped AlphaGoControl config, less eval_freq: rl-zoo3 would pass it to the algorithm (its --eval-freq says it)
    assert config == {k: v for k, v in shipped["TinyPhysics-v0"].items() if k != "eval_freq"}
    assert "eval_freq" not in config
    for other in (
        ["train", "--algo", "agc", "--env", "TinyPhysics-v0", "-conf", "mine.yml"],
        ["train", "--algo", "agc", "--env", "CartPole-v1"],
        ["train", "--algo", "dqn", "--env", "TinyPhysics-v0"],
        ["enjoy", "--algo", "agc", "--env", "TinyPhysics-v0"],
    ):
        assert with_config(other, tmp_path) == other


@needs_zoo
def test_rl_zoo3_trains_and_enjoys_the_search_learners(tmp_path):
    assert AGC_RL_ZOO3 is not None, "rl_zoo3 is installed but agc-rl-zoo3 is not: reinstall the project"
    env = ["--env", "TinyPhysics-v0", "-f", "logs", "--seed", "0", "-n", "8"]
    zoo("train", "--algo", "agc", *env, *TINY, cwd=tmp_path)
    run = tmp_path / "logs" / "agc" / "TinyPhysics-v0_1"
    assert (run / "TinyPhysics-v0.zip").is_file() and (run / "0.monitor.csv").is_file()
    config = yaml.load((run / "TinyPhysics-v0" / "config.yml").read_text(), Loader=yaml.UnsafeLoader)  # as rl-zoo3 does
    assert config["policy"] == "ResidualPolicy" and config["n_workers"] == 2  # the shipped config, then -params

    enjoyed = zoo("enjoy", "--algo", "agc", "--env", "TinyPhysics-v0", "-f", "logs", "--no-render", "-n", "400", cwd=tmp_path)
    assert "Loading logs/agc/TinyPhysics-v0_1/TinyPhysics-v0.zip" in enjoyed.stdout
    assert "Mean episode length: 400.00" in enjoyed.stdout  # one whole episode of the challenge

    zoo("train", "--algo", "a0c", *env, "--eval-freq", "4", "--eval-episodes", "1", *TINY, cwd=tmp_path)
    evaluations = np.load(tmp_path / "logs" / "a0c" / "TinyPhysics-v0_1" / "evaluations.npz")
    assert evaluations["timesteps"].tolist() == [8] and evaluations["results"].shape == (1, 1)


@needs_zoo
def test_rl_zoo3_optimize_tunes_on_the_training_segments(tmp_path):
    data = f"data:'{DATA_DIR}'"
    budget = ["-n", "800", "--n-trials", "1", "--n-jobs", "1", "--n-evaluations", "1", "--eval-episodes", "1"]
    search = ["--sampler", "random", "--pruner", "none", "--seed", "0", "--env-kwargs", data, "--eval-env-kwargs", data]
    search += ["-params", "n_envs:1"]  # rl-zoo3 steps gym envs one by one
    zoo("train", "--algo", "ppo", "--env", "TinyPhysics-v0", "-f", "logs", "-optimize", *budget, *search, cwd=tmp_path)
    (report,) = (tmp_path / "logs" / "ppo").glob("report_TinyPhysics-v0_*.csv")
    assert "value" in report.read_text().splitlines()[0]  # one finished trial, scored on the training segments
