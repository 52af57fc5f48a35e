"""Long runs that survive faults: checkpoints that a SIGKILL cannot break and that resume exactly, SIGTERM saved as
Ctrl-C, and two evaluations that never write one file at once."""

import json
import random
import re
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest
import yaml
from agc_zoo.main import app
from test_zoo_cli import TINY
from typer.testing import CliRunner

from sb3_agc.errors import AGCError
from sb3_agc.zoo import get_algo

runner = CliRunner()
CLI = [sys.executable, "-c", "from agc_zoo.main import main; main()"]
# Steps of each run, and between checkpoints: a few PPO rollouts (2 envs x 8 steps), AlphaGoControl iterations
# (2 workers x 4 steps), or SAC updates on a normalised env whose replay buffer the checkpoint carries.
BUDGET = {"AlphaGoControl": (40, 8), "PPO": (64, 16), "SAC": (64, 16)}
PARAMS = {**TINY, "SAC": ["n_envs:2", "batch_size:8", "learning_starts:8", "buffer_size:256", "eval_freq:1000"]}
CHECKPOINT = re.compile(r"rl_model_(\d+)_steps\.zip")


def train_args(algo: str, folder: Path, steps: int, *extra: str) -> list[str]:
    small = ["--eval-segs", "2", "--synthetic", "2", "-f", str(folder)]
    return ["train", algo, "-n", str(steps), *small, *extra, "-params", *PARAMS[algo]]


def run_folder(folder: Path, algo: str) -> Path:
    return folder / algo.lower() / "TinyPhysics-v0_1"


def checkpoints(folder: Path) -> dict[int, Path]:
    return {int(m[1]): p for p in folder.glob("rl_model_*_steps.zip") if (m := CHECKPOINT.fullmatch(p.name))}


def weights(algo: str, path: Path) -> dict[str, np.ndarray]:
    return {k: v.numpy() for k, v in get_algo(algo).load(path, device="cpu").get_parameters()["policy"].items()}


def args_record(folder: Path) -> dict:
    return yaml.safe_load((folder / "TinyPhysics-v0" / "args.yml").read_text())


def wait_for(condition, timeout: float = 120) -> None:
    deadline = time.monotonic() + timeout
    while not condition() and time.monotonic() < deadline:
        time.sleep(0.01)
    assert condition(), f"not met within {timeout} s"


@pytest.mark.parametrize("algo", list(BUDGET))
def test_a_run_killed_at_a_random_moment_resumes_from_its_last_checkpoint_with_the_same_weights(algo, tmp_path):
    steps, freq = BUDGET[algo]
    full = runner.invoke(app, train_args(algo, tmp_path / "full", steps, "--save-freq", str(freq)), catch_exceptions=False)
    assert full.exit_code == 0, full.output
    uninterrupted = run_folder(tmp_path / "full", algo)
    assert sorted(checkpoints(uninterrupted)) == list(range(freq, steps, freq))

    killed = run_folder(tmp_path / "killed", algo)
    args = train_args(algo, tmp_path / "killed", steps, "--save-freq", str(freq))
    process = subprocess.Popen([*CLI, *args], stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    moment = random.Random(algo)  # a moment of its own for each algorithm, the same on every run
    kill_after = moment.randrange(freq, steps - freq, freq)  # some checkpoint but the last, then a moment more:
    wait_for(lambda: kill_after in checkpoints(killed) if killed.is_dir() else False)  # mid-save, -rollout or -update
    time.sleep(moment.uniform(0, 0.05))
    process.send_signal(signal.SIGKILL)
    assert process.wait() == -signal.SIGKILL
    assert not (killed / "TinyPhysics-v0.zip").exists(), "the kill should land before the run ends"

    at, last = max(checkpoints(killed).items())
    resume = train_args(algo, tmp_path / "resumed", steps - at, "-i", str(last))
    result = runner.invoke(app, resume, catch_exceptions=False)
    assert result.exit_code == 0, result.output
    resumed = run_folder(tmp_path / "resumed", algo)
    expected, got = weights(algo, uninterrupted / "TinyPhysics-v0.zip"), weights(algo, resumed / "TinyPhysics-v0.zip")
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=f"{name} after resuming at step {at}")
    before, after = args_record(uninterrupted), args_record(resumed)
    assert after["total_timesteps"] == before["total_timesteps"] == steps
    assert after["model_rows"] == before["model_rows"]  # the budget counts on, the replayed episode once


def test_a_checkpoint_resumes_only_with_the_normalisation_it_was_trained_with(tmp_path):
    first = runner.invoke(app, [*train_args("PPO", tmp_path / "raw", 32, "--save-freq", "16"), "normalize:False"])
    assert first.exit_code == 0, first.output
    _, last = max(checkpoints(run_folder(tmp_path / "raw", "PPO")).items())
    resumed = runner.invoke(app, train_args("PPO", tmp_path / "resumed", 16, "-i", str(last)))  # the config normalises
    assert resumed.exit_code != 0
    assert "trained without normalize" in resumed.output + str(resumed.exception)
    assert not (run_folder(tmp_path / "resumed", "PPO") / "TinyPhysics-v0.zip").exists()


def test_a_run_that_normalises_only_its_rewards_checkpoints_resumes_and_continues(tmp_path):
    rewards_only = "normalize:dict(norm_obs=False, norm_reward=True)"  # configs/PPO-residual.yml's setting
    full = runner.invoke(app, [*train_args("PPO", tmp_path / "full", 32, "--save-freq", "16"), rewards_only])
    assert full.exit_code == 0, full.output
    uninterrupted = run_folder(tmp_path / "full", "PPO")
    [(at, checkpoint)] = checkpoints(uninterrupted).items()
    resumed = runner.invoke(app, [*train_args("PPO", tmp_path / "resumed", 32 - at, "-i", str(checkpoint)), rewards_only])
    assert resumed.exit_code == 0, resumed.output
    expected = weights("PPO", uninterrupted / "TinyPhysics-v0.zip")
    got = weights("PPO", run_folder(tmp_path / "resumed", "PPO") / "TinyPhysics-v0.zip")
    for name in expected:
        np.testing.assert_array_equal(got[name], expected[name], err_msg=name)
    final = str(uninterrupted / "TinyPhysics-v0.zip")
    continued = runner.invoke(app, [*train_args("PPO", tmp_path / "continued", 16, "-i", final), rewards_only])
    assert continued.exit_code == 0, continued.output
    both = runner.invoke(app, [*train_args("PPO", tmp_path / "both", 16, "-i", str(checkpoint))])  # the config: both
    assert both.exit_code != 0
    assert "trained without norm_obs" in both.output + str(both.exception)


def test_sigterm_saves_and_exits_as_ctrl_c_does(tmp_path):
    folder = run_folder(tmp_path, "PPO")
    process = subprocess.Popen([*CLI, *train_args("PPO", tmp_path, 100_000, "--save-freq", "16")], stderr=subprocess.PIPE)
    wait_for(lambda: checkpoints(folder) if folder.is_dir() else False)
    process.send_signal(signal.SIGTERM)
    _, stderr = process.communicate(timeout=300)
    assert process.returncode == 130, stderr
    assert b"interrupted: saved" in stderr and b"Traceback" not in stderr
    record = args_record(folder)
    assert 16 <= record["interrupted_at"] == record["total_timesteps"] < 100_000
    assert get_algo("PPO").load(folder / "TinyPhysics-v0.zip").num_timesteps == record["interrupted_at"]  # saved at the signal


def test_an_older_checkpoint_without_its_replay_buffer_is_refused(tmp_path):
    result = runner.invoke(app, train_args("AlphaGoControl", tmp_path, 24, "--save-freq", "8"), catch_exceptions=False)
    assert result.exit_code == 0, result.output
    folder = run_folder(tmp_path, "AlphaGoControl")
    assert sorted(checkpoints(folder)) == [8, 16]
    assert [p.name for p in folder.glob("*.pkl")] == ["rl_model_replay_buffer_16_steps.pkl"]  # the newest's only
    again = runner.invoke(app, train_args("AlphaGoControl", tmp_path / "again", 8, "-i", str(checkpoints(folder)[8])))
    assert isinstance(again.exception, AGCError) and "replay buffer rl_model_replay_buffer_8_steps.pkl is gone" in str(
        again.exception
    )


def test_two_evaluations_never_write_one_file_at_once(tmp_path):
    out, log = tmp_path / "out.json", tmp_path / "out.jsonl"
    first = subprocess.Popen([*CLI, "eval", "pid", "--batch-size", "1", "--json", str(out), "--jsonl", str(log)])
    wait_for(lambda: log.is_file() and len(log.read_text().splitlines()) >= 2)
    during = log.read_text()
    for args in (["--json", str(out)], ["--jsonl", str(log), "--resume"]):
        second = runner.invoke(app, ["eval", "pid", "--num-segs", "1", *args])
        assert isinstance(second.exception, AGCError), second.output
        assert "another process is writing it" in str(second.exception)
    assert first.wait(timeout=300) == 0
    assert log.read_text().startswith(during)  # the refused run wrote nothing
    names = [json.loads(line)["name"] for line in log.read_text().splitlines()[1:]]
    assert len(names) == len(set(names)) == len(json.loads(out.read_text())["segments"])
    assert sorted(p.name for p in tmp_path.iterdir()) == ["out.json", "out.jsonl"]  # the locks went with their holder


def test_a_continued_run_carries_the_curve_beside_its_checkpoint_on(tmp_path):
    full = runner.invoke(app, train_args("PPO", tmp_path / "full", 48, "--save-freq", "16"))  # evaluates every 16 steps
    assert full.exit_code == 0, full.output
    uninterrupted = run_folder(tmp_path / "full", "PPO")
    checkpoint = str(checkpoints(uninterrupted)[32])
    resumed = runner.invoke(app, train_args("PPO", tmp_path / "resumed", 16, "-i", checkpoint))
    assert resumed.exit_code == 0, resumed.output
    assert "its curve's 2 evaluations carried" in " ".join(resumed.output.split())  # rich wraps it after the folder
    folder = run_folder(tmp_path / "resumed", "PPO")
    # The carried evaluations are the first run's; the new one draws its own eval episodes, but its rows count on.
    for name, key, carried in (("evaluations.npz", "results", 2), ("model_rows.npz", "model_rows", 3)):
        with np.load(uninterrupted / name) as before, np.load(folder / name) as after:
            np.testing.assert_array_equal(after["timesteps"], [16, 32, 48], err_msg=name)
            np.testing.assert_allclose(after[key][:carried], before[key][:carried], rtol=1e-6, err_msg=name)

    (uninterrupted / "evaluations.npz").write_bytes(b"not an npz")  # a damaged curve is named, not trained over
    damaged = runner.invoke(app, train_args("PPO", tmp_path / "damaged", 16, "-i", checkpoint))
    assert damaged.exit_code != 0 and "evaluations.npz: cannot carry its curve on" in str(damaged.exception)
    assert not run_folder(tmp_path / "damaged", "PPO").exists()
