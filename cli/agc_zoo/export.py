"""``agc-zoo export``: a trained model as ONNX, or as a drop-in challenge controller."""

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from agc_zoo.evaluate import ModelOption
from agc_zoo.output import check_folder, check_writable, console
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model
from sb3_agc.zoo.baselines import saved_normalization
from sb3_agc.zoo.evaluation import algo_from_path, load_trained, search_config
from sb3_agc.zoo.export import export_challenge, export_onnx, export_planner
from sb3_agc.zoo.registry import canonical
from sb3_agc.zoo.training import parse_params


class Format(str, Enum):
    onnx = "onnx"
    challenge = "challenge"


def refuse_overwrite(paths: list[Path], force: bool) -> None:
    existing = [str(p) for p in paths if p.exists()]
    if existing and not force:
        raise AGCError(f"{', '.join(existing)}: already exists; pass --force to overwrite")
    for p in paths:
        if p.is_dir():
            raise AGCError(f"{p}: is a folder, not a file to write")


def export_command(
    spec: Annotated[str, typer.Argument(metavar="MODEL.zip|PRESET", help="A trained model, or a search preset.")],
    out: Annotated[Path, typer.Option(help="onnx: the file to write; challenge: the folder to write into.")],
    format: Annotated[Format, typer.Option("--format", help="onnx, or a challenge controller (.py + .onnx).")] = Format.onnx,
    name: Annotated[str | None, typer.Option(help="challenge: the controller's name (default: the algorithm's).")] = None,
    algo: Annotated[str | None, typer.Option(help="The model's algorithm, if its path does not say.")] = None,
    search: Annotated[bool, typer.Option("--search", help="With a .zip: export the search around the policy.")] = False,
    setting: Annotated[list[str] | None, typer.Option("--set", help="A search's settings, as key=value.")] = None,
    model: ModelOption = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing files.")] = False,
) -> None:
    """Write a trained policy's deterministic action for use without torch or this package, or a planner (a preset, or
    a trained policy with --search) as a challenge controller that searches inside update()."""
    config = search_config(spec, parse_params(setting or [], sep="=", what="search setting"), search)
    algo_name = canonical(algo) if algo else algo_from_path(Path(spec)) if spec.endswith(".zip") else None
    normalization = saved_normalization(Path(spec)) if spec.endswith(".zip") else None
    if normalization is not None and normalization.norm_obs:
        raise AGCError(f"{spec}: trained on normalised observations (its vecnormalize.pkl); export does not carry them")
    if config is not None:
        if format is not Format.challenge:
            raise AGCError(f"{spec}: a planner exports as --format challenge only")
        check_folder(out)
        trained = spec.endswith(".zip")
        name = name or (f"{(algo_name or 'policy').lower()}_search" if trained else spec.replace("-", "_"))
        simulator = resolve_model(model)
        copy = out / "tinyphysics.onnx"
        refuse_overwrite([out / f"{name}.py"] + ([out / f"{name}_prior.zip"] if trained else []), force)
        if copy.is_file() and not force and copy.read_bytes() != Path(simulator).read_bytes():
            raise AGCError(f"{copy}: already exists and is another model; pass --force to overwrite")
        policy = None
        if trained:
            load_trained(Path(spec), algo_name)  # refuse a file that is not a model before writing anything
            policy = (canonical(algo_name), Path(spec))
        title = f"The guided search around {Path(spec).name}" if trained else f"The {spec} planner"
        written = export_planner(config, simulator, out, name, title, policy)
    elif format is Format.onnx:
        if out.suffix != ".onnx":
            raise AGCError(f"{out}: the ONNX output should end in .onnx")
        check_writable(out)
        refuse_overwrite([out], force)
        written = [export_onnx(load_trained(Path(spec), algo_name), out)]
    else:
        check_folder(out)
        name = name or (algo_name or "policy").lower()
        refuse_overwrite([out / f"{name}.py", out / f"{name}.onnx", out / f"{name}_warmup.npz"], force)
        written = export_challenge(load_trained(Path(spec), algo_name), out, name, algo_name or "SB3")
    for path in written:
        console.print(f"wrote {path}")
