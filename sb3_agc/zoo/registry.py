"""Algorithm names for the zoo: the search-based learners beside SB3's baselines, and the schema of their
hyperparameters (read off each constructor's signature) that configs and ``-params`` are checked against."""

import collections.abc
import inspect
import types
import typing
from typing import Any

import torch as th
from stable_baselines3 import PPO, SAC, TD3
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_agc.algos import AlphaGoControl, AlphaZeroControl
from sb3_agc.errors import AGCError
from sb3_agc.search.config import TYPES

ALGOS: dict[str, type[BaseAlgorithm]] = {
    "AlphaGoControl": AlphaGoControl,
    "AlphaZeroControl": AlphaZeroControl,
    "PPO": PPO,
    "SAC": SAC,
    "TD3": TD3,
}
ALIASES = {"agc": "AlphaGoControl", "a0c": "AlphaZeroControl"}


def canonical(name: str) -> str:
    """The registered spelling of an algorithm name, matched case-insensitively or through an alias."""
    lowered = name.lower()
    for key in ALGOS:
        if key.lower() == lowered:
            return key
    if lowered in ALIASES:
        return ALIASES[lowered]
    raise AGCError(f"unknown algorithm {name!r}: use one of {', '.join(ALGOS)} (or {', '.join(ALIASES)})")


def get_algo(name: str) -> type[BaseAlgorithm]:
    return ALGOS[canonical(name)]


# Constructor arguments that the run gives, not the config.
RUN_ARGUMENTS = ("self", "policy", "env", "seed", "_init_setup_model")


def hyperparameters(name: str) -> dict[str, Any]:
    """The schema of an algorithm's hyperparameters: each keyword argument of its constructor with its annotation.
    A constructor that passes ``**kwargs`` on (AlphaZeroControl's) adds its parent's arguments.

    :param name: an algorithm name or alias
    """
    schema: dict[str, Any] = {}
    for cls in get_algo(name).__mro__:
        if "__init__" not in vars(cls):
            continue
        parameters = inspect.signature(cls.__init__).parameters.values()
        for p in parameters:
            if p.kind in (p.POSITIONAL_OR_KEYWORD, p.KEYWORD_ONLY) and p.name not in RUN_ARGUMENTS:
                schema.setdefault(p.name, Any if p.annotation is p.empty else p.annotation)
        if not any(p.kind is p.VAR_KEYWORD for p in parameters):
            break
    return schema


def own_hyperparameters(name: str) -> list[str]:
    """The hyperparameters of an algorithm that no registered algorithm outside its own line takes: a model it saved
    holds them, which tells its ``.zip`` from another algorithm's (SB3's archives do not name their class). Settings
    of where it runs (a class's ``execution``, such as its Ray actors) are not saved, so they are left out.

    :param name: an algorithm name or alias
    """
    cls = get_algo(name)
    others = [other for other in ALGOS if not (issubclass(cls, ALGOS[other]) or issubclass(ALGOS[other], cls))]
    shared = {key for other in others for key in hyperparameters(other)}
    unsaved = set(getattr(cls, "execution", ()))
    return [key for key in hyperparameters(name) if key not in shared and key not in unsaved]


def _alternatives(kind: Any) -> tuple:
    return typing.get_args(kind) if typing.get_origin(kind) in (typing.Union, types.UnionType) else (kind,)


def matches(value: Any, kind: Any) -> bool:
    """Whether a config value fits an annotation (the containers' contents are the constructor's to check)."""
    if len(_alternatives(kind)) > 1:
        return any(matches(value, k) for k in _alternatives(kind))
    if kind is Any or isinstance(kind, typing.TypeVar):
        return True
    origin = typing.get_origin(kind) or kind
    if origin is type(None):
        return value is None
    if origin in (int, float):
        return isinstance(value, (int, float) if origin is float else int) and not isinstance(value, bool)
    if origin is collections.abc.Callable:
        return callable(value)
    if origin in (tuple, list):
        return isinstance(value, (tuple, list))
    return isinstance(origin, type) and isinstance(value, origin)


def describe(kind: Any) -> str:
    """An annotation in words: ``float | Schedule`` is "a number or a schedule (callable)"."""
    if len(_alternatives(kind)) > 1:
        return " or ".join(dict.fromkeys(describe(k) for k in _alternatives(kind)))
    origin = typing.get_origin(kind) or kind
    words = {type(None): "None", dict: "a dict", tuple: "a list", list: "a list", th.device: "a torch device"}
    words |= {collections.abc.Callable: "a schedule (callable)", type: "a class"}
    return TYPES.get(origin) or words.get(origin) or f"an instance of {getattr(origin, '__name__', origin)}"


def check_hyperparameters(name: str, values: dict[str, Any], run_keys: dict[str, Any]) -> None:
    """Refuse, naming the key, a hyperparameter that ``name``'s constructor does not take or of the wrong type.

    :param name: an algorithm name or alias
    :param values: the config entry after the overrides
    :param run_keys: the keys that describe the run rather than the algorithm, with their types
    """
    schema = {**hyperparameters(name), **run_keys}
    unknown = [key for key in values if key not in schema]
    if unknown:
        hint = " (the seed is --seed)" if "seed" in unknown else ""
        raise AGCError(f"unknown hyperparameter(s) for {canonical(name)}: {', '.join(map(str, unknown))}{hint}")
    for key, value in values.items():
        if not matches(value, schema[key]):
            raise AGCError(f"bad hyperparameter: {key} must be {describe(schema[key])}, not {value!r}")


def register_rl_zoo3() -> bool:
    """Add the algorithms to rl_zoo3's ALGOS under lower-case names and the aliases (``--algo agc``, ``--algo a0c``);
    False when rl_zoo3 is not installed. ``agc-rl-zoo3`` calls it before running rl-zoo3's scripts."""
    try:
        from rl_zoo3 import ALGOS as ZOO_ALGOS
    except ImportError:
        return False
    for name in [*ALGOS, *ALIASES]:
        ZOO_ALGOS.setdefault(name.lower(), get_algo(name))
    return True
