"""What a controller's ratio to the PID on one set of segments says about a set with another mix of segments.

    python bench/set_mix.py --results FILE [--results FILE ...] --data DIR [--data DIR ...] --target DIR
        [--edges 50,80,120,200] [--bootstrap 2000]

The PID's cost varies over segments by two orders of magnitude, and a planner's ratio to it falls as the PID's cost
rises (where the PID is poor there is much to gain; where it is good the sampling noise is most of its cost). A mean
ratio on one set therefore carries over to another set only if the two sets mix hard and easy segments alike.

This bench stratifies segments by the PID's cost (``--edges``), estimates the controller's ratio to the PID in each
stratum from the measured segments (``--results``: ``agc-zoo eval`` files, JSON lines from ``--jsonl`` or the JSON of
``--json``; their segments must lie in the ``--data`` folders) and applies each stratum's ratio to the target set's
PID costs in that stratum (a separate ratio estimator): the controller's expected mean on the target set and its
ratio to the PID there, with a bootstrap standard error over the measured segments. The PID's costs are simulated
here, exactly as ``agc-zoo eval pid`` scores them.
"""

import argparse
import json
from pathlib import Path

import numpy as np
from rich.console import Console
from rich.table import Table

from sb3_agc.controllers import controller_factory
from sb3_agc.errors import AGCError
from sb3_agc.sim.assets import resolve_model
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import evaluate
from sb3_agc.sim.segments import list_segments


def read_costs(path: Path) -> dict[str, float]:
    """Per-segment total costs from an ``agc-zoo eval`` results file (``--jsonl`` or ``--json``)."""
    text = Path(path).read_text()
    try:
        if path.suffix == ".jsonl":
            records = [json.loads(line) for line in text.splitlines() if line.strip()]
            records = [r for r in records if "header" not in r]
        else:
            records = json.loads(text)["segments"]
        return {r["name"]: float(r["total_cost"]) for r in records}
    except (json.JSONDecodeError, KeyError, TypeError) as error:
        raise AGCError(f"{path}: not a results file written by agc-zoo eval ({error})") from None


def parse_edges(text: str) -> np.ndarray:
    """The PID cost bounds between strata, from ``50,80,120``: increasing positive numbers."""
    try:
        edges = np.array([float(e) for e in text.split(",")])
    except ValueError:
        raise AGCError(f"--edges must be numbers separated by commas, not {text!r}") from None
    if not (edges > 0).all() or (np.diff(edges) <= 0).any():
        raise AGCError(f"--edges must be positive and increasing, not {text!r}")
    return edges


def pid_costs(model: PhysicsModel, files: list[Path]) -> dict[str, float]:
    return {r["name"]: r["total_cost"] for r in evaluate(model, files, controller_factory("pid"))}


def stratum_of(pid: np.ndarray, edges: np.ndarray) -> np.ndarray:
    return np.searchsorted(edges, pid, side="right")


def estimate(ctrl: np.ndarray, pid: np.ndarray, strata: np.ndarray, target_sums: np.ndarray, count: int) -> float:
    """The controller's mean over the target: each stratum's measured ratio times the target's PID total there."""
    total = 0.0
    for s, pid_sum in enumerate(target_sums):
        if pid_sum > 0:
            inside = strata == s
            total += ctrl[inside].sum() / pid[inside].sum() * pid_sum
    return total / count


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--results", action="append", required=True, type=Path)
    parser.add_argument("--data", action="append", required=True, type=Path, help="a folder holding measured segments")
    parser.add_argument("--target", required=True, type=Path, help="the folder of the set to carry the ratio to")
    parser.add_argument("--model")
    parser.add_argument("--edges", default="50,80,120,200", help="PID cost bounds between strata")
    parser.add_argument("--bootstrap", type=int, default=2000)
    args = parser.parse_args()
    console = Console()
    try:
        edges = parse_edges(args.edges)
        measured: dict[str, float] = {}
        for path in args.results:
            measured.update(read_costs(path))
        files = {f.name: f for folder in args.data for f in list_segments(folder)}
        missing = sorted(set(measured) - set(files))
        if missing:
            raise AGCError(f"measured segments not in any --data folder: {', '.join(missing[:5])}")
        model = PhysicsModel(resolve_model(args.model))
        target = list_segments(args.target)
    except (AGCError, ValueError, OSError) as error:
        raise SystemExit(f"error: {error}") from None
    names = sorted(measured)
    pid = pid_costs(model, list(({f.name: f for f in target} | {n: files[n] for n in names}).values()))  # each once
    pid_m, ctrl = np.array([pid[n] for n in names]), np.array([measured[n] for n in names])
    pid_t = np.array([pid[f.name] for f in target])
    strata_m, strata_t = stratum_of(pid_m, edges), stratum_of(pid_t, edges)
    sums_t = np.bincount(strata_t, weights=pid_t, minlength=len(edges) + 1)
    empty = [s for s in range(len(edges) + 1) if sums_t[s] > 0 and not (strata_m == s).any()]
    if empty:
        raise SystemExit(f"error: no measured segment in PID stratum {empty[0]} that the target holds: widen --edges")

    bounds = np.concatenate([[0.0], edges, [np.inf]])
    table = Table(title=f"ratio to the PID by the PID's cost: {len(names)} measured segments, target {args.target}")
    for column in ("PID cost", "measured", "PID mean", "controller mean", "ratio", "target", "target PID mean"):
        table.add_column(column, justify="right")
    for s in range(len(edges) + 1):
        inside, aim = strata_m == s, strata_t == s
        if not inside.any() and not aim.any():
            continue
        ratio = ctrl[inside].sum() / pid_m[inside].sum() if inside.any() else np.nan
        table.add_row(
            f"{bounds[s]:g}-{bounds[s + 1]:g}",
            str(inside.sum()),
            f"{pid_m[inside].mean():.2f}" if inside.any() else "",
            f"{ctrl[inside].mean():.2f}" if inside.any() else "",
            f"{ratio:.3f}",
            str(aim.sum()),
            f"{pid_t[aim].mean():.2f}" if aim.any() else "",
        )
    console.print(table)

    mean = estimate(ctrl, pid_m, strata_m, sums_t, len(pid_t))
    rng = np.random.default_rng(0)
    draws = []
    for _ in range(args.bootstrap):  # resample the measured segments within each stratum
        pick = np.concatenate([rng.choice(np.flatnonzero(strata_m == s), (strata_m == s).sum()) for s in np.unique(strata_m)])
        draws.append(estimate(ctrl[pick], pid_m[pick], strata_m[pick], sums_t, len(pid_t)))
    sd = float(np.std(draws))
    console.print(
        f"measured: controller {ctrl.mean():.2f}, PID {pid_m.mean():.2f}, ratio {ctrl.sum() / pid_m.sum():.3f}\n"
        f"target ({len(pid_t)} segments): PID {pid_t.mean():.2f}; controller estimated {mean:.2f} ± {sd:.2f}, "
        f"ratio {mean / pid_t.mean():.3f} ± {sd / pid_t.mean():.3f}"
    )


if __name__ == "__main__":
    main()
