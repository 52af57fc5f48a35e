"""Checkpoints that resume exactly: the model, its replay buffer and every random state, saved at a rollout's start.

A resumed run gets the weights an uninterrupted run of the same seed gets: what a model's ``.zip`` leaves out (the
random generators of torch, numpy, Python, the action space and the learner, the environment mid-episode and its
VecNormalize statistics with their running returns) travels
inside the checkpoint's ``.zip`` as one extra attribute, which :func:`restore` takes out again after loading.
"""

import copy
import random
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import CheckpointCallback
from stable_baselines3.common.vec_env import VecNormalize

from sb3_agc.errors import AGCError
from sb3_agc.files import atomic_write

STATE = "agc_resume"  # the model attribute that carries the resume state inside a checkpoint's .zip


def _env(model: BaseAlgorithm):
    """The model's TinyPhysicsVecEnv under its wrappers, or None for an env that cannot snapshot itself."""
    env = model.get_env()
    return env.unwrapped if env is not None and hasattr(env.unwrapped, "snapshot") else None


def running_statistics(vec: VecNormalize) -> dict[str, Any]:
    """A VecNormalize's running statistics, which a continued run goes on with (the observations' only where it
    normalises them: SB3 keeps none otherwise)."""
    return {"obs_rms": vec.obs_rms, "ret_rms": vec.ret_rms} if vec.norm_obs else {"ret_rms": vec.ret_rms}


def _statistics(vec: VecNormalize) -> dict[str, Any]:
    """What a VecNormalize learns as it runs: its running statistics and each env's discounted return so far."""
    return {**running_statistics(vec), "returns": vec.returns}


def save_checkpoint(model: BaseAlgorithm, path: Path, budget: dict[str, Any], replay_buffer: str | None = None) -> None:
    """Save ``model`` atomically to ``path`` with what resuming it exactly needs.

    :param budget: the run's steps, wall time and model rows so far
    :param replay_buffer: the name of the replay buffer's file beside ``path``, saved before
    """
    env = _env(model)
    generator = getattr(model, "rng", None)  # AlphaGoControl's own, which its .zip leaves out
    vec = model.get_vec_normalize_env()
    setattr(
        model,
        STATE,
        {
            "budget": budget,
            "replay_buffer": replay_buffer,
            "env": env.snapshot() if env is not None else None,
            "normalization": copy.deepcopy(_statistics(vec)) if vec is not None else None,
            "torch": th.get_rng_state(),
            "numpy": np.random.get_state(),
            "random": random.getstate(),
            "action_space": model.action_space.np_random.bit_generator.state,
            "generator": generator.bit_generator.state if generator is not None else None,
        },
    )
    try:
        atomic_write(path, model.save)
    finally:
        delattr(model, STATE)


def restore(model: BaseAlgorithm, path: Path) -> dict[str, Any] | None:
    """Put back the state of the checkpoint ``path`` that ``model`` was just loaded from (with ``force_reset=False``).

    :return: the run's budget at the checkpoint, or None for a model saved without a resume state
    """
    state = model.__dict__.pop(STATE, None)
    if state is None:
        return None
    vec = model.get_vec_normalize_env()
    if "normalization" not in state and vec is not None:
        raise AGCError(f"{path}: saved before checkpoints kept their normalisation statistics; continue from a final model")
    if (state.get("normalization") is None) != (vec is None):
        trained = "with" if vec is None else "without"
        raise AGCError(f"{path}: it was trained {trained} normalize; resume it with the setting in its run's config.yml")
    if vec is not None and set(state["normalization"]) != set(_statistics(vec)):
        observations = "without" if vec.norm_obs else "with"
        raise AGCError(f"{path}: it was trained {observations} norm_obs; resume it with the setting in its run's config.yml")
    if state["replay_buffer"] is not None:
        buffer = Path(path).parent / state["replay_buffer"]
        if not buffer.is_file():
            raise AGCError(f"{path}: its replay buffer {buffer.name} is gone (only the newest checkpoint keeps one)")
        model.load_replay_buffer(buffer)
    if vec is not None:
        for name, value in state["normalization"].items():
            setattr(vec, name, value)
    env = _env(model)
    if state["env"] is not None and env is not None:
        env.restore(state["env"])
        observed = env.observe()
        if vec is not None and vec.norm_obs:  # the model's last observation went through the statistics just restored
            observed = vec.normalize_obs(observed)
        if model._last_obs is not None and not np.array_equal(observed, model._last_obs):
            raise AGCError(f"{path}: its episode does not replay on these segments and model; resume with the run's data")
    th.set_rng_state(state["torch"])
    np.random.set_state(state["numpy"])
    random.setstate(state["random"])
    model.action_space.np_random.bit_generator.state = state["action_space"]
    if state["generator"] is not None:
        model.rng.bit_generator.state = state["generator"]
    return state["budget"]


class Checkpoints(CheckpointCallback):
    """rl-zoo3's ``--save-freq``: every ``save_freq`` env steps, at the next rollout's start (the one point where a
    run resumes exactly: SB3's CheckpointCallback saves on the n-th step, mid-rollout), ``rl_model_<steps>_steps.zip``
    and, for a learner with a replay buffer, ``rl_model_replay_buffer_<steps>_steps.pkl`` first. Each file is written
    beside and renamed, so a kill at any moment leaves the newest complete ``.zip`` loadable with its buffer; the
    previous buffer is removed once the next checkpoint is complete (the ``.zip`` files stay).

    :param save_freq: env steps between checkpoints
    :param save_path: the run folder
    :param budget: the run's budget so far (steps, wall time, model rows), recorded in each checkpoint
    :param on_save: called with each checkpoint's path and budget (to rewrite the run's ``args.yml``)
    """

    def __init__(self, save_freq: int, save_path: Path, budget: Callable[[], dict], on_save: Callable[[Path, dict], None]):
        super().__init__(save_freq, str(save_path), save_replay_buffer=True)
        self.budget = budget
        self.on_save = on_save
        self.buffer: Path | None = None
        self.saved = 0

    def _on_training_start(self) -> None:
        self.saved = self.model.num_timesteps // self.save_freq  # a resumed run saves where the first run would have

    def _on_step(self) -> bool:
        return True

    def _on_rollout_start(self) -> None:
        self.num_timesteps = self.model.num_timesteps
        if self.num_timesteps // self.save_freq > self.saved:
            self.saved = self.num_timesteps // self.save_freq
            self.save()

    def save(self) -> Path:
        """Write a checkpoint now; returns its ``.zip``."""
        buffer = None
        if getattr(self.model, "replay_buffer", None) is not None:
            buffer = Path(self._checkpoint_path("replay_buffer_", extension="pkl"))
            atomic_write(buffer, self.model.save_replay_buffer)
        path = Path(self._checkpoint_path(extension="zip"))
        budget = self.budget()
        save_checkpoint(self.model, path, budget, buffer.name if buffer is not None else None)
        self.on_save(path, budget)
        if self.buffer is not None:
            self.buffer.unlink(missing_ok=True)
        self.buffer = buffer
        return path
