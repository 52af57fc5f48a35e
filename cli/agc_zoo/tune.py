"""``agc-zoo tune``: a short Optuna search over a baseline's hyperparameters, on training segments only."""

import shlex
import sys
from pathlib import Path
from typing import Annotated

import typer

from agc_zoo.evaluate import DataOption, ModelOption
from agc_zoo.output import check_folder, console
from agc_zoo.train import params_of
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model
from sb3_agc.zoo.registry import canonical
from sb3_agc.zoo.training import build_kwargs, parse_params, read_config, split_segments


def tune_command(
    ctx: typer.Context,
    algo: Annotated[str, typer.Argument(help="PPO, SAC or TD3.")],
    conf_file: Annotated[
        Path | None,
        typer.Option("--conf-file", "-conf", "-c", help="Config to start from (rl-zoo3 format), or a shipped one's name."),
    ] = None,
    data: DataOption = None,
    model: ModelOption = None,
    tune_segs: Annotated[
        int, typer.Option("--tune-segs", min=1, help="The first N segments of --data score the trials; the rest train.")
    ] = 16,
    synthetic: Annotated[int, typer.Option(min=0, help="Built-in synthetic segments added to training.")] = 0,
    n_trials: Annotated[int, typer.Option("--n-trials", min=1, help="Finished trials the study ends with.")] = 8,
    max_model_rows: Annotated[
        int, typer.Option("--max-model-rows", min=1, help="Each trial's budget in model rows.")
    ] = 240000,
    seed: Annotated[int, typer.Option(help="Seed of every trial and of the sampler.")] = 0,
    out: Annotated[Path, typer.Option(help="The study's folder (resumed if it holds one).")] = Path("logs/tune"),
) -> None:
    """Tune ALGO's config on --data's segments: each trial trains within --max-model-rows and is scored on the first
    --tune-segs segments, which it never trains on (fixed hyperparameters: -params key:value ...)."""
    extra = params_of(ctx)
    check_folder(out)
    try:  # optuna comes with the zoo extra, which the rest of agc-zoo does without
        from sb3_agc.zoo.tuning import Tuning, write_results
    except ModuleNotFoundError as e:
        if e.name != "optuna":
            raise
        raise AGCError("agc-zoo tune needs optuna: pip install 'sb3-agc[zoo]'") from None
    name = canonical(algo)
    hyperparams = {**read_config(name, conf_file), **parse_params(extra)}
    build_kwargs(name, hyperparams)  # refuse a bad hyperparameter before anything runs
    train_segments, tune_segments = split_segments(data, tune_segs, synthetic)
    tuning = Tuning(name, hyperparams, out, train_segments, tune_segments, resolve_model(model), max_model_rows, seed)
    command = "agc-zoo " + shlex.join(sys.argv[1:]) if sys.argv[1:] else "agc-zoo tune"

    def on_trial(study, trial) -> None:
        console.print(f"trial {trial.number}: {trial.state.name.lower()}, total cost {trial.value}, {trial.params}")
        write_results(study, tuning, command)

    study = tuning.optimize(n_trials, on_trial)
    table, best = write_results(study, tuning, command)
    console.print(f"wrote {table}" + (f" and {best}" if best else " (no trial finished)"))
