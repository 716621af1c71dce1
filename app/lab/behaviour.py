"""How the controllers behave at each point of a figure: the numbers behind ``summary.md``'s
"How the controllers behave" tables and the ablation's behaviour tables.

Per (axis value, controller) of a figure, from :func:`core.stats.summarize_points`: the mean
average delay, switches per intersection-hour, share of time in setup and vehicles not
generated over the point's runs, the number of runs, and how many of them gridlocked
(``gridlock_s`` defined).
"""

from __future__ import annotations

from typing import Mapping, Sequence

from app.lab.designs import PAPER_FIGURES, FigureDesign
from core.stats import summarize_points

MEASURES = {"delay": "avg_delay_s", "switches": "switches_per_intersection_h", "setup": "setup_share",
            "not_generated": "vehicles_not_generated"}


def behaviour(rows: Sequence[Mapping], design: FigureDesign) -> dict:
    """``{(axis value, controller): {"delay", "switches", "setup", "not_generated", "n",
    "gridlocked"}}`` over the rows of one figure."""
    out: dict = {}
    for key, measure in {**MEASURES, "gridlocked": "gridlock_s"}.items():
        for p in summarize_points(rows, measure=measure):
            entry = out.setdefault((p["values"][design.axis], p["values"]["controller"]), {})
            entry["n"] = p["n"] + p["n_missing"]
            entry[key] = p["n"] if key == "gridlocked" else p["mean"]  # gridlock_s is defined only for a lock
    return out


def behaviour_markdown(rows_by_fig: Mapping[int, Sequence[Mapping]]) -> list[str]:
    """Why the curves differ: per figure, axis value and controller, the mean switches per
    intersection-hour, share of time in setup (all red) and the runs that gridlocked."""
    out = ["## How the controllers behave", "",
           "Per point: mean switches per intersection-hour · share of time in setup (all red) over the runs; "
           "⚠ k = runs with a gridlock (no vehicle moved for 300 s while vehicles were in the network, "
           "`gridlock_s`). A switch costs τ = 5 s of all red, so 360 switches per hour is half the time in setup.",
           ""]
    for number, rows in sorted(rows_by_fig.items()):
        design = PAPER_FIGURES[number]
        table = behaviour(rows, design)
        label = "q [veh/h]" if design.axis == "q" else "f [%]"
        out += [f"### Fig. {number} ({design.detection.upper()})", "",
                f"| {label} | " + " | ".join(design.controllers) + " |", "|---|" + "---|" * len(design.controllers)]
        for x in design.axis_values:
            cells = []
            for c in design.controllers:
                b = table.get((x, c))
                if b is None or b["switches"] is None or b["setup"] is None:
                    cells.append("n/a")
                    continue
                cell = f"{b['switches']:.0f} · {100 * b['setup']:.0f} %"
                if b["gridlocked"]:
                    cell += f" ⚠ {b['gridlocked']}"
                cells.append(cell)
            xs = f"{x:g}" if design.axis == "q" else f"{100 * x:g}"
            out.append(f"| {xs} | " + " | ".join(cells) + " |")
        out.append("")
    return out


__all__ = ["behaviour", "behaviour_markdown"]
