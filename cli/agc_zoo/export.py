"""``agc-zoo export``: a trained model as ONNX, or as a drop-in challenge controller."""

from enum import Enum
from pathlib import Path
from typing import Annotated

import typer

from agc_zoo.output import console
from sb3_agc.errors import AGCError
from sb3_agc.zoo.evaluation import algo_from_path, load_trained
from sb3_agc.zoo.export import export_challenge, export_onnx
from sb3_agc.zoo.registry import canonical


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
    model_zip: Annotated[Path, typer.Argument(metavar="MODEL.zip", help="A trained model.")],
    out: Annotated[Path, typer.Option(help="onnx: the file to write; challenge: the folder to write into.")],
    format: Annotated[Format, typer.Option("--format", help="onnx, or a challenge controller (.py + .onnx).")] = Format.onnx,
    name: Annotated[str | None, typer.Option(help="challenge: the controller's name (default: the algorithm's).")] = None,
    algo: Annotated[str | None, typer.Option(help="The model's algorithm, if its path does not say.")] = None,
    force: Annotated[bool, typer.Option(help="Overwrite existing files.")] = False,
) -> None:
    """Write a trained policy's deterministic action for use without torch or this package."""
    algo_name = canonical(algo) if algo else algo_from_path(model_zip)
    if format is Format.onnx:
        if out.suffix != ".onnx":
            raise AGCError(f"{out}: the ONNX output should end in .onnx")
        refuse_overwrite([out], force)
        written = [export_onnx(load_trained(model_zip, algo_name), out)]
    else:
        if out.exists() and not out.is_dir():
            raise AGCError(f"{out}: is a file; challenge export writes into a folder")
        name = name or (algo_name or "policy").lower()
        refuse_overwrite([out / f"{name}.py", out / f"{name}.onnx"], force)
        written = list(export_challenge(load_trained(model_zip, algo_name), out, name, algo_name or "SB3"))
    for path in written:
        console.print(f"wrote {path}")
