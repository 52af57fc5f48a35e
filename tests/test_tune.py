"""agc-zoo tune: a short Optuna study on training segments only, resumable, whose best values form a config."""

import csv
import shutil
import sys

import numpy as np
import pytest
import yaml
from agc_zoo.main import app
from conftest import DATA_DIR
from typer.testing import CliRunner

from sb3_agc.errors import AGCError
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import read_segment
from sb3_agc.zoo.evaluation import make_factory
from sb3_agc.zoo.results import machine

runner = CliRunner()
TINY = ["n_envs:2", "n_steps:8", "batch_size:16", "eval_freq:10000", "policy_kwargs:dict(net_arch=[16])"]


@pytest.fixture(scope="module")
def train_dir(tmp_path_factory):
    folder = tmp_path_factory.mktemp("train")
    for f in sorted(DATA_DIR.glob("*.csv"))[:5]:
        shutil.copy(f, folder / f.name)
    return folder


def tune(out, train_dir, trials: int):
    args = ["tune", "PPO", "--data", str(train_dir), "--tune-segs", "2", "--n-trials", str(trials)]
    args += ["--max-model-rows", "1000", "--out", str(out), "-params", *TINY]
    return runner.invoke(app, args, catch_exceptions=False)


def read_trials(out) -> list[dict]:
    with open(out / "trials.csv") as f:
        return list(csv.DictReader(f))


def test_a_study_scores_its_trials_on_held_back_training_segments_and_resumes(tmp_path, train_dir, model):
    out = tmp_path / "study"
    result = tune(out, train_dir, 1)
    assert result.exit_code == 0, result.output
    result = tune(out, train_dir, 2)  # resumed: one more trial, not two
    assert result.exit_code == 0, result.output
    trials = read_trials(out)
    assert [t["trial"] for t in trials] == ["0", "1"] and all(t["state"] == "COMPLETE" for t in trials)
    held_back = [read_segment(f) for f in sorted(train_dir.glob("*.csv"))[:2]]
    for t in trials:
        assert 1000 <= int(t["model_rows"]) <= 1000 + 2 * 80 + 2  # the budget, to one step (and its episodes' warm-up)
        saved = out / "ppo" / f"TinyPhysics-v0_{t['trial']}" / "TinyPhysics-v0.zip"
        costs = [r["total_cost"] for r in evaluate(model, held_back, make_factory(str(saved)))]
        assert float(t["total_cost"]) == pytest.approx(np.mean(costs), rel=1e-9)  # scored as agc-zoo eval scores
    assert trials[0]["learning_rate"] != trials[1]["learning_rate"]  # the resumed sampler did not repeat the first draw

    text = (out / "best.yml").read_text()
    entry = yaml.safe_load(text)["TinyPhysics-v0"]
    best = min(trials, key=lambda t: float(t["total_cost"]))
    assert entry["learning_rate"] == pytest.approx(float(best["learning_rate"])) and entry["n_steps"] == 8
    assert text.startswith("# Tuned by: ") and f"best: trial {best['trial']}," in text
    assert f"Machine: {machine()}." in text  # the search's budget, with what it was spent on


@pytest.mark.parametrize(
    "args, message",
    [
        (["tune", "AlphaGoControl"], "agc-zoo tune searches PPO, SAC, TD3, not AlphaGoControl"),
        (["tune", "PPO", "--out", "{file}"], "is a file, not a folder to write into"),
        (["tune", "PPO", "-params", "n_envs:0"], "n_envs must be a finite count of at least 1"),
        (["tune", "SAC", "-c", "SAC-residual", "--max-model-rows", "240000"], "ends every trial before its actor is freed"),
    ],
)
def test_bad_tune_arguments_give_one_line_errors(tmp_path, train_dir, args, message):
    (tmp_path / "f").write_text("")
    args = [a.format(file=tmp_path / "f") for a in args] + ["--data", str(train_dir), "--tune-segs", "2"]
    result = runner.invoke(app, args)
    assert isinstance(result.exception, AGCError), result.output
    assert message in str(result.exception) and "\n" not in str(result.exception)


def test_without_optuna_tune_says_which_extra_to_install(monkeypatch, train_dir):
    monkeypatch.setitem(sys.modules, "optuna", None)  # as in an install without the zoo extra
    monkeypatch.delitem(sys.modules, "sb3_agc.zoo.tuning", raising=False)
    result = runner.invoke(app, ["tune", "PPO", "--data", str(train_dir)])
    assert isinstance(result.exception, AGCError) and "pip install 'sb3-agc[zoo]'" in str(result.exception)
