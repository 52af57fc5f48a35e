"""PNG figures: learning curves against env steps and model rows (the paper's Figs. 2-3), and trajectories (Figs. 4,
6-7). Needs matplotlib (the ``plots`` extra)."""

from collections.abc import Callable
from pathlib import Path
from typing import BinaryIO, NamedTuple

import numpy as np

from sb3_agc.errors import AGCError
from sb3_agc.sim.batch import BatchSim
from sb3_agc.sim.constants import CONTROL_START_IDX, COST_END_IDX
from sb3_agc.sim.model import PhysicsModel
from sb3_agc.sim.rollout import BatchController, rollout
from sb3_agc.sim.segments import Segment, SegmentBatch


def pyplot():
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        raise AGCError("plots need matplotlib: pip install 'sb3-agc[plots]'") from None
    return plt


def parse_levels(items: list[str]) -> dict[str, float]:
    """Reference costs given as ``LABEL=COST`` (the label may hold ``=``), for :func:`learning_curves`."""
    levels = {}
    for item in items:
        label, _, cost = item.rpartition("=")
        try:
            levels[label] = float(cost)
        except ValueError:
            label = ""
        if not label:
            raise AGCError(f"--level {item!r}: give LABEL=COST, e.g. pid=84.85")
    return levels


def learning_curves(runs: dict[str, Path], out: Path, levels: dict[str, float] | None = None) -> Path:
    """Evaluation cost (minus the mean evaluation return) of each run against env steps and against model rows.

    :param runs: label -> run folder holding ``evaluations.npz`` (and ``model_rows.npz`` for the second panel)
    :param levels: label -> a cost drawn as a horizontal line on both panels (the PID's, a teacher's)
    """
    plt = pyplot()
    fig, (by_steps, by_rows) = plt.subplots(1, 2, figsize=(12, 4.5))
    for i, (label, cost) in enumerate((levels or {}).items()):
        for axis in (by_steps, by_rows):
            axis.axhline(cost, color=f"C{7 + i % 3}", linestyle="--", linewidth=1, label=f"{label} ({cost:.2f})")
    for label, folder in runs.items():
        evaluations = Path(folder) / "evaluations.npz"
        if not evaluations.is_file():
            raise AGCError(f"{folder}: no evaluations.npz (is it a run folder?)")
        data = np.load(evaluations)
        cost = -data["results"].mean(axis=1)
        by_steps.plot(data["timesteps"], cost, marker="o", label=label)
        rows_file = Path(folder) / "model_rows.npz"
        if rows_file.is_file():
            rows = np.load(rows_file)
            n = min(len(rows["model_rows"]), len(cost))
            by_rows.plot(rows["model_rows"][:n], cost[:n], marker="o", label=label)
    for axis, xlabel in ((by_steps, "env steps"), (by_rows, "model rows (simulator evaluations, search included)")):
        axis.set_xlabel(xlabel)
        axis.set_ylabel("evaluation total cost")
        axis.set_yscale("log")
        axis.grid(alpha=0.3)
    by_steps.set_xscale("log")  # searched steps (thousands) and model-free steps (millions) on one axis
    handles, labels = by_steps.get_legend_handles_labels()
    columns = min(len(labels), 5)
    fig.legend(handles, labels, loc="lower center", ncol=columns, fontsize=8, frameon=False)
    fig.tight_layout(rect=(0, 0.05 + 0.035 * -(-len(labels) // columns), 1, 1))  # room below for the legend's rows
    save_figure(fig, out)
    return out


class Trace(NamedTuple):
    """One segment's cost window under one controller."""

    target: np.ndarray
    actual: np.ndarray
    action: np.ndarray
    total_cost: float


def trace_of(sim: BatchSim, row: int) -> Trace:
    """Row ``row`` of a finished simulation."""
    window = slice(CONTROL_START_IDX, COST_END_IDX)
    return Trace(
        sim.target_at(window)[row], sim.lataccel[row, window], sim.action[row, window], sim.costs()["total_cost"][row]
    )


def trace(physics: PhysicsModel, segment: Segment, factory: Callable[[BatchSim], BatchController]) -> Trace:
    """Simulate one segment under a controller."""
    sim = BatchSim(physics, SegmentBatch.stack([segment]))
    rollout(sim, factory(sim))
    return trace_of(sim, 0)


def trajectory_figure(traces: dict[str, Trace], name: str):
    """Target, actual lateral acceleration and action over the cost window of one segment, one panel per controller."""
    plt = pyplot()
    fig, axes = plt.subplots(len(traces), 1, figsize=(10, 2.6 * len(traces)), sharex=True, squeeze=False)
    steps = np.arange(CONTROL_START_IDX, COST_END_IDX)
    for axis, (label, t) in zip(axes[:, 0], traces.items(), strict=True):
        axis.plot(steps, t.target, color="tab:blue", label="target")
        axis.plot(steps, t.actual, color="tab:red", label="actual")
        axis.plot(steps, t.action, color="tab:green", alpha=0.7, label="action")
        axis.set_title(f"{label}: total cost {t.total_cost:.1f}", fontsize=10)
        axis.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel(f"step ({name})")
    fig.tight_layout()
    return fig


def histogram_figure(costs: dict[str, np.ndarray]):
    """The distribution of total cost over segments, one panel per controller on shared log-spaced bins."""
    plt = pyplot()
    values = np.concatenate([np.asarray(c, dtype=np.float64) for c in costs.values()])
    lo, hi = max(values.min(), 1e-3), max(values.max(), 1e-3 * 1.01)
    bins = np.geomspace(lo, hi * 1.0001, 25) if hi > lo else 10
    fig, axes = plt.subplots(len(costs), 1, figsize=(8, 2.2 * len(costs)), sharex=True, squeeze=False)
    for axis, (label, c) in zip(axes[:, 0], costs.items(), strict=True):
        axis.hist(np.maximum(c, lo), bins=bins, color="tab:blue", alpha=0.8)
        axis.set_title(f"{label}: mean {np.mean(c):.2f} over {len(c)} segments", fontsize=10)
        axis.set_ylabel("segments")
        axis.set_xscale("log")
        axis.grid(alpha=0.3)
    axes[-1, 0].set_xlabel("total cost")
    fig.tight_layout()
    return fig


def save_figure(fig, out: Path | BinaryIO) -> None:
    """Write a figure as PNG (to a path or a binary stream) and free it."""
    fig.savefig(out, dpi=110, format="png")
    pyplot().close(fig)


def trajectories(
    physics: PhysicsModel, segment: Segment, controllers: dict[str, Callable[[BatchSim], BatchController]], out: Path
) -> Path:
    """The trajectory figure of one segment under each controller, as a PNG file."""
    traces = {label: trace(physics, segment, factory) for label, factory in controllers.items()}
    save_figure(trajectory_figure(traces, segment.name), out)
    return out
