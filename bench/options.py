"""The options that the planner benches share: where the segments and the model are, and which method with which
search settings (``--set key=value``, repeatable)."""

import argparse
import sys
from pathlib import Path

from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model, resolve_segments
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.zoo.training import parse_params


def planner_parser(doc: str, method: str) -> argparse.ArgumentParser:
    """A parser with ``--data``, ``--model``, ``--num-segs`` (4), ``--method`` (``method``) and ``--set``."""
    parser = argparse.ArgumentParser(description=doc, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--data")
    parser.add_argument("--model")
    parser.add_argument("--num-segs", type=int, default=4)
    parser.add_argument("--method", default=method)
    parser.add_argument("--set", action="append", default=[], help="a search setting, key=value")
    return parser


def resolve(args: argparse.Namespace) -> tuple[PhysicsModel, list, dict]:
    """The model, the segments and the search settings that ``args`` name; a bad one ends the bench with one line."""
    try:
        settings = parse_params(args.set, sep="=", what="search setting")
        return PhysicsModel(resolve_model(args.model)), resolve_segments(args.data, args.num_segs), settings
    except AGCError as error:
        sys.exit(f"{Path(sys.argv[0]).stem}: {error}")
