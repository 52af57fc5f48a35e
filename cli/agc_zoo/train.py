"""``agc-zoo train``: train an algorithm from its config into rl-zoo3's log layout, then score it against the PID."""

import signal
from pathlib import Path
from typing import Annotated

import numpy as np
import typer
from rich.table import Table
from stable_baselines3.common.callbacks import BaseCallback

from agc_zoo.evaluate import DataOption, ModelOption
from agc_zoo.output import check_folder, console, err_console, progress_bar
from sb3_agc.controllers import controller_factory
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.zoo.evaluation import policy_results
from sb3_agc.zoo.registry import canonical
from sb3_agc.zoo.training import Run, build_kwargs, next_run_folder, parse_params, read_config, split_segments


class RichProgress(BaseCallback):
    """A rich progress bar over the run's env steps."""

    def __init__(self, total: int):
        super().__init__()
        self.total = total

    def _on_training_start(self) -> None:
        self.start = self.num_timesteps  # a continued run counts on from its saved steps
        self.bar = progress_bar()
        self.bar.start()
        self.task = self.bar.add_task("training", total=self.total)

    def _on_step(self) -> bool:
        self.bar.update(self.task, completed=min(self.num_timesteps - self.start, self.total))
        return True

    def _on_training_end(self) -> None:
        self.bar.stop()


def params_of(ctx: typer.Context) -> list[str]:
    """The ``key:value`` hyperparameters after ``-params`` (rl-zoo3's flag), the command's only extra arguments."""
    extra = list(ctx.args)
    if extra and extra[0] in ("-params", "--params", "--hyperparams"):
        return extra[1:]
    if extra:
        raise AGCError(f"unexpected argument {extra[0]!r}: hyperparameters go after -params, as key:value")
    return extra


def train_command(
    ctx: typer.Context,
    algo: Annotated[str, typer.Argument(help="AlphaGoControl (agc), AlphaZeroControl (a0c), PPO, SAC or TD3.")],
    n_timesteps: Annotated[int | None, typer.Option("-n", "--n-timesteps", min=1, help="Env steps (default: config).")] = None,
    seed: Annotated[int, typer.Option(help="Seed of the run.")] = 0,
    log_folder: Annotated[Path, typer.Option("--log-folder", "-f", help="Root of the run folders.")] = Path("logs"),
    conf_file: Annotated[
        Path | None,
        typer.Option("--conf-file", "-conf", "-c", help="Config file (rl-zoo3 format), or a shipped one's name."),
    ] = None,
    data: DataOption = None,
    model: ModelOption = None,
    eval_data: Annotated[
        Path | None, typer.Option("--eval-data", help="Held-back evaluation folder (default: the first of --data's).")
    ] = None,
    eval_segs: Annotated[
        int | None, typer.Option(min=1, help="Held-back segments: the first N of --data (4), or of --eval-data (all).")
    ] = None,
    synthetic: Annotated[int, typer.Option(min=0, help="Built-in synthetic segments added to training.")] = 200,
    trained_agent: Annotated[
        Path | None,
        typer.Option("--trained-agent", "-i", help="Continue this saved .zip or checkpoint for N more steps."),
    ] = None,
    save_freq: Annotated[
        int | None,
        typer.Option("--save-freq", min=1, help="Save a checkpoint that -i resumes exactly every N env steps."),
    ] = None,
    max_model_rows: Annotated[
        int | None, typer.Option("--max-model-rows", min=1, help="Stop once training has spent N model rows.")
    ] = None,
) -> None:
    """Train ALGO on TinyPhysics-v0 (extra hyperparameters: -params key:value ...)."""
    check_folder(log_folder)
    extra = params_of(ctx)
    name = canonical(algo)
    hyperparams = {**read_config(name, conf_file), **parse_params(extra)}
    if n_timesteps is not None:
        hyperparams["n_timesteps"] = n_timesteps
    build_kwargs(name, hyperparams)  # refuse a bad hyperparameter before loading anything
    physics = PhysicsModel(resolve_model(model))
    train_segments, eval_segments = split_segments(data, eval_segs, synthetic, eval_data)
    args = {
        "algo": name,
        "n_timesteps": int(hyperparams["n_timesteps"]),
        "seed": seed,
        "conf_file": conf_file,
        "data": data,
        "eval_data": eval_data,
        "eval_segs": len(eval_segments),
        "synthetic": synthetic,
        "params": extra,
        "trained_agent": str(trained_agent) if trained_agent else None,
        "save_freq": save_freq,
        "max_model_rows": max_model_rows,
    }
    folder = next_run_folder(log_folder, name)
    run = Run(
        name, hyperparams, folder, seed, train_segments, eval_segments, physics, trained_agent, save_freq, max_model_rows, args
    )
    learner = run.build()
    carried = f", its curve's {run.carried} evaluations carried" if run.carried else ""
    since = f" (continuing {trained_agent} from step {learner.num_timesteps}{carried})" if trained_agent else ""
    console.print(f"training {name} for {run.n_timesteps} steps into {run.folder}{since}")
    previous = signal.signal(signal.SIGTERM, signal.default_int_handler)  # a kill (preemption) saves as Ctrl-C does
    try:
        callbacks = [*run.callbacks, RichProgress(run.n_timesteps)]
        learner.learn(run.n_timesteps, callback=callbacks, reset_num_timesteps=trained_agent is None)
    except KeyboardInterrupt:
        path = run.save(interrupted_at=learner.num_timesteps)
        err_console.print(f"interrupted: saved {path} after {learner.num_timesteps} steps")
        raise typer.Exit(130) from None
    finally:
        signal.signal(signal.SIGTERM, previous)
    path = run.save(stopped_at_budget=run.stopped_at_budget)
    spent = run.budget()
    budget = f", stopped at --max-model-rows {max_model_rows}" if run.stopped_at_budget else ""
    console.print(f"saved {path} ({spent['wall_s']:.0f} s, {spent['model_rows']} model rows in all{budget})")
    report(learner, physics, eval_segments, name)


def report(learner, physics: PhysicsModel, segments: list, name: str) -> None:
    """The trained policy's cost beside the PID's on the held-back segments."""
    trained = policy_results(learner, physics, segments)
    pid = evaluate(physics, segments, controller_factory("pid"))
    table = Table(title=f"held-back segments ({len(segments)})")
    for column in ("controller", "lataccel_cost", "jerk_cost", "total_cost"):
        table.add_column(column, justify="left" if column == "controller" else "right")
    for label, results in ((f"{name} (policy alone)", trained), ("pid", pid)):
        means = [np.mean([r[k] for r in results]) for k in ("lataccel_cost", "jerk_cost", "total_cost")]
        table.add_row(label, *(f"{m:.3f}" for m in means))
    console.print(table)
