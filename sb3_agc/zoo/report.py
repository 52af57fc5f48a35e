"""A self-contained HTML report comparing controllers, like the official eval.py report: an aggregate table, cost
histograms and sample trajectories. Images are inline PNG data URIs and the style is inline, so the page needs no
network and no other file."""

import base64
import html
import io
from pathlib import Path

import numpy as np

from sb3_agc.zoo.plots import Trace, histogram_figure, save_figure, trajectory_figure
from sb3_agc.zoo.results import COSTS

# What an entry cost and where: its training (blank for what does not train) and this evaluation.
BUDGET = (
    "train env steps",
    "train model rows",
    "train wall s",
    "train machine",
    "eval rows/step",
    "eval s",
    "eval machine",
)
STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", sans-serif; margin: 2em auto; max-width: 1100px; color: #222; }
table { border-collapse: collapse; margin: 1em 0; }
th, td { border: 1px solid #ccc; padding: 4px 10px; text-align: right; }
th:first-child, td:first-child { text-align: left; }
thead { background: #f0f0f0; }
img { max-width: 100%; display: block; margin: 0.5em 0 1.5em; }
.meta { color: #666; font-size: 0.9em; }
"""


def png_data_uri(fig) -> str:
    buffer = io.BytesIO()
    save_figure(fig, buffer)
    return "data:image/png;base64," + base64.b64encode(buffer.getvalue()).decode()


def cell(value) -> str:
    """A table cell: floats to three decimals, nothing for None."""
    return "" if value is None else f"{value:.3f}" if isinstance(value, float) else str(value)


def aggregate(results: dict[str, list[dict]], budgets: dict[str, list]) -> list[list[str]]:
    """One row per controller: segments, each cost's mean and std, then its ``BUDGET`` cells, if any."""
    rows = []
    for label, segments in results.items():
        cells = [label, str(len(segments))]
        for key in COSTS:
            values = np.array([s[key] for s in segments])
            cells.append(f"{values.mean():.3f} ± {values.std():.3f}")
        rows.append(cells + [cell(value) for value in budgets.get(label, [])])
    return rows


def write_report(
    out: Path,
    results: dict[str, list[dict]],
    traces: dict[str, dict[str, Trace]],
    meta: str,
    budgets: dict[str, list] | None = None,
) -> Path:
    """Write the page.

    :param results: controller label -> its per-segment costs (``{"name", "lataccel_cost", ...}``)
    :param traces: sample segment name -> controller label -> its trajectory
    :param meta: one line on what was run (data, segments, command)
    :param budgets: controller label -> its ``BUDGET`` cells (training and evaluation cost, and their machines)
    """
    esc = html.escape
    budgets = budgets or {}
    histograms = png_data_uri(histogram_figure({k: [s["total_cost"] for s in v] for k, v in results.items()}))
    columns = ("controller", "segments", *COSTS, *(BUDGET if budgets else ()))
    header = "".join(f"<th>{esc(c)}</th>" for c in columns)
    body = "".join("<tr>" + "".join(f"<td>{esc(c)}</td>" for c in row) + "</tr>" for row in aggregate(results, budgets))
    parts = [
        "<!DOCTYPE html>",
        '<html lang="en"><head><meta charset="utf-8"><title>sb3-agc report</title>',
        f"<style>{STYLE}</style></head><body>",
        "<h1>Controls Challenge report</h1>",
        f'<p class="meta">{esc(meta)}</p>',
        "<h2>Aggregate costs (mean ± std over segments)</h2>",
        f"<table><thead><tr>{header}</tr></thead><tbody>{body}</tbody></table>",
        "<h2>Total cost per segment</h2>",
        f'<img alt="cost histograms" src="{histograms}">',
        "<h2>Sample trajectories</h2>",
    ]
    for name, by_label in traces.items():
        parts.append(f"<h3>{esc(name)}</h3>")
        parts.append(f'<img alt="trajectories on {esc(name)}" src="{png_data_uri(trajectory_figure(by_label, name))}">')
    parts.append("</body></html>")
    out.parent.mkdir(parents=True, exist_ok=True)
    out.write_text("\n".join(parts) + "\n")
    return out
