"""The ``agc-zoo`` command line: typer commands, with bad input reported in one line."""

import sys

import typer

from agc_zoo import data, plot
from agc_zoo.compare import compare_command
from agc_zoo.evaluate import eval_command
from agc_zoo.export import export_command
from agc_zoo.report import report_command
from agc_zoo.train import train_command
from agc_zoo.tune import tune_command
from sb3_agc.errors import AGCError

app = typer.Typer(help="Expert-guided tree search and SB3 baselines on the Controls Challenge.", no_args_is_help=True)
app.command("eval")(eval_command)
app.command("train", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})(train_command)
app.command("tune", context_settings={"allow_extra_args": True, "ignore_unknown_options": True})(tune_command)
app.command("compare")(compare_command)
app.command("export")(export_command)
app.command("report")(report_command)
app.add_typer(data.app, name="data")
app.add_typer(plot.app, name="plot")


def main() -> None:
    """Entry point: runs the app and turns a user error into one line on stderr and exit status 2."""
    try:
        app()
    except AGCError as e:
        print(f"agc-zoo: error: {e}", file=sys.stderr)
        sys.exit(2)
    except OSError as e:  # a file or folder the checks before the work could not foresee (a full disk, a lost mount)
        where = f"{e.filename}: " if e.filename else ""
        print(f"agc-zoo: error: {where}{e.strerror or e}", file=sys.stderr)
        sys.exit(2)
    except KeyboardInterrupt:
        print("agc-zoo: interrupted", file=sys.stderr)
        sys.exit(130)
