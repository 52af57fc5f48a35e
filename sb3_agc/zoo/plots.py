"""PNG figures: learning curves against env steps and model rows (the paper's Figs. 2-3), and trajectories (Figs. 4,
6-7). Needs matplotlib (the ``plots`` extra)."""

from collections.abc import Callable
from pathlib import Path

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


def learning_curves(runs: dict[str, Path], out: Path) -> Path:
    """Evaluation cost (minus the mean evaluation return) of each run against env steps and against model rows.

    :param runs: label -> run folder holding ``evaluations.npz`` (and ``model_rows.npz`` for the second panel)
    """
    plt = pyplot()
    fig, (by_steps, by_rows) = plt.subplots(1, 2, figsize=(11, 4))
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
        axis.legend()
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out


def trajectories(
    physics: PhysicsModel, segment: Segment, controllers: dict[str, Callable[[BatchSim], BatchController]], out: Path
) -> Path:
    """Target, actual lateral acceleration and action over the cost window of one segment, one panel per controller."""
    plt = pyplot()
    fig, axes = plt.subplots(len(controllers), 1, figsize=(10, 2.6 * len(controllers)), sharex=True, squeeze=False)
    steps = np.arange(CONTROL_START_IDX, COST_END_IDX)
    for axis, (label, factory) in zip(axes[:, 0], controllers.items(), strict=True):
        sim = BatchSim(physics, SegmentBatch.stack([segment]))
        rollout(sim, factory(sim))
        cost = sim.costs()["total_cost"][0]
        axis.plot(steps, sim.target_at(slice(CONTROL_START_IDX, COST_END_IDX))[0], color="tab:blue", label="target")
        axis.plot(steps, sim.lataccel[0, CONTROL_START_IDX:COST_END_IDX], color="tab:red", label="actual")
        axis.plot(steps, sim.action[0, CONTROL_START_IDX:COST_END_IDX], color="tab:green", alpha=0.7, label="action")
        axis.set_title(f"{label}: total cost {cost:.1f}", fontsize=10)
        axis.grid(alpha=0.3)
    axes[0, 0].legend(loc="upper right", fontsize=8)
    axes[-1, 0].set_xlabel(f"step ({segment.name})")
    fig.tight_layout()
    fig.savefig(out, dpi=110)
    plt.close(fig)
    return out
