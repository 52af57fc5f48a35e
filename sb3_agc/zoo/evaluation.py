"""What the zoo can evaluate: built-in controllers, controller files, search planners and trained ``.zip`` models."""

import json
import zipfile
from collections.abc import Callable
from pathlib import Path

import numpy as np
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.vec_env import VecNormalize

from sb3_agc.controllers import controller_factory
from sb3_agc.envs import ENV_ID
from sb3_agc.envs.controller import PolicyController
from sb3_agc.errors import AGCError
from sb3_agc.search import PRESETS, Planner, SearchConfig, preset
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import BatchController, evaluate
from sb3_agc.zoo.baselines import saved_normalization
from sb3_agc.zoo.registry import canonical, get_algo, own_hyperparameters


def policy_function(model: BaseAlgorithm, normalization: VecNormalize | None = None) -> Callable[[np.ndarray], np.ndarray]:
    """The model's deterministic action for a batch of observations, as a flat float64 array.

    :param normalization: the VecNormalize statistics the model was trained with, applied to the observations first
    """

    def act(obs: np.ndarray) -> np.ndarray:
        if normalization is not None:
            obs = normalization.normalize_obs(obs)
        actions, _ = model.predict(obs, deterministic=True)
        return np.asarray(actions, dtype=np.float64).reshape(len(obs))

    return act


def shows_warmup_steers(model: BaseAlgorithm) -> bool:
    """Whether ``model`` was trained on observations that show estimated warm-up steers (AlphaGoControl's
    ``warmup_steers``), so that whatever plays it must build them so too."""
    return bool(getattr(model, "warmup_steers", False))


def policy_results(model: BaseAlgorithm, physics: PhysicsModel, segments: list) -> list[dict]:
    """The costs of ``model``'s policy alone on ``segments``, with the observation it was trained on (its VecNormalize
    statistics, its warm-up steer option), as ``agc-zoo eval`` scores a saved model."""
    act = policy_function(model, model.get_vec_normalize_env())
    return evaluate(physics, segments, lambda sim: PolicyController(sim, act, shows_warmup_steers(model)))


def algo_from_path(path: Path) -> str | None:
    """The algorithm named by a model's folders (``logs/<algo>/...``, ``models/<Algo>/...``), if any."""
    for part in reversed(Path(path).resolve().parts[:-1]):
        try:
            return canonical(part)
        except AGCError:
            continue
    return None


def load_saved(algo: str, path: Path, **kwargs) -> BaseAlgorithm:
    """``algo``'s ``load(path, **kwargs)``, refusing (ValueError) a ``.zip`` that another algorithm saved: SB3 would
    load any archive whose policy fits.

    :param algo: an algorithm name or alias
    :param path: the saved ``.zip``
    """
    with zipfile.ZipFile(path) as archive:
        saved = json.loads(archive.read("data"))
    own = own_hyperparameters(algo)
    if not any(key in saved for key in own):  # a model saved before a hyperparameter was added holds the others
        raise ValueError(f"saved by another algorithm: it holds none of {', '.join(own[:3])}")
    return get_algo(algo).load(path, **kwargs)


def load_trained(path: Path, algo: str | None = None) -> BaseAlgorithm:
    """A saved ``.zip`` model; its algorithm is ``algo`` or read off the path (``logs/<algo>/...``, ``models/<Algo>/``)."""
    path = Path(path)
    if not path.is_file():
        raise AGCError(f"{path}: no such model file")
    algo = algo or algo_from_path(path)
    if algo is None:
        raise AGCError(f"{path}: cannot tell which algorithm saved it; pass --algo")
    try:
        return load_saved(algo, path, device="cpu")
    except Exception as e:  # a damaged or foreign archive, or another algorithm's
        raise AGCError(f"{path}: not a saved {canonical(algo)} model ({e.__class__.__name__})") from None


def training_record(path: Path) -> dict:
    """The run's ``TinyPhysics-v0/args.yml`` beside a saved model (rl-zoo3 layout), or an empty record."""
    record = Path(path).parent / ENV_ID / "args.yml"
    if not record.is_file():
        return {}
    try:
        loaded = yaml.safe_load(record.read_text()) or {}
    except yaml.YAMLError:
        loaded = None
    if not isinstance(loaded, dict):
        raise AGCError(f"{record}: not a run record (args.yml) written by agc-zoo train")
    return loaded


def search_config(spec: str, settings: dict | None = None, search: bool = False) -> SearchConfig | None:
    """The search a spec plans with: a preset's, the default guided search around the policy (its proposals and the
    closed loop its plans are offsets from) for a ``.zip`` with ``search``, or None for a controller that does not
    search."""
    if spec in PRESETS:
        return preset(spec, **(settings or {}))
    if spec.endswith(".zip") and search:
        return preset("guided-mcts", **{"prior": "policy", "rollout": "policy", **(settings or {})})
    return None


def make_factory(
    spec: str, settings: dict | None = None, algo: str | None = None, search: bool = False
) -> Callable[[BatchSim], BatchController]:
    """A builder of batched controllers for ``spec``.

    :param spec: ``pid``/``pid-paper``/``zero``, a controller ``.py`` file, a search preset, or a trained ``.zip``
    :param settings: search settings for a preset (or for ``search`` with a model)
    :param algo: the algorithm of a ``.zip`` when its path does not say
    :param search: with a ``.zip``, plan with guided MCTS around the model's policy instead of playing it alone
    """
    config = search_config(spec, settings, search)
    if spec.endswith(".zip"):
        model = load_trained(Path(spec), algo)
        act = policy_function(model, saved_normalization(Path(spec)))
        shows = shows_warmup_steers(model)
        if config is None:
            return lambda sim: PolicyController(sim, act, shows)
        value = getattr(model, "policy_value", None)
        return lambda sim: Planner(sim, config, policy=act, value=value, warmup_steers=shows)
    if config is not None:
        return lambda sim: Planner(sim, config)
    if settings or search:
        raise AGCError(f"search settings apply to the search presets ({', '.join(PRESETS)}) and models, not {spec!r}")
    return controller_factory(spec)
