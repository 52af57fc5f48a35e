"""Training runs in rl-zoo3's layout: configs, the train/held-back split, environments, callbacks and saving."""

import ast
import importlib.resources
import math
import shutil
import time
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
from sb3_agc.envs.pool import SegmentPool
from sb3_agc.errors import AGCError
from sb3_agc.files import atomic_write
from sb3_agc.sim.assets import resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.segments import Segment, list_segments, read_segment
from sb3_agc.sim.synthetic import synthetic_segments
from sb3_agc.zoo.baselines import (
    AnchorActor,
    HoldActor,
    action_noise,
    check_actor_critic_keys,
    check_baseline_keys,
    check_raw_observations,
    head_start,
    normalize_kwargs,
    normalized,
    policy_class,
    save_normalization,
    saved_normalization,
)
from sb3_agc.zoo.checkpoints import Checkpoints, restore, running_statistics
from sb3_agc.zoo.evaluation import load_saved, training_record
from sb3_agc.zoo.registry import canonical, check_hyperparameters, get_algo, hyperparameters
from sb3_agc.zoo.results import machine as this_machine

# The configs shipped in the package (the checkout's top-level configs/ links to them).
CONFIGS = importlib.resources.files("sb3_agc") / "configs"
# Keys of a config entry that describe the run rather than the algorithm, with their types: rl-zoo3's (whose configs
# write n_timesteps as !!float 1e6), then agc-zoo's evaluation keys, which rl-zoo3 takes as its --eval-freq and
# --eval-episodes flags instead, then the baselines' wrappers and head start (sb3_agc.zoo.baselines). COUNTS are
# counts of at least 1; bc_epochs, actor_warmup, pid_anchor and noise_std are at least 0.
EVAL_KEYS = ("eval_freq", "eval_episodes")
RUN_TYPES: dict[str, Any] = {
    "n_timesteps": float,
    "policy": str,
    "n_envs": int,
    "eval_freq": int,
    "eval_episodes": int,
    "normalize": bool | str | dict,
    "noise_type": str,
    "noise_std": float,
    "bc_epochs": int,
    "bc_segments": int,
    "actor_warmup": int,
    "pid_anchor": float,
    "env_kwargs": dict,
}
RUN_KEYS = tuple(RUN_TYPES)
ENV_OPTIONS = ("warmup_steers",)  # the env_kwargs (rl-zoo3's key) that TinyPhysicsVecEnv takes
COUNTS = ("n_timesteps", "n_envs", "eval_freq", "eval_episodes", "bc_segments")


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
    except (yaml.YAMLError, UnicodeDecodeError) as e:
        raise AGCError(f"{path}: not valid YAML ({e.__class__.__name__})") from None
    if not isinstance(configs, dict) or ENV_ID not in configs:
        raise AGCError(f"{path}: has no {ENV_ID} entry")
    if not isinstance(configs[ENV_ID], dict):
        raise AGCError(f"{path}: its {ENV_ID} entry is not a mapping of hyperparameters to values")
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


def build_kwargs(algo: str, hyperparams: dict[str, Any]) -> dict[str, Any]:
    """Algorithm keyword arguments from a config entry, checked against the algorithm's schema (the run's keys, too):
    rl-zoo3 writes policy_kwargs as a Python expression."""
    kwargs = {k: v for k, v in hyperparams.items() if k not in RUN_KEYS}
    for key in ("policy_kwargs", "search_kwargs"):
        if isinstance(kwargs.get(key), str):
            try:
                kwargs[key] = eval(kwargs[key], {"__builtins__": {}}, {"dict": dict, "nn": th.nn})  # rl-zoo3's convention
            except Exception as e:
                raise AGCError(f"{key}: cannot read {kwargs[key]!r} ({e.__class__.__name__})") from None
    run = {k: v for k, v in hyperparams.items() if k in RUN_KEYS}
    check_hyperparameters(algo, {**run, **kwargs}, RUN_TYPES)
    for key, value in run.items():
        if key in COUNTS and not 1 <= value < math.inf:
            raise AGCError(f"bad hyperparameter: {key} must be a finite count of at least 1, not {value!r}")
        if key in ("bc_epochs", "actor_warmup", "pid_anchor", "noise_std") and not 0 <= value < math.inf:
            raise AGCError(f"bad hyperparameter: {key} must be finite and at least 0, not {value!r}")
    env_kwargs = run.get("env_kwargs", {})
    unknown = set(env_kwargs) - set(ENV_OPTIONS)
    if unknown:
        raise AGCError(f"bad hyperparameter: env_kwargs takes {', '.join(ENV_OPTIONS)}, not {', '.join(sorted(unknown))}")
    if env_kwargs.get("warmup_steers") and "warmup_steers" not in hyperparameters(algo):  # eval must know the observation
        raise AGCError(f"bad hyperparameter: {canonical(algo)} does not save env_kwargs' warmup_steers with its model")
    return kwargs


def split_segments(
    data: Path | None, eval_segs: int | None, synthetic: int, eval_data: Path | None = None
) -> tuple[list[Path | Segment], list[Segment]]:
    """Training segments and held-back evaluation segments.

    With ``eval_data`` (a folder no learner sees) the training segments are all of ``data``'s (or, without data, none),
    plus ``synthetic`` built-in ones, and the held-back ones are the first ``eval_segs`` of ``eval_data`` (all of them
    by default); the two folders may share no file. Without it, with real data the first ``eval_segs`` files (4 by
    default; sorted, as the official evaluation takes them) are held back and the rest, plus ``synthetic`` built-in
    segments, are for training (all of them may be held back when synthetic segments remain to train on). Without any
    data both come from the synthetic generator, with different seeds. Held-back segments are read and checked here.
    """
    sources = resolve_segments(data)
    real = [] if sources and isinstance(sources[0], Segment) else sources
    if eval_data is not None:
        files = list_segments(eval_data)[:eval_segs]
        shared = {p.resolve() for p in files} & {p.resolve() for p in real}
        if shared:
            raise AGCError(
                f"--eval-data {eval_data} shares {len(shared)} segment(s) with the training data ({min(shared).name}, ...)"
            )
        if not real and synthetic == 0:
            raise AGCError("no training segments: give --data or --synthetic N")
        return [*real, *synthetic_segments(synthetic)], [read_segment(path) for path in files]
    eval_segs = eval_segs or 4
    if not real:
        return synthetic_segments(synthetic, seed=0), synthetic_segments(eval_segs, seed=1)
    held_back = [read_segment(path) for path in real[:eval_segs]]  # a segment too short says so, not the count
    if len(real) < eval_segs or (len(real) == eval_segs and synthetic == 0):
        raise AGCError(f"{len(real)} segments cannot hold back {eval_segs} for evaluation and still train")
    return [*real[eval_segs:], *synthetic_segments(synthetic)], held_back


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


class RowBudget(BaseCallback):
    """Stops training at the first callback call at which the run has spent ``max_rows`` training model rows (the
    continued runs' included), so a baseline gets the budget of the row it is compared with, to one env step's rows.

    :param physics: the training environments' model
    :param max_rows: the budget in model rows
    :param offset: rows spent before this run
    """

    def __init__(self, physics: PhysicsModel, max_rows: int, offset: int = 0):
        super().__init__()
        self.physics = physics
        self.max_rows = max_rows
        self.offset = offset
        self.reached = False

    def _on_step(self) -> bool:
        self.reached = self.offset + self.physics.rows >= self.max_rows
        return not self.reached


def carry_curve(folder: Path, steps: int, evaluation: EvalCallback, rows: RecordRows) -> int:
    """Start a continued run's curve with the evaluations beside the model it continues, those up to its ``steps``, so
    that the new run's ``evaluations.npz`` and ``model_rows.npz`` hold the whole curve from step 0 (a ladder continued
    over several runs included); its ``best_model.zip`` stays the best of its own evaluations. Nothing is carried
    without both files, or where their evaluations had another number of episodes than this run's.

    :param folder: the continued model's folder
    :param steps: the continued model's env steps
    :return: how many evaluations were carried
    """
    paths = folder / "evaluations.npz", folder / "model_rows.npz"
    if not all(path.is_file() for path in paths):
        return 0
    try:
        with np.load(paths[0]) as saved, np.load(paths[1]) as counted:
            results, timesteps, lengths = saved["results"], saved["timesteps"], saved["ep_lengths"]
            rows_steps, model_rows = counted["timesteps"], counted["model_rows"]
    except Exception as e:  # cut short, another program's file, or missing a key
        raise AGCError(f"{paths[0]}: cannot carry its curve on ({e.__class__.__name__}: {_first_line(e)})") from None
    keep, kept = timesteps <= steps, rows_steps <= steps
    episodes = results.shape[1] if results.ndim == 2 else None
    if episodes != evaluation.n_eval_episodes or not np.array_equal(timesteps[keep], rows_steps[kept]):
        return 0
    evaluation.evaluations_timesteps = timesteps[keep].tolist()
    evaluation.evaluations_results = results[keep].tolist()
    evaluation.evaluations_length = lengths[keep].tolist()
    rows.steps, rows.rows = rows_steps[kept].tolist(), model_rows[kept].tolist()
    return int(keep.sum())


@dataclass
class Run:
    """One training run's pieces, built before anything is written.

    :param algo: registered algorithm name
    :param hyperparams: the config entry after overrides
    :param folder: where the run writes
    :param trained_agent: a saved model, or a checkpoint, to continue (rl-zoo3's ``-i``)
    :param save_freq: env steps between checkpoints (rl-zoo3's ``--save-freq``); None saves only at the end
    :param max_model_rows: stop once the run has spent this many training model rows (None: at ``n_timesteps``)
    :param args: the command's options, recorded in ``args.yml`` with the budget
    :param rows_before: model rows spent before this run, by the runs it continues (read when it is built)
    :param wall_before: wall seconds likewise
    :param machine: what the run trains on, recorded in ``args.yml``; a continued run's names the earlier runs' too
    """

    algo: str
    hyperparams: dict[str, Any]
    folder: Path
    seed: int
    train_segments: list
    eval_segments: list
    physics: PhysicsModel
    trained_agent: Path | None = None
    save_freq: int | None = None
    max_model_rows: int | None = None
    args: dict[str, Any] = field(default_factory=dict)
    rows_before: int = 0
    wall_before: float = 0.0
    machine: str = field(default_factory=this_machine)
    callbacks: list[BaseCallback] = field(default_factory=list)
    model: BaseAlgorithm | None = None
    kwargs: dict[str, Any] = field(default_factory=dict)
    normalization: dict[str, Any] | None = field(default=None, init=False)
    bc_loss: float | None = field(default=None, init=False)
    carried: int = field(default=0, init=False)
    started: float = field(default=0.0, init=False)

    @property
    def n_timesteps(self) -> int:
        return int(self.hyperparams["n_timesteps"])

    def build(self) -> BaseAlgorithm:
        """The environments, the algorithm, its callbacks and, with ``bc_epochs``, its PID cloning; the hyperparameters
        are checked first, then the run folder is created, and removed again if the algorithm rejects them."""
        self.kwargs = build_kwargs(self.algo, self.hyperparams)
        check_baseline_keys(self.algo, self.hyperparams)
        check_actor_critic_keys(self.algo, self.hyperparams)
        self.normalization = normalize_kwargs(self.hyperparams.get("normalize"), self.kwargs.get("gamma"))
        check_raw_observations(self.hyperparams, self.normalization)
        noise = action_noise(self.hyperparams.get("noise_type"), self.hyperparams.get("noise_std"), 1)
        if noise is not None:
            self.kwargs["action_noise"] = noise
        self.folder.mkdir(parents=True, exist_ok=False)
        try:
            return self._build()
        except BaseException:
            shutil.rmtree(self.folder)
            raise

    def _build(self) -> BaseAlgorithm:
        n_envs = int(self.hyperparams.get("n_envs", 1))
        env_kwargs = dict(self.hyperparams.get("env_kwargs") or {})  # the observation's options, as rl-zoo3's
        env = TinyPhysicsVecEnv(n_envs, model=self.physics, seed=self.seed, segments=self.train_segments, **env_kwargs)
        env = VecMonitor(env, str(self.folder / "0.monitor.csv"))
        if self.normalization is not None:
            env = normalized(env, self.normalization)
            saved = saved_normalization(self.trained_agent) if self.trained_agent is not None else None
            if saved is not None:  # a continued run goes on with its statistics, as rl-zoo3's -i does
                for name, value in running_statistics(saved).items():
                    setattr(env, name, value)
        if self.trained_agent is not None:
            self.model = self._load(env, {k: v for k, v in self.kwargs.items() if k != "policy_kwargs"})
        else:
            try:
                policy = policy_class(self.algo, self.hyperparams.get("policy", "MlpPolicy"))
                self.model = get_algo(self.algo)(policy, env, seed=self.seed, **self.kwargs)
            except (TypeError, ValueError, AssertionError) as e:  # SB3 asserts some of its ranges
                raise AGCError(f"{self.algo}: bad hyperparameter ({_first_line(e)})") from None
        # The evaluation env has its own model instance, so ``physics.rows`` counts training rows only.
        eval_physics = PhysicsModel(self.physics.path)
        n_eval = min(len(self.eval_segments), 16)
        eval_env = TinyPhysicsVecEnv(n_eval, model=eval_physics, seed=self.seed + 1, segments=self.eval_segments, **env_kwargs)
        eval_env = VecMonitor(eval_env)
        if self.normalization is not None:
            eval_env = normalized(eval_env, self.normalization, evaluation=True)
        eval_freq = int(self.hyperparams.get("eval_freq", max(1, self.n_timesteps // 5)))
        # env steps between two callback calls: a search learner's n_workers segments, on each of its Ray actors
        steps_per_call = getattr(self.model, "n_workers", n_envs) * max(1, getattr(self.model, "ray_actors", 0))
        rows = RecordRows(self.physics, self.folder / "model_rows.npz", self.rows_before)
        evaluation = EvalCallback(
            eval_env,
            callback_after_eval=rows,
            n_eval_episodes=int(self.hyperparams.get("eval_episodes", eval_env.num_envs)),
            eval_freq=max(1, eval_freq // steps_per_call),
            best_model_save_path=str(self.folder),
            log_path=str(self.folder),
            deterministic=True,
            verbose=0,
        )
        if self.trained_agent is not None:
            self.carried = carry_curve(Path(self.trained_agent).parent, self.model.num_timesteps, evaluation, rows)
        self.callbacks.append(evaluation)
        if self.save_freq is not None:
            self.callbacks.append(Checkpoints(self.save_freq, self.folder, self.budget, self._record_checkpoint))
        if self.hyperparams.get("actor_warmup"):
            self.callbacks.append(HoldActor(int(self.hyperparams["actor_warmup"])))
        if self.hyperparams.get("pid_anchor"):
            self.callbacks.append(AnchorActor(float(self.hyperparams["pid_anchor"])))
        if self.max_model_rows is not None:
            self.callbacks.append(RowBudget(self.physics, self.max_model_rows, self.rows_before))
        self.started = time.perf_counter()
        epochs = int(self.hyperparams.get("bc_epochs", 0))
        if epochs and self.trained_agent is None:
            count = int(self.hyperparams.get("bc_segments", 16))
            segments = SegmentPool(self.train_segments).sample(np.random.default_rng(self.seed), count)
            batch_size = int(self.kwargs.get("batch_size", 256))
            self.bc_loss = head_start(self.model, self.physics, segments, epochs, batch_size)
        return self.model

    def _load(self, env, kwargs: dict[str, Any]) -> BaseAlgorithm:
        """The saved model to continue (rl-zoo3's ``-i``), on the new env, with the config's hyperparameters except
        the network's shape, which the saved weights fix. A checkpoint continues exactly where it was saved (its
        episode, replay buffer and random states); a final model on fresh episodes, with an empty replay buffer."""
        path = Path(self.trained_agent)
        if path.suffix != ".zip" or not path.is_file():
            raise AGCError(f"{path}: no such saved model (.zip) to continue from")
        try:
            model = load_saved(self.algo, path, env=env, seed=self.seed, device="cpu", force_reset=False, **kwargs)
        except Exception as e:  # a damaged archive, another algorithm's model, or mismatched spaces
            raise AGCError(f"{path}: cannot continue it as {self.algo} ({e.__class__.__name__}: {_first_line(e)})") from None
        budget = restore(model, path)
        if budget is None:
            model._last_obs = None  # fresh episodes, as load's force_reset gives
            budget = training_record(path)  # the run's args.yml beside the model, if any
        # The replayed episode's rows are the checkpoint's, already in its budget.
        self.rows_before = int(budget.get("model_rows", 0)) - self.physics.rows
        self.wall_before = float(budget.get("wall_s", 0.0))
        before = budget.get("machine")
        if before and not before.endswith(self.machine):
            self.machine = f"{before}, then {self.machine}"
        return model

    def budget(self) -> dict[str, Any]:
        """The budget so far, the continued runs' included: env steps, wall seconds, training model rows and the
        machines they were spent on."""
        wall, rows = self.wall_before + time.perf_counter() - self.started, self.rows_before + self.physics.rows
        return {"total_timesteps": self.model.num_timesteps, "wall_s": wall, "model_rows": rows, "machine": self.machine}

    @property
    def stopped_at_budget(self) -> bool:
        """Whether the run ended at its ``max_model_rows`` rather than at ``n_timesteps``."""
        return any(isinstance(c, RowBudget) and c.reached for c in self.callbacks)

    def _record_checkpoint(self, path: Path, budget: dict[str, Any]) -> None:
        save_normalization(self.model, self.folder)
        self.save_meta({**budget, "checkpoint": path.name})

    def save_meta(self, record: dict[str, Any]) -> None:
        """rl-zoo3's ``TinyPhysics-v0/config.yml`` and ``args.yml`` (the options and ``record``), each atomically."""
        meta = self.folder / ENV_ID
        for name, content in (("config.yml", self.hyperparams), ("args.yml", {**self.args, **record})):
            text = yaml.safe_dump({k: _plain(v) for k, v in content.items()})
            atomic_write(meta / name, lambda tmp, text=text: Path(tmp).write_text(text))

    def save(self, **record: Any) -> Path:
        """The model, atomically, and its records with the budget so far and ``record``."""
        path = self.folder / f"{ENV_ID}.zip"
        atomic_write(path, self.model.save)
        save_normalization(self.model, self.folder)
        if self.bc_loss is not None:
            record = {"bc_loss": self.bc_loss, **record}
        self.save_meta({**self.budget(), **record})
        return path


def _plain(value: Any) -> Any:
    return value if isinstance(value, (int, float, str, bool, list, dict, type(None))) else str(value)


def _first_line(error: Exception) -> str:
    return next(iter(str(error).splitlines()), "")
