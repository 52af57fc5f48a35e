"""Training runs in rl-zoo3's layout: configs, the train/held-back split, environments, callbacks and saving."""

import ast
import importlib.resources
import shutil
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch as th
import yaml
from stable_baselines3.common.base_class import BaseAlgorithm
from stable_baselines3.common.callbacks import BaseCallback, EvalCallback
from stable_baselines3.common.vec_env import VecMonitor

from sb3_agc.envs import ENV_ID, TinyPhysicsVecEnv
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment
from sb3_agc.sim.synthetic import synthetic_segments
from sb3_agc.zoo.registry import canonical, get_algo

# The configs shipped in the package (the checkout's top-level configs/ links to them).
CONFIGS = importlib.resources.files("sb3_agc") / "configs"
# Keys of a config entry that describe the run rather than the algorithm: rl-zoo3's, then agc-zoo's evaluation keys,
# which rl-zoo3 takes as its --eval-freq and --eval-episodes flags instead.
EVAL_KEYS = ("eval_freq", "eval_episodes")
RUN_KEYS = ("n_timesteps", "policy", "n_envs", *EVAL_KEYS)


def shipped_configs() -> list[str]:
    """The names of the configs shipped in the package (``AlphaGoControl``, ``AlphaGoControl-paper``, ...)."""
    return sorted(f.name.removesuffix(".yml") for f in CONFIGS.iterdir() if f.name.endswith(".yml"))


def read_config(algo: str, conf_file: Path | None = None) -> dict[str, Any]:
    """The ``TinyPhysics-v0`` entry of ``conf_file`` (a YAML file, or the name of a shipped config such as
    ``AlphaGoControl-paper``), by default of the shipped ``<Algo>.yml``."""
    if conf_file is None:
        path = CONFIGS / f"{canonical(algo)}.yml"
    elif Path(conf_file).is_file():
        path = Path(conf_file)
    elif str(conf_file) in shipped_configs():
        path = CONFIGS / f"{conf_file}.yml"
    else:
        raise AGCError(f"{conf_file}: no such config file, nor a shipped config ({', '.join(shipped_configs())})")
    try:
        configs = yaml.safe_load(path.read_text()) or {}
    except yaml.YAMLError as e:
        raise AGCError(f"{path}: not valid YAML ({e.__class__.__name__})") from None
    if not isinstance(configs, dict) or ENV_ID not in configs:
        raise AGCError(f"{path}: has no {ENV_ID} entry")
    return dict(configs[ENV_ID])


def parse_value(text: str) -> Any:
    """A ``-params`` value: a Python literal where it parses as one (``true``/``false`` as YAML spells them, too),
    else the string."""
    if text.lower() in ("true", "false"):
        return text.lower() == "true"
    try:
        return ast.literal_eval(text)
    except (ValueError, SyntaxError):
        return text


def parse_params(tokens: list[str], sep: str = ":", what: str = "hyperparameter") -> dict[str, Any]:
    """rl-zoo3's ``-params key:value ...`` overrides (or, with ``sep="="``, eval's ``--set key=value``)."""
    params = {}
    for token in tokens:
        key, found, value = token.partition(sep)
        if not found or not key:
            raise AGCError(f"{what} {token!r} is not key{sep}value")
        params[key] = parse_value(value)
    return params


def build_kwargs(hyperparams: dict[str, Any]) -> dict[str, Any]:
    """Algorithm keyword arguments from a config entry: rl-zoo3 writes policy_kwargs as a Python expression."""
    kwargs = {k: v for k, v in hyperparams.items() if k not in RUN_KEYS}
    for key in ("policy_kwargs", "search_kwargs"):
        if isinstance(kwargs.get(key), str):
            try:
                kwargs[key] = eval(kwargs[key], {"__builtins__": {}}, {"dict": dict, "nn": th.nn})  # rl-zoo3's convention
            except Exception as e:
                raise AGCError(f"{key}: cannot read {kwargs[key]!r} ({e.__class__.__name__})") from None
    return kwargs


def split_segments(data: Path | None, eval_segs: int, synthetic: int) -> tuple[list[Path | Segment], list[Path | Segment]]:
    """Training segments and held-back evaluation segments.

    With real data the first ``eval_segs`` files (sorted, as the official evaluation takes them) are held back and the
    rest, plus ``synthetic`` built-in segments, are for training (all of them may be held back when synthetic segments
    remain to train on). Without data both come from the synthetic generator, with different seeds.
    """
    sources = resolve_segments(data)
    if sources and isinstance(sources[0], Segment):
        return synthetic_segments(synthetic, seed=0), synthetic_segments(eval_segs, seed=1)
    if len(sources) < eval_segs or (len(sources) == eval_segs and synthetic == 0):
        raise AGCError(f"{len(sources)} segments cannot hold back {eval_segs} for evaluation and still train")
    return [*sources[eval_segs:], *synthetic_segments(synthetic)], sources[:eval_segs]


def next_run_folder(log_folder: Path, algo: str) -> Path:
    """``<log_folder>/<algo>/TinyPhysics-v0_<id>`` with the next free id, as rl-zoo3 numbers its runs."""
    root = log_folder / canonical(algo).lower()
    ids = [int(p.name.rsplit("_", 1)[1]) for p in root.glob(f"{ENV_ID}_*") if p.name.rsplit("_", 1)[1].isdigit()]
    return root / f"{ENV_ID}_{max(ids, default=0) + 1}"


class RecordRows(BaseCallback):
    """After each evaluation, records the training's env steps and model rows so far (for curves against compute).

    :param physics: the training environments' model
    :param path: the ``.npz`` written after each evaluation
    :param offset: rows spent before this run (by the run a continued model came from)
    """

    def __init__(self, physics: PhysicsModel, path: Path, offset: int = 0):
        super().__init__()
        self.physics = physics
        self.path = path
        self.offset = offset
        self.steps: list[int] = []
        self.rows: list[int] = []

    def _on_step(self) -> bool:
        self.steps.append(self.num_timesteps)
        self.rows.append(self.offset + self.physics.rows)
        np.savez(self.path, timesteps=np.array(self.steps), model_rows=np.array(self.rows))
        return True


@dataclass
class Run:
    """One training run's pieces, built before anything is written.

    :param algo: registered algorithm name
    :param hyperparams: the config entry after overrides
    :param folder: where the run writes
    """

    algo: str
    hyperparams: dict[str, Any]
    folder: Path
    seed: int
    train_segments: list
    eval_segments: list
    physics: PhysicsModel
    trained_agent: Path | None = None
    rows_before: int = 0
    callbacks: list[BaseCallback] = field(default_factory=list)
    model: BaseAlgorithm | None = None

    @property
    def n_timesteps(self) -> int:
        return int(self.hyperparams["n_timesteps"])

    def build(self) -> BaseAlgorithm:
        """The environments, the algorithm and the evaluation callback; the run folder is created here, and removed
        again if the algorithm rejects its hyperparameters."""
        self.folder.mkdir(parents=True, exist_ok=False)
        try:
            return self._build()
        except BaseException:
            shutil.rmtree(self.folder)
            raise

    def _build(self) -> BaseAlgorithm:
        n_envs = int(self.hyperparams.get("n_envs", 1))
        env = TinyPhysicsVecEnv(n_envs, model=self.physics, seed=self.seed, segments=self.train_segments)
        env = VecMonitor(env, str(self.folder / "0.monitor.csv"))
        cls = get_algo(self.algo)
        kwargs = build_kwargs(self.hyperparams)
        if self.trained_agent is not None:
            self.model = self._load(cls, env, {k: v for k, v in kwargs.items() if k != "policy_kwargs"})
        else:
            try:
                self.model = cls(self.hyperparams.get("policy", "MlpPolicy"), env, seed=self.seed, **kwargs)
            except (TypeError, ValueError) as e:
                raise AGCError(f"{self.algo}: bad hyperparameter ({e})") from None
        # The evaluation env has its own model instance, so ``physics.rows`` counts training rows only.
        eval_physics = PhysicsModel(self.physics.path)
        n_eval = min(len(self.eval_segments), 16)
        eval_env = VecMonitor(TinyPhysicsVecEnv(n_eval, model=eval_physics, seed=self.seed + 1, segments=self.eval_segments))
        eval_freq = int(self.hyperparams.get("eval_freq", max(1, self.n_timesteps // 5)))
        steps_per_call = getattr(self.model, "n_workers", n_envs)  # env steps between two callback calls
        self.callbacks.append(
            EvalCallback(
                eval_env,
                callback_after_eval=RecordRows(self.physics, self.folder / "model_rows.npz", self.rows_before),
                n_eval_episodes=int(self.hyperparams.get("eval_episodes", eval_env.num_envs)),
                eval_freq=max(1, eval_freq // steps_per_call),
                best_model_save_path=str(self.folder),
                log_path=str(self.folder),
                deterministic=True,
                verbose=0,
            )
        )
        return self.model

    def _load(self, cls: type[BaseAlgorithm], env, kwargs: dict[str, Any]) -> BaseAlgorithm:
        """The saved model to continue (rl-zoo3's ``-i``), on the new env, with the config's hyperparameters except
        the network's shape, which the saved weights fix."""
        path = Path(self.trained_agent)
        if path.suffix != ".zip" or not path.is_file():
            raise AGCError(f"{path}: no such saved model (.zip) to continue from")
        try:
            return cls.load(path, env=env, seed=self.seed, device="cpu", **kwargs)
        except Exception as e:  # a damaged archive, another algorithm's model, or mismatched spaces
            raise AGCError(f"{path}: cannot continue it as {self.algo} ({e.__class__.__name__}: {e})") from None

    def save(self, args: dict[str, Any]) -> Path:
        """The final model and rl-zoo3's ``TinyPhysics-v0/config.yml`` and ``args.yml``."""
        path = self.folder / f"{ENV_ID}.zip"
        self.model.save(path)
        meta = self.folder / ENV_ID
        meta.mkdir(exist_ok=True)
        (meta / "config.yml").write_text(yaml.safe_dump({k: _plain(v) for k, v in self.hyperparams.items()}))
        (meta / "args.yml").write_text(yaml.safe_dump({k: _plain(v) for k, v in args.items()}))
        return path


def _plain(value: Any) -> Any:
    return value if isinstance(value, (int, float, str, bool, list, dict, type(None))) else str(value)
