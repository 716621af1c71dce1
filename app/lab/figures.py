"""Plots of the reproduced figures in the paper's style (needs the ``plots`` extra: matplotlib).

Average delay against q or f, one line per controller with markers, the 95 % confidence
interval of each point as a shaded band; Fig. 5 in two panels like the paper's (a: low and
medium flow volumes q < 432 veh/h, b: high flow volumes q ≥ 432 veh/h), each with its own
delay scale. matplotlib's object API is used (no pyplot state), with the Agg canvas, so it
runs headless and in threads.
"""

from __future__ import annotations

import textwrap
from pathlib import Path
from typing import Mapping, Sequence

from app.lab.designs import FigureDesign

HIGH_FLOW_Q = 432.0  # paper §5.3: "in case of high flow volumes (q ≥ 432 vehs/h)"

STYLE = {  # controller → (label, marker, line style, colour)
    "sotl": ("SOTL", "s", ":", "#7f7f7f"),
    "soc": ("SOC", "o", "--", "#1f77b4"),
    "soc2": ("SOC$_2$", "^", "-.", "#2ca02c"),
    "socm": ("SOC$_M$", "v", "-", "#ff7f0e"),
    "soc2m": ("SOC$_{2M}$", "D", "-", "#d62728"),
}


def _series(points: Sequence[Mapping], design: FigureDesign, controller: str, keep) -> tuple:
    xs, means, los, his = [], [], [], []
    for p in points:
        if p["values"]["controller"] != controller or p["mean"] is None:
            continue
        x = p["values"][design.axis]
        if not keep(x):
            continue
        xs.append(100 * x if design.axis == "slow_fraction" else x)
        means.append(p["mean"])
        los.append(p["ci_lo"] if p["ci_lo"] is not None else p["mean"])
        his.append(p["ci_hi"] if p["ci_hi"] is not None else p["mean"])
    return xs, means, los, his


def plot_figure(design: FigureDesign, points: Sequence[Mapping], path: str | Path, caption: str) -> Path:
    """Write the PNG of one figure from :func:`core.stats.summarize_points` entries.

    ``caption`` (command, runs per point, hours per run) is printed under the plot and stored
    in the PNG's Description metadata.
    """
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    if design.axis == "q":
        panels = [("a) low and medium flow volumes", lambda q: q < HIGH_FLOW_Q),
                  ("b) high flow volumes", lambda q: q >= HIGH_FLOW_Q)] if design.number == 5 else [
                  ("", lambda q: True)]
        xlabel = "traffic flow volume q [veh/h]"
    else:
        panels = [("", lambda f: True)]
        xlabel = "percentage of slow vehicles f [%]"
    fig = Figure(figsize=(6.4 if len(panels) == 1 else 5.2 * len(panels), 4.6), dpi=120)
    FigureCanvasAgg(fig)
    axes = fig.subplots(1, len(panels), squeeze=False)[0]
    for ax, (title, keep) in zip(axes, panels):
        for controller in design.controllers:
            label, marker, line, colour = STYLE.get(controller, (controller, "x", "-", None))
            xs, means, los, his = _series(points, design, controller, keep)
            if not xs:
                continue
            ax.plot(xs, means, marker=marker, linestyle=line, color=colour, label=label, markersize=4.5,
                    linewidth=1.3, markerfacecolor="white" if controller in ("sotl", "soc") else colour)
            if any(lo != hi for lo, hi in zip(los, his)):
                ax.fill_between(xs, los, his, color=colour, alpha=0.15, linewidth=0)
        ax.set_xlabel(xlabel)
        ax.set_ylabel("average delay [s]")
        if title:
            ax.set_title(title, fontsize=10)
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.set_ylim(bottom=0)
        ax.legend(fontsize=8, frameon=False)
    heading = f"Fig. {design.number}. {design.title}" if design.number > 0 else design.title  # 0: not a paper figure
    title = textwrap.fill(heading, width=62 * len(panels))
    fig.suptitle(title, fontsize=10.5)
    fig.text(0.01, 0.01, caption, fontsize=8, color="#555555", ha="left", va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.07, 1, 0.93 if "\n" in title else 0.95))
    path = Path(path)
    fig.savefig(path, format="png", metadata={"Title": heading, "Description": caption})
    return path
