"""Short Optuna searches over a baseline's hyperparameters, on training segments only (rl-zoo3's ``optimize``).

Each trial trains the config with the trial's values, on the training segments less the held-back ones, until it has
spent a budget of model rows; it then scores the policy alone on the held-back training segments, each once (the cost
``agc-zoo eval`` gives), and the study minimises that mean total cost. No evaluation-set segment is read. The study
lives in an SQLite file, so a killed search resumes where it stopped.
"""

import csv
import math
import shutil
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import optuna
import yaml

from sb3_agc.envs import ENV_ID, EPISODE_STEPS
from sb3_agc.errors import AGCError
from sb3_agc.files import atomic_write
from sb3_agc.sim.constants import CONTEXT_LENGTH, CONTROL_START_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.zoo.evaluation import policy_results
from sb3_agc.zoo.registry import canonical
from sb3_agc.zoo.results import machine
from sb3_agc.zoo.training import Run

GAMMAS = [0.9, 0.95, 0.98, 0.99]
# model rows per training env step: an episode's steps plus the warm-up its reset simulates (480 rows per 400 steps)
ROWS_PER_STEP = (EPISODE_STEPS + CONTROL_START_IDX - CONTEXT_LENGTH) / EPISODE_STEPS


def shared_space(trial: optuna.Trial) -> dict[str, Any]:
    """What every baseline's search samples: the optimiser's step and the returns' horizon."""
    return {
        "learning_rate": trial.suggest_float("learning_rate", 1e-5, 1e-3, log=True),
        "gamma": trial.suggest_categorical("gamma", GAMMAS),
    }


def ppo_space(trial: optuna.Trial) -> dict[str, Any]:
    """PPO's searched values: the shared ones and the update's size."""
    return {
        **shared_space(trial),
        "gae_lambda": trial.suggest_categorical("gae_lambda", [0.8, 0.9, 0.95]),
        "n_epochs": trial.suggest_categorical("n_epochs", [5, 10, 20]),
        "clip_range": trial.suggest_categorical("clip_range", [0.1, 0.2, 0.3]),
    }


def off_policy_space(trial: optuna.Trial) -> dict[str, Any]:
    """SAC's and TD3's searched values: the shared ones, the batch and the target networks' lag."""
    return {
        **shared_space(trial),
        "batch_size": trial.suggest_categorical("batch_size", [128, 256, 512]),
        "tau": trial.suggest_categorical("tau", [0.001, 0.005, 0.02]),
    }


SPACES: dict[str, Callable[[optuna.Trial], dict[str, Any]]] = {
    "PPO": ppo_space,
    "SAC": off_policy_space,
    "TD3": off_policy_space,
}


@dataclass
class Tuning:
    """One study: what is tuned, on which segments, within which budget.

    :param algo: PPO, SAC or TD3
    :param hyperparams: the config entry (with the command's overrides) that the trials' values replace
    :param folder: the study's folder (``study.db``, the trials' runs, ``trials.csv``, ``best.yml``)
    :param train_segments: what every trial trains on
    :param tune_segments: held-back training segments that score the trials
    :param model_path: the simulator's ONNX file (each trial counts its rows on its own instance)
    :param max_model_rows: each trial's training budget in model rows
    :param seed: the seed of every trial's training and of the sampler
    """

    algo: str
    hyperparams: dict[str, Any]
    folder: Path
    train_segments: list
    tune_segments: list
    model_path: Path
    max_model_rows: int
    seed: int = 0

    def __post_init__(self) -> None:
        self.algo = canonical(self.algo)
        if self.algo not in SPACES:
            raise AGCError(f"agc-zoo tune searches {', '.join(SPACES)}, not {self.algo}")
        held = int(self.hyperparams.get("actor_warmup") or 0) * ROWS_PER_STEP  # rows before the actor may move
        if self.max_model_rows <= held:  # every trial would score the held actor, the PID, whatever its values
            raise AGCError(
                f"--max-model-rows {self.max_model_rows} ends every trial before its actor is freed (actor_warmup "
                f"{self.hyperparams['actor_warmup']} env steps, about {held:,.0f} rows): give the trials more rows"
            )

    def study(self) -> optuna.Study:
        """The study in ``folder/study.db``: created, or loaded to go on. The sampler's seed counts the trials the
        study holds, so a resumed search samples on from them rather than repeating its first draws."""
        self.folder.mkdir(parents=True, exist_ok=True)
        storage = f"sqlite:///{(self.folder / 'study.db').resolve()}"
        name = f"{self.algo}-TinyPhysics-v0"
        study = optuna.create_study(study_name=name, storage=storage, direction="minimize", load_if_exists=True)
        study.sampler = optuna.samplers.TPESampler(seed=self.seed + len(study.trials))
        return study

    def trial_folder(self, number: int) -> Path:
        """``folder/<algo>/TinyPhysics-v0_<number>``: rl-zoo3's layout, which names the trained model's algorithm."""
        return self.folder / self.algo.lower() / f"{ENV_ID}_{number}"

    def objective(self, trial: optuna.Trial) -> float:
        """Train with the trial's values within the budget; the policy's mean total cost on the tuning segments."""
        values = SPACES[self.algo](trial)
        folder = self.trial_folder(trial.number)
        shutil.rmtree(folder, ignore_errors=True)  # a trial that a kill interrupted is run again from its start
        physics = PhysicsModel(self.model_path)
        hyperparams = {**self.hyperparams, **values, "n_timesteps": 10**9}  # the row budget ends the training
        segments = (self.train_segments, self.tune_segments)
        run = Run(self.algo, hyperparams, folder, self.seed, *segments, physics, max_model_rows=self.max_model_rows)
        learner = run.build()
        start = time.perf_counter()
        learner.learn(run.n_timesteps, callback=run.callbacks)
        run.save(stopped_at_budget=run.stopped_at_budget)
        results = policy_results(learner, PhysicsModel(self.model_path), self.tune_segments)
        cost = float(np.mean([r["total_cost"] for r in results]))
        trial.set_user_attr("wall_s", time.perf_counter() - start)
        trial.set_user_attr("model_rows", run.budget()["model_rows"])
        return cost if math.isfinite(cost) else float("inf")

    def optimize(self, n_trials: int, on_trial: Callable[[optuna.Study, optuna.trial.FrozenTrial], None] | None = None):
        """Run trials until the study holds ``n_trials`` finished ones (a resumed study counts its earlier trials)."""
        study = self.study()
        finished = [t for t in study.trials if t.state in (optuna.trial.TrialState.COMPLETE, optuna.trial.TrialState.FAIL)]
        todo = max(0, n_trials - len(finished))
        callbacks = [on_trial] if on_trial is not None else []
        study.optimize(self.objective, n_trials=todo, catch=(AGCError, ValueError), callbacks=callbacks)
        return study


def write_results(study: optuna.Study, tuning: Tuning, command: str) -> tuple[Path, Path | None]:
    """``trials.csv`` (one row per trial: its values, cost, budget and wall time) and, once a trial has finished,
    ``best.yml``: the config entry with the best trial's values, headed by the search that found them.

    :param command: the command line that ran the study, recorded in ``best.yml``
    """
    trials = [t for t in study.trials if t.state != optuna.trial.TrialState.RUNNING]
    names = sorted({k for t in trials for k in t.params})
    table = tuning.folder / "trials.csv"

    def write_table(tmp: str) -> None:
        with open(tmp, "w", newline="") as f:
            rows = [
                [
                    t.number,
                    t.state.name,
                    t.value,
                    *(t.params.get(k) for k in names),
                    t.user_attrs.get("model_rows"),
                    t.user_attrs.get("wall_s"),
                ]
                for t in trials
            ]
            csv.writer(f).writerows([["trial", "state", "total_cost", *names, "model_rows", "wall_s"], *rows])

    atomic_write(table, write_table)
    done = [t for t in trials if t.state == optuna.trial.TrialState.COMPLETE]
    if not done:
        return table, None
    best = min(done, key=lambda t: t.value)
    entry = {**tuning.hyperparams, **best.params}
    trained, scored = len(tuning.train_segments), len(tuning.tune_segments)
    header = [
        f"# Tuned by: {command}",
        f"# {len(done)} finished trials (TPE, seed {tuning.seed}), each trained within {tuning.max_model_rows:,} model rows",
        f"# on {trained} training segments and scored on {scored} held-back training segments; best: trial {best.number},",
        f"# total cost {best.value:.2f} there. Machine: {machine()}.",
    ]
    text = "\n".join(header) + "\n" + yaml.safe_dump({ENV_ID: entry}, sort_keys=False)
    path = tuning.folder / "best.yml"
    atomic_write(path, lambda tmp: Path(tmp).write_text(text))
    return table, path
