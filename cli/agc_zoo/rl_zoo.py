"""``agc-rl-zoo3``: rl-zoo3's own scripts (``train``, ``enjoy``, the plots) with this package's algorithms registered.

``agc-rl-zoo3 train --algo agc --env TinyPhysics-v0`` is ``rl_zoo3 train`` with AlphaGoControl (``agc``) and
AlphaZeroControl (``a0c``) among its algorithms, in rl-zoo3's layout and with its flags. A TinyPhysics-v0 run that
names no ``--conf-file`` takes the shipped config of its algorithm (rl-zoo3's own hyperparameter files have no
TinyPhysics-v0 entry), less agc-zoo's evaluation keys: rl-zoo3 evaluates by its ``--eval-freq`` and
``--eval-episodes`` flags.
"""

import argparse
import sys
import tempfile
from pathlib import Path

import yaml

from sb3_agc.envs import ENV_ID
from sb3_agc.errors import AGCError
from sb3_agc.zoo.registry import ALGOS, ALIASES, register_rl_zoo3
from sb3_agc.zoo.training import EVAL_KEYS, read_config

SCRIPTS = "train, enjoy, plot_train, plot_from_file or all_plots"


def zoo_config(algo: str, folder: Path) -> Path:
    """``<folder>/<algo>.yml``: the shipped config of ``algo`` in the form rl-zoo3's ``--conf-file`` reads.

    :param algo: an algorithm name or alias
    :param folder: where the file is written
    """
    entry = {k: v for k, v in read_config(algo).items() if k not in EVAL_KEYS}
    path = folder / f"{algo}.yml"
    path.write_text(yaml.safe_dump({ENV_ID: entry}))
    return path


def with_config(argv: list[str], folder: Path) -> list[str]:
    """``argv``, plus ``--conf-file`` for a ``train`` of one of the registered algorithms on TinyPhysics-v0 that
    names no config.

    :param argv: the script's name and its arguments, as given to ``agc-rl-zoo3``
    :param folder: where a config is written
    """
    parser = argparse.ArgumentParser(add_help=False, allow_abbrev=False)
    parser.add_argument("--algo", default="ppo")  # rl-zoo3's defaults
    parser.add_argument("--env", default="CartPole-v1")
    parser.add_argument("-conf", "--conf-file")
    known, _ = parser.parse_known_args(argv[1:])
    ours = {name.lower() for name in [*ALGOS, *ALIASES]}
    if argv[:1] != ["train"] or known.env != ENV_ID or known.conf_file or known.algo not in ours:
        return argv
    return [*argv, "--conf-file", str(zoo_config(known.algo, folder))]


def main() -> None:
    """Entry point: registers the algorithms, then runs the rl-zoo3 script named by the first argument."""
    try:
        if not register_rl_zoo3():
            raise AGCError("rl_zoo3 is not installed: pip install 'sb3-agc[zoo]'")
        if len(sys.argv) < 2:
            raise AGCError(f"name rl-zoo3's script to run first: {SCRIPTS}")
        from rl_zoo3.cli import main as rl_zoo3_main

        with tempfile.TemporaryDirectory() as folder:
            sys.argv = [sys.argv[0], *with_config(sys.argv[1:], Path(folder))]
            rl_zoo3_main()
    except AGCError as e:
        print(f"agc-rl-zoo3: error: {e}", file=sys.stderr)
        sys.exit(2)
