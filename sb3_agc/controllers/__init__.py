"""Controllers: the official interface, the PID prior, and challenge-style controller files."""

import importlib.util
import sys
import types
from collections.abc import Callable
from pathlib import Path

from sb3_agc.controllers.base import BaseController, PerRow
from sb3_agc.controllers.pid import OFFICIAL_GAINS, PAPER_GAINS, PID, BatchPID, BatchZero
from sb3_agc.errors import AGCError
from sb3_agc.sim.batch import BatchSim, FuturePlan, State
from sb3_agc.sim.rollout import BatchController

__all__ = [
    "BUILTIN",
    "OFFICIAL_GAINS",
    "PAPER_GAINS",
    "PID",
    "BaseController",
    "BatchPID",
    "BatchZero",
    "FuturePlan",
    "PerRow",
    "State",
    "controller_factory",
    "load_controller_file",
]

BUILTIN: dict[str, Callable[[BatchSim], BatchController]] = {
    "pid": lambda sim: BatchPID.zeros(len(sim), OFFICIAL_GAINS),
    "pid-paper": lambda sim: BatchPID.zeros(len(sim), PAPER_GAINS),
    "zero": lambda sim: BatchZero(len(sim)),
}

# Challenge controller files do ``from . import BaseController``: they are loaded as modules of this package.
_PACKAGE = "sb3_agc_challenge_controllers"


def load_controller_file(path: str | Path) -> type:
    """The ``Controller`` class of a challenge-style controller file, loaded unchanged."""
    path = Path(path)
    if not path.is_file():
        raise AGCError(f"{path}: no such controller file")
    if _PACKAGE not in sys.modules:
        package = types.ModuleType(_PACKAGE)
        package.__path__ = []
        package.BaseController = BaseController
        sys.modules[_PACKAGE] = package
    name = f"{_PACKAGE}.{path.stem}"
    spec = importlib.util.spec_from_file_location(name, path)
    module = importlib.util.module_from_spec(spec)
    sys.modules[name] = module
    try:
        spec.loader.exec_module(module)
    except Exception as e:
        del sys.modules[name]
        raise AGCError(f"{path}: cannot load the controller ({type(e).__name__}: {e})") from None
    controller = getattr(module, "Controller", None)
    if not isinstance(controller, type):
        raise AGCError(f"{path}: defines no Controller class")
    return controller


def controller_factory(spec: str) -> Callable[[BatchSim], BatchController]:
    """A builder of batched controllers from a name (``pid``, ``pid-paper``, ``zero``) or a controller file path."""
    if spec in BUILTIN:
        return BUILTIN[spec]
    if spec.endswith(".py"):
        cls = load_controller_file(spec)
        return lambda sim: PerRow([cls() for _ in range(len(sim))], sim.data.length[sim.seg], lambda: sim.t)
    raise AGCError(f"unknown controller {spec!r}: use one of {', '.join(BUILTIN)} or a controller .py file")
