"""The config keys of SB3's baselines beyond their constructors', as rl-zoo3 reads them, and the PID head start.

- ``normalize``: ``true``, or a dict (or its Python spelling, ``"dict(norm_obs=False, norm_reward=True)"``) of
  :class:`~stable_baselines3.common.vec_env.VecNormalize` arguments; the algorithm's ``gamma`` is the wrapper's, as in
  rl-zoo3. Its statistics are saved as ``TinyPhysics-v0/vecnormalize.pkl`` beside the model, where evaluation reads
  them.
- ``noise_type`` (``normal`` or ``ornstein-uhlenbeck``) and ``noise_std``: an off-policy learner's action noise.
- ``policy: ResidualPolicy``: the PID plus a zero-initialised residual (:mod:`sb3_agc.algos.residual`).
- ``bc_epochs`` and ``bc_segments``: before RL, clone the PID for ``bc_epochs`` passes over its own episodes on
  ``bc_segments`` training segments (:mod:`sb3_agc.algos.cloning`); 0 epochs (the default) skips it.
- ``actor_warmup`` (SAC and TD3): for the first ``actor_warmup`` env steps only the critic learns, from the
  transitions of the actor as it starts (with a head start, the PID with its exploration noise); then the actor
  follows the critic. Without it a head-started actor follows an untrained critic's gradient from the first update,
  and Adam moves it by about the learning rate per update whatever that gradient's size. 0 (the default) holds nothing.
- ``pid_anchor`` (SAC and TD3): TD3+BC's alpha (Fujimoto and Gu, 2021) with the PID as the behaviour to stay near:
  each actor update also minimises ``mean|Q(s, pi(s))| / alpha * mean((pi(s) - pid(s))^2)`` (actions scaled to
  [-1, 1], ``pi(s)`` the actor's deterministic action) on a batch of the replay buffer, so the actor leaves the PID
  only as far as the critic's gain is worth it; a small alpha holds it near the PID, 2.5 is the paper's setting. Without
  it a head-started actor follows its critic's gradient out of the actions the critic was trained on (the PID's, with
  their exploration noise) to the steer limits. It reads the PID off raw observations. 0 (the default) adds nothing.
"""

import pickle
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
from stable_baselines3 import SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.noise import ActionNoise, NormalActionNoise, OrnsteinUhlenbeckActionNoise
from stable_baselines3.common.vec_env import VecEnv, VecNormalize

from sb3_agc.algos.cloning import clone_pid, pid_rollouts
from sb3_agc.algos.residual import RESIDUAL_POLICIES, scaled_pid
from sb3_agc.envs import ENV_ID
from sb3_agc.errors import AGCError
from sb3_agc.files import atomic_write
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.zoo.registry import get_algo

BASELINE_KEYS = ("normalize", "noise_type", "noise_std", "bc_epochs", "bc_segments", "actor_warmup", "pid_anchor")
CRITIC_FIRST = (SAC, TD3)  # the learners that take actor_warmup: an actor and a critic with optimizers of their own
NORMALIZATION = "vecnormalize.pkl"  # rl-zoo3's name, in the run's TinyPhysics-v0/ folder
NOISES = {"normal": NormalActionNoise, "ornstein-uhlenbeck": OrnsteinUhlenbeckActionNoise}
RESIDUAL = "ResidualPolicy"


def policy_class(algo: str, policy: str) -> Any:
    """What a config's ``policy`` names for ``algo``: the residual class of a baseline, else the name itself (the
    algorithm's own aliases resolve it)."""
    return RESIDUAL_POLICIES.get(get_algo(algo), policy) if policy == RESIDUAL else policy


def check_baseline_keys(algo: str, hyperparams: dict[str, Any]) -> None:
    """Refuse the baselines' keys for a search learner, which has its own PID cloning (``bc_steps``)."""
    given = [key for key in BASELINE_KEYS if key in hyperparams]
    if given and get_algo(algo) not in RESIDUAL_POLICIES:
        raise AGCError(f"{', '.join(given)}: for PPO, SAC and TD3 only (a search learner clones the PID with bc_steps)")


def check_actor_critic_keys(algo: str, hyperparams: dict[str, Any]) -> None:
    """Refuse ``actor_warmup`` and ``pid_anchor`` for a learner without an actor and a critic of its own."""
    given = [key for key in ("actor_warmup", "pid_anchor") if hyperparams.get(key)]
    if given and not issubclass(get_algo(algo), CRITIC_FIRST):
        raise AGCError(f"{', '.join(given)}: for SAC and TD3 only (an actor trained on its own critic's gradient)")


class HoldActor(BaseCallback):
    """Holds the actor's weights for the first ``steps`` env steps, counted from the run's start (a continued run's
    included), while the critic learns: the actor's own parameters (not a features extractor it shares with the
    critic) take no gradient, so its optimizer skips them.

    :param steps: env steps during which the actor is held
    """

    def __init__(self, steps: int):
        super().__init__()
        self.steps = steps
        self.held = False

    def _hold(self, held: bool) -> None:
        shared = {id(p) for p in self.model.critic.parameters()}
        for param in self.model.actor.parameters():
            if id(param) not in shared:
                param.requires_grad_(not held)
        self.held = held

    def _on_training_start(self) -> None:
        self._hold(self.num_timesteps < self.steps)

    def _on_step(self) -> bool:
        if self.held and self.num_timesteps >= self.steps:
            self._hold(False)
        return True


class AnchorActor(BaseCallback):
    """TD3+BC's actor loss with the PID as the behaviour (``pid_anchor``): before each step of the actor's optimiser,
    the gradient of ``mean|Q(s, pi(s))| / alpha * mean((pi(s) - pid(s))^2)`` on a replay batch is added to the one
    the algorithm's own actor loss left (the scale's Q is detached, as in TD3+BC). Nothing is added while no actor
    parameter takes a gradient (``actor_warmup``).

    :param alpha: TD3+BC's alpha; the smaller, the nearer the PID the actor stays
    """

    def __init__(self, alpha: float):
        super().__init__()
        self.alpha = alpha

    def _on_training_start(self) -> None:
        optimizer = self.model.actor.optimizer
        if getattr(optimizer, "anchored", False):  # a second learn() call on the same learner
            return
        step = optimizer.step

        def anchored_step(*args, **kwargs):
            self.add_gradient()
            return step(*args, **kwargs)

        optimizer.step, optimizer.anchored = anchored_step, True

    def add_gradient(self) -> None:
        actor, learner = self.model.actor, self.model
        if not any(p.requires_grad for p in actor.parameters()):
            return
        obs = learner.replay_buffer.sample(learner.batch_size, env=learner._vec_normalize_env).observations
        actions = actor(obs, deterministic=True) if isinstance(learner, SAC) else actor(obs)
        space = actor.action_space
        low, high = (th.as_tensor(b, dtype=actions.dtype, device=actions.device) for b in (space.low, space.high))
        pid = scaled_pid(obs, low, high).clamp(-1, 1)
        with th.no_grad():
            scale = learner.critic.q1_forward(obs, actions).abs().mean() / self.alpha
        distance = ((actions - pid) ** 2).mean()
        (scale * distance).backward()
        self.logger.record("train/pid_distance", float(distance.detach()))  # mean squared, scaled actions

    def _on_step(self) -> bool:
        return True


def normalize_kwargs(value: Any, gamma: float | None = None) -> dict[str, Any] | None:
    """VecNormalize's arguments from a config's ``normalize`` (None: no normalisation).

    :param value: ``true``/``false``, a dict, or a Python expression of one
    :param gamma: the algorithm's discount, which the reward normaliser takes
    """
    if isinstance(value, str):
        try:
            value = eval(value, {"__builtins__": {}}, {"dict": dict})  # rl-zoo3's convention
        except Exception as e:
            raise AGCError(f"normalize: cannot read {value!r} ({e.__class__.__name__})") from None
    if value is False or value is None:
        return None
    if value is not True and not isinstance(value, dict):
        raise AGCError(f"normalize must be true, false or a dict of VecNormalize arguments, not {value!r}")
    kwargs = {} if value is True else dict(value)
    return {**kwargs, "gamma": gamma} if gamma is not None else kwargs


def check_raw_observations(hyperparams: dict[str, Any], normalization: dict[str, Any] | None) -> None:
    """Refuse a residual policy or ``pid_anchor`` on normalised observations: both read the PID off the raw ones."""
    if normalization is None or not normalization.get("norm_obs", True):
        return
    if hyperparams.get("policy") == RESIDUAL:
        raise AGCError("a ResidualPolicy reads the PID off raw observations: use normalize: dict(norm_obs=False, ...)")
    if hyperparams.get("pid_anchor"):
        raise AGCError("pid_anchor reads the PID off raw observations: use normalize: dict(norm_obs=False, ...)")


def normalized(env: VecEnv, kwargs: dict[str, Any], evaluation: bool = False) -> VecNormalize:
    """``env`` in VecNormalize; an evaluation env neither updates the statistics nor normalises rewards (SB3's
    EvalCallback copies the training env's statistics into it before each evaluation)."""
    if evaluation:
        kwargs = {**kwargs, "training": False, "norm_reward": False}
    try:
        return VecNormalize(env, **kwargs)
    except TypeError as e:
        raise AGCError(f"normalize: bad VecNormalize argument ({e})") from None


def action_noise(noise_type: str | None, noise_std: float | None, n_actions: int) -> ActionNoise | None:
    """rl-zoo3's ``noise_type`` and ``noise_std`` as SB3 action noise."""
    if noise_type is None:
        return None
    if noise_type not in NOISES or noise_std is None:
        raise AGCError(f"noise_type must be one of {', '.join(NOISES)}, with noise_std, not {noise_type!r}")
    return NOISES[noise_type](mean=np.zeros(n_actions), sigma=noise_std * np.ones(n_actions))


def head_start(learner: BaseAlgorithm, physics: PhysicsModel, segments: list, epochs: int, batch_size: int) -> float:
    """Clone the PID into ``learner``'s policy on its episodes on ``segments`` (their rows count on ``physics``),
    through the learner's VecNormalize if it has one; returns the last epoch's loss."""
    obs, expert = pid_rollouts(physics, segments)
    vec = learner.get_vec_normalize_env()
    if vec is not None and vec.norm_obs:
        vec.obs_rms.update(obs)  # the statistics start from the states the cloned policy visits
    return clone_pid(learner, obs, expert, epochs, batch_size, vec.normalize_obs if vec is not None else None)


def save_normalization(learner: BaseAlgorithm, folder: Path) -> None:
    """``<folder>/TinyPhysics-v0/vecnormalize.pkl``, if the learner's env is normalised."""
    vec = learner.get_vec_normalize_env()
    if vec is not None:
        atomic_write(folder / ENV_ID / NORMALIZATION, vec.save)


def saved_normalization(model_path: Path) -> VecNormalize | None:
    """The VecNormalize statistics saved beside a model (``TinyPhysics-v0/vecnormalize.pkl``, rl-zoo3's layout),
    frozen for evaluation, or None."""
    path = Path(model_path).parent / ENV_ID / NORMALIZATION
    if not path.is_file():
        return None
    try:
        with open(path, "rb") as f:
            vec = pickle.load(f)  # VecNormalize.load, without the env it would wrap: only its statistics are needed
    except Exception as e:  # a damaged or foreign file
        raise AGCError(f"{path}: not a VecNormalize file ({e.__class__.__name__})") from None
    if not isinstance(vec, VecNormalize):
        raise AGCError(f"{path}: not a VecNormalize file (a pickled {type(vec).__name__})")
    vec.training, vec.norm_reward = False, False
    return vec
