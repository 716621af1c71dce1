"""``socsim reproduce --figure turns``: an experiment beyond the paper (issue 16).

Average delay against q with turning traffic (20 % left, 10 % right at every intersection,
f = 20 % slow vehicles), one lane per approach shared by every movement, under the stage sets
``protected-lefts`` (4 stages) and ``lead-lefts`` (3 stages, the paper's Fig. 2 case), for
every controller, RVD and VSN (fixed time and max-pressure read no detection: they run once);
and the same demand with a left-turn pocket of ``POCKET_CELLS`` on every approach, for every
controller that runs pockets (all of them), under the same detections.
The runs go to ``<out>/turns-runs.jsonl`` (resumable), the points to ``turns.csv`` (mean, sd,
95 % Student-t interval, and how many runs locked the grid), the plot to ``turns.png`` (one
panel per stage set and detection) and the tables to ``turns-summary.md``.

``readings`` (issue 28): ``physical``, the default, leaves them to the defaults rule
(:mod:`core.readings`: beyond the paper's network, ``keep_clear = room``, ``empty_stage =
leave``, ``pocket_queues = coupled``, max-pressure's ``variant = capacity``) and writes
``turns-runs.jsonl``, ``turns.csv``, ``.png`` and ``turns-summary.md``; ``paper`` runs every point
with the paper's readings set (:func:`core.config.paper_readings`: ``cell``, ``hold``,
``apart``, ``varaiya``), the design as it was committed on 2026-12-18 (the same run keys), now
the ablation of those readings, into ``turns-paper-*``, so that the two designs' stores never
mix.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Callable, Mapping, Optional, Sequence

from app.lab.executors import Executor, ProcessExecutor, SerialExecutor
from app.lab.figures import STYLE
from app.lab.reproduce import Provenance, csv_start, seed_text
from app.lab.store import JsonlStore
from app.lab.sweep import plan_runs, progress_bar, run_sweep
from core.config import ConfigError, Scenario, paper_readings
from core.controllers import registry
from core.run import RunSpec, scenario_key
from core.stats import summarize_points

TURNS_Q = (60.0, 120.0, 180.0, 240.0, 300.0, 360.0)
TURNS_STAGES = ("protected-lefts", "lead-lefts")
TURN_SHARES = {"turn_left": 0.2, "turn_right": 0.1}
TURNS_RUNS = 30
POCKET_CELLS = 8   # the design's pocket variant: an 8-cell (60 m) left-turn pocket on every approach
TITLE = "Average delay vs. flow volume with turning traffic (20 % left, 10 % right, f = 20 %)"
CSV_COLUMNS = ["stages", "detection", "controller", "pocket_cells", "q_veh_h", "n", "mean_delay_s", "sd_delay_s",
               "ci95_lo_s", "ci95_hi_s", "runs_locked", "mean_completed_share", "switches_per_intersection_h", "seeds"]
TURN_STYLE = {**STYLE, "fixed": ("fixed", "x", "-", "#17becf"), "maxpressure": ("max-pressure", "P", "--", "#9467bd")}
READINGS = ("paper", "physical")   # the design's readings: set to the paper's, or left to the defaults rule
#: The agents' ``in_min_green`` per readings: ``decide`` (Algorithm 1 as written), as both designs'
#: runs were stored before ``skip`` became the default (issue 27). The traffic is the same under
#: both (tests/core/test_agents.py), so every number the design publishes is too; only the per-run
#: decision counts in the stores (``decisions``, ``uncertain_decision_share``) depend on it.
IN_MIN_GREEN = {"paper": "decide", "physical": "decide"}


def detections(controller: str) -> tuple:
    """The detections a controller is run under: both if it reads detection, else RVD only."""
    return ("rvd", "vsn") if registry.get(controller).uses_detection else ("rvd",)


def pocket_controllers() -> list[str]:
    """The controllers that run grids with left-turn pockets (the design's pocket variant)."""
    return [c for c in registry.names() if registry.get(c).pockets]


def plan_turns(runs: int, grid=(4, 4), duration_s: int = 10800, seed: int = 1, readings: str = "physical") -> list[RunSpec]:
    """Every run of the design: stage set × detection × q × controller, ``runs`` seeds each
    (the same seeds for every point: common random numbers); and, per stage set, the
    controllers that run pockets with a ``POCKET_CELLS`` pocket on every approach. With
    ``readings = "physical"`` (the default) every run's readings are the defaults rule's, with
    ``"paper"`` they are set to the paper's (the design committed before issue 28; module docstring)."""
    if readings not in READINGS:
        raise ConfigError("readings", f"must be one of {', '.join(READINGS)} (got {readings!r})")
    specs: list[RunSpec] = []

    def add(base, vary):
        offset = len({s.point for s in specs})
        specs.extend(dataclasses.replace(s, point=s.point + offset) for s in plan_runs(base, vary, runs))

    for stages in TURNS_STAGES:
        for detection in ("rvd", "vsn"):
            controllers = [c for c in registry.names() if detection in detections(c)]
            base = Scenario(grid=grid, duration_s=duration_s, seed=seed, slow_fraction=0.2, stages=stages,
                            detection=detection, **TURN_SHARES)
            add(base, {"stages": [stages], "detection": [detection], "q": list(TURNS_Q), "controller": controllers})
    for stages in TURNS_STAGES:
        base = Scenario(grid=grid, duration_s=duration_s, seed=seed, slow_fraction=0.2, stages=stages,
                        pocket_cells=POCKET_CELLS, **TURN_SHARES)
        add(base, {"stages": [stages], "detection": ["rvd"], "pocket_cells": [POCKET_CELLS], "q": list(TURNS_Q),
                   "controller": pocket_controllers()})
    for stages in TURNS_STAGES:  # the pocket variant under VSN (after the RVD one: its points keep their ids)
        base = Scenario(grid=grid, duration_s=duration_s, seed=seed, slow_fraction=0.2, stages=stages,
                        detection="vsn", pocket_cells=POCKET_CELLS, **TURN_SHARES)
        add(base, {"stages": [stages], "detection": ["vsn"], "pocket_cells": [POCKET_CELLS], "q": list(TURNS_Q),
                   "controller": [c for c in pocket_controllers() if "vsn" in detections(c)]})
    specs = [with_paper_readings(s) for s in specs] if readings == "paper" else specs
    return [with_params(s, in_min_green=IN_MIN_GREEN[readings]) for s in specs]


def with_params(spec: RunSpec, **params) -> RunSpec:
    """``spec`` with these controller parameters set where its controller declares them, and its
    key recomputed."""
    declared = {p.name for p in registry.get(spec.scenario["controller"]).params}
    params = {k: v for k, v in params.items() if k in declared}
    if not params:
        return spec
    scenario = {**spec.scenario, "controller_params": {**spec.scenario["controller_params"], **params}}
    scenario = Scenario.from_dict(scenario).to_dict()
    return dataclasses.replace(spec, scenario=scenario, key=scenario_key(scenario))


def with_paper_readings(spec: RunSpec) -> RunSpec:
    """``spec`` with its readings set to the paper's (:func:`core.config.paper_readings`) and
    its key recomputed (the key of the run stored before the defaults rule: the paper's values
    are the key-neutral ones)."""
    scenario = paper_readings(Scenario.from_dict(spec.scenario)).to_dict()
    return dataclasses.replace(spec, scenario=scenario, key=scenario_key(scenario))


def file_prefix(readings: str) -> str:
    """The design's file names: ``turns`` (the defaults rule's readings) or ``turns-paper`` (the
    paper's readings set: the ablation of the readings the design ran with before issue 28)."""
    return "turns" if readings == "physical" else "turns-paper"


def variants() -> list[tuple[str, int]]:
    """The design's rows: every controller on the shared lane, then the pocket variant."""
    return [(c, 0) for c in registry.names()] + [(c, POCKET_CELLS) for c in pocket_controllers()]


def variant_label(controller: str, pockets: int) -> str:
    return f"{controller}, {pockets}-cell pockets" if pockets else controller


def reproduce_turns(runs: int, hours: float, out: str | Path, *, grid=(4, 4), seed: int = 1,
                    workers: Optional[int] = None, progress: bool = True, command: str = "",
                    executor: Optional[Executor] = None, log: Callable[[str], None] = lambda text: None,
                    readings: str = "physical") -> dict:
    """Run the design (resuming what ``<out>/<prefix>-runs.jsonl`` holds; :func:`file_prefix`),
    write the CSV, PNG and summary; return their paths."""
    if not (isinstance(hours, (int, float)) and hours > 0):
        raise ConfigError("hours", f"must be > 0 (got {hours!r})")
    duration_s = max(1, round(hours * 3600))
    prov = Provenance(command=command, runs=runs, hours=hours, grid=tuple(grid), seed=seed)
    specs = plan_turns(runs, grid=grid, duration_s=duration_s, seed=seed, readings=readings)
    prefix = file_prefix(readings)
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    store = JsonlStore(out / f"{prefix}-runs.jsonl", header=prov.header())
    left = len(specs) - len(store.done_keys() & {s.key for s in specs})
    log(f"turns: {len({s.point for s in specs})} points × {runs} runs = {len(specs)} runs, {left} to go")
    own = executor is None
    if own:
        executor = SerialExecutor() if workers == 1 or left <= 1 else ProcessExecutor(workers)
    try:
        rows = run_sweep(specs, store, executor, progress=progress_bar("turns") if progress else False)
    finally:
        if own:
            executor.close()
    points = point_table(rows)
    paths = {"runs": out / f"{prefix}-runs.jsonl", "csv": out / f"{prefix}.csv", "png": out / f"{prefix}.png",
             "summary": out / f"{prefix}-summary.md"}
    paths["csv"].write_text(turns_csv(points, prov))
    plot_turns(points, paths["png"], caption="  ·  ".join(prov.lines()))
    paths["summary"].write_text(turns_markdown(points, prov, readings))
    return {k: str(v) for k, v in paths.items()}


def point_table(rows: Sequence[Mapping]) -> list[dict]:
    """:func:`core.stats.summarize_points` of the delay, with each point's locked runs
    (``gridlock_s`` set), mean share of generated vehicles completed and mean switches per
    intersection-hour."""
    extra: dict[tuple, list] = {}
    for row in rows:
        v, m = row["values"], row["measures"]
        key = (v["stages"], v["detection"], v["controller"], v.get("pocket_cells", 0), float(v["q"]))
        share = m["vehicles_completed"] / m["vehicles_generated"] if m["vehicles_generated"] else 1.0
        extra.setdefault(key, []).append((m["gridlock_s"] is not None, share, m["switches_per_intersection_h"]))
    points = summarize_points(rows)
    for p in points:
        v = p["values"]
        runs = extra[(v["stages"], v["detection"], v["controller"], v.get("pocket_cells", 0), float(v["q"]))]
        p["locked"] = sum(1 for locked, _, _ in runs if locked)
        p["completed_share"] = sum(share for _, share, _ in runs) / len(runs)
        p["switches_h"] = sum(switches for _, _, switches in runs) / len(runs)
    return points


def turns_csv(points: Sequence[Mapping], prov: Provenance) -> str:
    buf, writer = csv_start(f"turns. {TITLE}", prov, CSV_COLUMNS)
    for p in points:
        v = p["values"]
        writer.writerow([v["stages"], v["detection"], v["controller"], v.get("pocket_cells", 0), f"{v['q']:g}",
                         p["n"],
                         *("" if p[k] is None else f"{p[k]:.6g}" for k in ("mean", "sd", "ci_lo", "ci_hi")),
                         p["locked"], f"{p['completed_share']:.4f}", f"{p['switches_h']:.4g}",
                         seed_text(p["seeds"])])
    return buf.getvalue()


def _panels():
    return [(stages, detection) for stages in TURNS_STAGES for detection in ("rvd", "vsn")]


def plot_turns(points: Sequence[Mapping], path: str | Path, caption: str) -> Path:
    """One panel per stage set × detection, one line per controller (95 % band shaded)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    fig = Figure(figsize=(10.4, 8.4), dpi=120)
    FigureCanvasAgg(fig)
    axes = fig.subplots(2, 2, squeeze=False)
    for ax, (stages, detection) in zip(axes.flat, _panels()):
        for controller, pockets in variants():
            label, marker, line, colour = TURN_STYLE.get(controller, (controller, "x", "-", None))
            if pockets:
                label, marker, line = variant_label(label, pockets), "o", ":"
            sel = [p for p in points if p["values"]["stages"] == stages and p["values"]["controller"] == controller
                   and p["values"]["detection"] == (detection if detection in detections(controller) else "rvd")
                   and p["values"].get("pocket_cells", 0) == pockets and p["mean"] is not None]
            if not sel:
                continue
            xs = [p["values"]["q"] for p in sel]
            ax.plot(xs, [p["mean"] for p in sel], marker=marker, linestyle=line, color=colour, label=label,
                    markersize=4.5, linewidth=1.3)
            ax.fill_between(xs, [p["ci_lo"] if p["ci_lo"] is not None else p["mean"] for p in sel],
                            [p["ci_hi"] if p["ci_hi"] is not None else p["mean"] for p in sel], color=colour,
                            alpha=0.15, linewidth=0)
        ax.set_title(f"{stages}, {detection.upper()}", fontsize=10)
        ax.set_xlabel("traffic flow volume q [veh/h]")
        ax.set_ylabel("average delay [s]")
        ax.set_yscale("log")
        ax.grid(True, linewidth=0.4, alpha=0.6)
        ax.legend(fontsize=7, frameon=False)
    fig.suptitle(TITLE, fontsize=10.5)
    fig.text(0.01, 0.005, caption, fontsize=7, color="#555555", ha="left", va="bottom", wrap=True)
    fig.tight_layout(rect=(0, 0.04, 1, 0.96))
    path = Path(path)
    fig.savefig(path, format="png", metadata={"Title": TITLE, "Description": caption})
    return path


def turns_markdown(points: Sequence[Mapping], prov: Provenance, readings: str = "physical") -> str:
    """Per stage set and detection, two tables: mean delay [95 % interval] per controller and q,
    with the runs that locked the grid, and the controllers' switches per intersection-hour;
    then the lowest mean delay at each q."""
    out = [f"# {TITLE}", ""]
    out += [f"- {line}" for line in prov.lines()]
    out += [READINGS_LINE[readings]]
    out += ["- cell: mean delay in s [95 % interval]; ⊘k: k runs locked the grid (no vehicle moved for 300 s); "
            "fixed time and max-pressure read no detection (the same runs in both tables)",
            FINDINGS_LINE[readings],
            f"- \"{POCKET_CELLS}-cell pockets\": the same demand on the grid with a {POCKET_CELLS}-cell left-turn "
            "pocket on every approach (core/network/pockets.py; SOTL and the agents read one queue per stop line)", ""]
    def point(stages, detection, variant, q):
        controller, pockets = variant
        det = detection if detection in detections(controller) else "rvd"
        want = {"stages": stages, "detection": det, "q": q, "controller": controller}
        if pockets:
            want["pocket_cells"] = pockets
        return next((p for p in points if p["values"] == want), None)

    header = ["| controller | " + " | ".join(f"q = {q:g}" for q in TURNS_Q) + " |", "|---|" + "---|" * len(TURNS_Q)]
    for stages, detection in _panels():
        out += [f"## {stages}, {detection.upper()}", "", "Mean delay [s]:", ""] + header
        for variant in variants():
            cells = []
            for q in TURNS_Q:
                p = point(stages, detection, variant, q)
                if p is None or p["mean"] is None:
                    cells.append("–")
                    continue
                band = f" [{p['ci_lo']:.0f}, {p['ci_hi']:.0f}]" if p["ci_lo"] is not None else ""
                cells.append(f"{p['mean']:.0f}{band}" + (f" ⊘{p['locked']}" if p["locked"] else ""))
            out.append(f"| {variant_label(*variant)} | " + " | ".join(cells) + " |")
        out += ["", "Switches per intersection-hour:", ""] + header
        for variant in variants():
            cells = [f"{p['switches_h']:.0f}" if (p := point(stages, detection, variant, q)) else "–"
                     for q in TURNS_Q]
            out.append(f"| {variant_label(*variant)} | " + " | ".join(cells) + " |")
        best = []
        for q in TURNS_Q:  # on the shared lane (the pocket variant is another network)
            ranked = sorted((p["mean"], c) for c in registry.names()
                            if (p := point(stages, detection, (c, 0), q)) and p["mean"] is not None)
            if ranked:
                best.append(f"q = {q:g}: {ranked[0][1]} ({ranked[0][0]:.0f} s)")
        out += ["", "Lowest mean delay: " + "; ".join(best) + ".", ""]
    return "\n".join(out)


FINDINGS_LINE = {
    "paper": "- what these numbers show and why (SOC / SOC_M holding empty stages, max-pressure locking, saturation "
             "from q ≈ 180): docs/model.md, \"The turns experiment with the paper's readings set\"",
    "physical": "- what these numbers show and why (saturation from q ≈ 180, every shared-lane lock a block cycle, SOC "
                "starving a stage with pockets): docs/model.md, \"The turns experiment under the defaults rule\"; "
                "the lock censuses: turns-locks.md, turns-locks-pockets.md",
}

READINGS_LINE = {
    "paper": "- readings: the paper's, set (`--readings paper`: keep_clear = cell, empty_stage = hold, "
             "pocket_queues = apart, max-pressure variant = varaiya), the design as committed before issue 28 and "
             "now the ablation of those readings; the design under the defaults rule: turns-summary.md; "
             "the two paired run by run: turns-readings.md",
    "physical": "- readings: the defaults rule's (core/readings.py; here keep_clear = room, empty_stage = leave, "
                "pocket_queues = coupled, max-pressure variant = capacity); the design with the paper's readings "
                "set (`--readings paper`): turns-paper-summary.md; the two paired run by run: turns-readings.md",
}

__all__ = ["TURNS_Q", "TURNS_STAGES", "TURN_SHARES", "TURNS_RUNS", "POCKET_CELLS", "plan_turns", "reproduce_turns",
           "point_table", "READINGS", "file_prefix"]
