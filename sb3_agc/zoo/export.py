"""Take a trained policy or a planner anywhere: an ONNX file for onnxruntime alone, and drop-in challenge controllers.

The ONNX graph maps observations ``[batch, 304]`` (float32, input ``obs``) to the deterministic action ``[batch, 1]``
(output ``action``), post-processed as ``model.predict`` does: clipped to the action space, or unscaled from a squashed
policy's [-1, 1]. The policy's challenge controller is one ``.py`` file beside its ``.onnx``: it builds the observation
from the official ``update()`` arguments with the env's own feature code (:mod:`sb3_agc.envs.features`, copied in, and
for a policy trained on estimated warm-up steers the estimator's, :mod:`sb3_agc.sim.warmup`, with its coefficients
beside it) and needs only numpy and onnxruntime. A planner's challenge controller runs the guided search inside ``update()``
(:class:`~sb3_agc.search.online.OnlinePlanner`) with the installed ``sb3_agc``, on the simulator model copied beside it
(and, for a search around a trained policy, that policy's ``.zip``).
"""

import dataclasses
import functools
import inspect
import keyword
import shutil
import warnings
from pathlib import Path

import torch
from stable_baselines3.common.base_class import BaseAlgorithm

from sb3_agc.controllers.pid import OFFICIAL_GAINS
from sb3_agc.envs import features
from sb3_agc.errors import AGCError
from sb3_agc.files import atomic_write
from sb3_agc.search import OnlinePlanner, SearchConfig
from sb3_agc.sim import warmup
from sb3_agc.sim.constants import CONTEXT_LENGTH, CONTROL_START_IDX, STEER_RANGE
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.zoo.evaluation import load_trained, policy_function, shows_warmup_steers


class DeterministicPolicy(torch.nn.Module):
    """An SB3 policy's deterministic action with ``predict``'s post-processing, as one traceable module."""

    def __init__(self, model: BaseAlgorithm):
        super().__init__()
        self.policy = model.policy
        space = model.action_space
        self.register_buffer("low", torch.as_tensor(space.low, dtype=torch.float32))
        self.register_buffer("high", torch.as_tensor(space.high, dtype=torch.float32))

    def forward(self, obs: torch.Tensor) -> torch.Tensor:
        actions = self.policy._predict(obs, deterministic=True).reshape(-1, *self.low.shape)
        if self.policy.squash_output:
            return self.low + 0.5 * (actions + 1.0) * (self.high - self.low)
        return torch.clamp(actions, self.low, self.high)


def export_onnx(model: BaseAlgorithm, out: Path) -> Path:
    """Write the model's deterministic policy as ONNX (needs the ``onnx`` package, the ``export`` extra)."""
    try:
        import onnx  # noqa: F401  (torch's exporter serialises with it)
    except ImportError:
        raise AGCError("ONNX export needs the onnx package: pip install onnx") from None
    module = DeterministicPolicy(model).eval()
    example = torch.zeros((1, *model.observation_space.shape), dtype=torch.float32)

    def write(tmp: str) -> None:
        with torch.no_grad(), warnings.catch_warnings():
            warnings.simplefilter("ignore")  # the TorchScript exporter's deprecation and tracer notes
            torch.onnx.export(
                module,
                (example,),
                tmp,
                input_names=["obs"],
                output_names=["action"],
                dynamic_axes={"obs": {0: "batch"}, "action": {0: "batch"}},
                dynamo=False,
            )

    atomic_write(Path(out), write)
    return Path(out)


CONTROLLER = '''
# ---- the controller ---------------------------------------------------------------------------------------------------
from pathlib import Path

import onnxruntime as ort

from . import BaseController

CONTEXT_LENGTH = {context}
CONTROL_START_IDX = {control_start}
STEER_RANGE = {steer_range}
PID_GAINS = {gains}
WARMUP = {warmup!r}  # the warm-up steer estimator beside this file, if the policy's observations show its estimates


class Controller(BaseController):
    """{algo} policy exported by sb3-agc; its network is ``{onnx_name}`` beside this file."""

    def __init__(self):
        options = ort.SessionOptions()
        options.intra_op_num_threads = 1
        path = Path(__file__).with_name("{onnx_name}")
        self.session = ort.InferenceSession(str(path), options, providers=["CPUExecutionProvider"])
        self.t = CONTEXT_LENGTH  # the simulator step of the next call: it calls on every step from CONTEXT_LENGTH
        self.actions = [0.0] * HISTORY  # warm-up steers are not shown to controllers: 0 or estimates, as in the env
        self.lataccels = []
        self.seen = ([], [], [], [])  # target, roll, v_ego, a_ego of every step so far, for the warm-up estimates
        self.integral = 0.0
        self.prev_error = 0.0

    def update(self, target_lataccel, current_lataccel, state, future_plan):
        self.lataccels.append(current_lataccel)
        for seen, now in zip(self.seen, (target_lataccel, *state)):
            seen.append(now)
        error = target_lataccel - current_lataccel
        if self.t == CONTROL_START_IDX and WARMUP:
            self.actions = _warmup_steers(self.seen, future_plan)
        if self.t >= CONTROL_START_IDX:
            plan = [_padded(values, now) for values, now in zip(future_plan, (target_lataccel, *state))]
            obs = observation(
                np.array([target_lataccel]),
                np.array([current_lataccel]),
                tuple(np.array([x]) for x in state),
                tuple(p[None] for p in plan),
                np.array([self.actions[-HISTORY:]]),
                np.array([self.lataccels[-HISTORY:]]),
                np.array([self.integral]),
                np.array([self.prev_error]),
            )
            action = float(self.session.run(None, {{"obs": obs}})[0].reshape(-1)[0])
            self.actions.append(min(max(action, STEER_RANGE[0]), STEER_RANGE[1]))
        else:
            p, i, d = PID_GAINS
            action = p * error + i * (self.integral + error) + d * (error - self.prev_error)
        self.integral += error
        self.prev_error = error
        self.t += 1
        return action


def _warmup_steers(seen, future_plan):
    """The estimated steers of the last HISTORY warm-up steps, from what update() has shown up to now."""
    columns = tuple(np.array([[0.0] * CONTEXT_LENGTH + s + list(f)]) for s, f in zip(seen, future_plan))
    with np.load(Path(__file__).with_name(WARMUP)) as f:
        coefficients = f["centre"], f["scale"], f["weights"], float(f["bias"])
    steps = range(CONTROL_START_IDX - HISTORY, CONTROL_START_IDX)
    return [float(x) for x in estimate(columns, steps, *coefficients)[0]]


def _padded(values, now):
    """A plan row of PLAN_STEPS values, repeating its last value past the segment's end (``now`` if it is empty)."""
    values = list(values) or [now]
    return np.array(values + [values[-1]] * (PLAN_STEPS - len(values)), dtype=np.float64)[:PLAN_STEPS]
'''


def check_name(name: str) -> None:
    if not name.isidentifier() or keyword.iskeyword(name):
        raise AGCError(f"controller name {name!r} must be a Python identifier (the challenge imports it as a module)")


def export_challenge(model: BaseAlgorithm, folder: Path, name: str, algo: str) -> list[Path]:
    """Write ``folder/<name>.py`` and ``folder/<name>.onnx`` (and ``<name>_warmup.npz``, the warm-up steer
    estimator, for a policy whose observations show its estimates): a controller the official challenge loads as
    ``--controller <name>`` when the files are copied into its ``controllers/`` folder."""
    check_name(name)
    folder = Path(folder)
    onnx_path = export_onnx(model, folder / f"{name}.onnx")
    source = inspect.getsource(features)
    warmup_path = folder / f"{name}_warmup.npz" if shows_warmup_steers(model) else None
    if warmup_path is not None:  # the estimator's numpy code, and its coefficients beside the controller
        source += f"\n\nLAGS = np.arange({warmup.LAGS[0]}, {warmup.LAGS[-1] + 1})\n\n\n"
        source += inspect.getsource(warmup.features) + "\n\n" + inspect.getsource(warmup.estimate)
        atomic_write(warmup_path, lambda tmp: shutil.copyfile(warmup.SHIPPED, tmp))
    source += CONTROLLER.format(
        warmup=warmup_path and warmup_path.name,
        context=CONTEXT_LENGTH,
        control_start=CONTROL_START_IDX,
        steer_range=tuple(float(x) for x in STEER_RANGE),
        gains=tuple(OFFICIAL_GAINS),
        algo=algo,
        onnx_name=onnx_path.name,
    )
    py_path = folder / f"{name}.py"

    def write(tmp: str) -> None:
        Path(tmp).write_text(source)

    atomic_write(py_path, write)
    return [py_path, onnx_path, *([warmup_path] if warmup_path else [])]


PLANNER = '''"""{title}, exported by sb3-agc: the guided search runs inside the official update().

It plans from what update() receives and this controller's own outputs only, on the simulator model
``{model_name}`` beside this file{policy_note}. It needs the installed sb3_agc package.
"""

from pathlib import Path

from sb3_agc.zoo.export import online_planner

from . import BaseController

SETTINGS = {settings!r}
POLICY = {policy!r}  # (algorithm, file beside this one) of the trained prior, or None


class Controller(BaseController):
    def __init__(self):
        here = Path(__file__).parent
        self.planner = online_planner(here / {model_name!r}, SETTINGS, POLICY and (POLICY[0], here / POLICY[1]))

    def update(self, target_lataccel, current_lataccel, state, future_plan):
        return self.planner.update(target_lataccel, current_lataccel, state, future_plan)
'''


@functools.cache
def _physics(path: Path) -> PhysicsModel:
    return PhysicsModel(path)


@functools.cache
def _trained(algo: str, path: Path) -> BaseAlgorithm:
    return load_trained(path, algo)


def online_planner(model: Path, settings: dict, policy: tuple[str, Path] | None = None) -> OnlinePlanner:
    """The planner of an exported controller file: one per segment, sharing the model session (and the trained prior)
    of the process."""
    prior = _trained(*policy) if policy else None
    value = getattr(prior, "policy_value", None)
    shows = prior is not None and shows_warmup_steers(prior)
    return OnlinePlanner(_physics(Path(model)), SearchConfig(**settings), prior and policy_function(prior), value, shows)


def export_planner(
    config: SearchConfig, model: Path, folder: Path, name: str, title: str, policy: tuple[str, Path] | None = None
) -> list[Path]:
    """Write ``folder/<name>.py``, a challenge controller that runs the search ``config`` in ``update()``, with the
    simulator ``model`` copied beside it as ``tinyphysics.onnx`` (and the trained prior ``policy``, ``(algo, .zip)``)."""
    check_name(name)
    folder = Path(folder)
    copies = [(Path(model), folder / "tinyphysics.onnx")]
    if policy:
        copies.append((Path(policy[1]), folder / f"{name}_prior.zip"))
    for source, target in copies:
        if source.resolve() != target.resolve():
            atomic_write(target, lambda tmp, source=source: shutil.copyfile(source, tmp))
    source = PLANNER.format(
        title=title,
        model_name="tinyphysics.onnx",
        policy_note=f" and around the trained {policy[0]} policy ``{name}_prior.zip``" if policy else "",
        settings=dataclasses.asdict(config),
        policy=(policy[0], f"{name}_prior.zip") if policy else None,
    )
    py_path = folder / f"{name}.py"
    atomic_write(py_path, lambda tmp: Path(tmp).write_text(source))
    return [py_path, *(target for _, target in copies)]
