"""Issue 28's must-show check, in small: the defaults rule and max-pressure's capacity-aware
variant on the turns design (20 % left, 10 % right, f = 20 %, RVD), a few seeds::

    python -m app.lab.turns_check [--seeds 3] [--out docs/results] [--store build/turns-check-runs.jsonl]

A. 4 × 4, q = 300 veh/h, 1 h, ``protected-lefts`` and ``lead-lefts``, shared lane and 8-cell
   pockets, every controller, once with the paper's readings set (:func:`core.config.paper_readings`:
   the design as committed before issue 28) and once with the defaults rule's (physical:
   ``keep_clear = room``, ``empty_stage = leave``, ``pocket_queues = coupled``, max-pressure
   ``variant = capacity``). Must show under the physical readings: every controller completes
   more than half of the generated vehicles, every run conserves its vehicles (generated =
   completed + in the network + in the entry queues), and no pocket run locks (``gridlock_s``
   null).
B. Max-pressure at q = 60, 120, 180, 3 h, both stage sets and lane layouts: ``variant = varaiya``
   against ``capacity`` (the other readings the defaults rule's in both). Must show: the
   capacity-aware default locks in no run.

Writes ``<out>/turns-check.md`` (the tables and the verdicts) and ``<out>/turns-check.csv`` (one
line per run); the runs go to ``--store`` (resumable; full rows, not committed). Measured, not
tuned: the numbers are whatever the runs give.
"""

from __future__ import annotations

import argparse
import csv
import io
import sys
from pathlib import Path
from typing import Mapping, Optional, Sequence

from app.lab.reproduce import Provenance
from app.lab.store import JsonlStore
from app.lab.sweep import plan_runs, progress_bar, run_sweep
from app.lab.turns import POCKET_CELLS, TURN_SHARES, TURNS_STAGES, with_paper_readings
from core.config import ConfigError, Scenario
from core.controllers import registry
from core.run import RunSpec

CHECK_Q = 300.0          # part A: veh/h per entry
CHECK_HOURS = 1.0
MP_Q = (60.0, 120.0, 180.0)   # part B
MP_HOURS = 3.0
VARIANTS = ("varaiya", "capacity")
LAYOUTS = (0, POCKET_CELLS)   # shared lane, pockets
CSV_COLUMNS = ["part", "readings", "controller", "variant", "stages", "pocket_cells", "q_veh_h", "seed",
               "vehicles_generated", "vehicles_completed", "vehicles_in_network", "vehicles_in_entry_queues",
               "completed_share", "conserved", "gridlock_s", "avg_delay_s", "switches_per_intersection_h"]


def plan_check(seeds: int = 3, grid=(4, 4), seed: int = 1, check_hours: float = CHECK_HOURS,
               mp_hours: float = MP_HOURS) -> list[RunSpec]:
    """Every run of parts A and B (module docstring), ``seeds`` seeds per point (common random
    numbers: the same seeds everywhere)."""
    specs: list[RunSpec] = []

    def add(base: Scenario, vary: Mapping, paper: bool = False) -> None:
        offset = len({s.point for s in specs})
        for spec in plan_runs(base, vary, seeds):
            spec = with_paper_readings(spec) if paper else spec
            specs.append(RunSpec(point=spec.point + offset, rep=spec.rep, values=spec.values,
                                 scenario=spec.scenario, key=spec.key))

    a = Scenario(grid=grid, q=CHECK_Q, duration_s=max(1, round(check_hours * 3600)), seed=seed, slow_fraction=0.2,
                 stages=TURNS_STAGES[0], **TURN_SHARES)
    vary_a = {"stages": list(TURNS_STAGES), "pocket_cells": list(LAYOUTS), "controller": registry.names()}
    add(a, vary_a, paper=True)
    add(a, vary_a)
    b = Scenario(grid=grid, duration_s=max(1, round(mp_hours * 3600)), seed=seed, slow_fraction=0.2,
                 controller="maxpressure", stages=TURNS_STAGES[0], **TURN_SHARES)
    add(b, {"stages": list(TURNS_STAGES), "pocket_cells": list(LAYOUTS), "q": list(MP_Q),
            "controller_params": [{"variant": v} for v in VARIANTS]})
    return specs


def run_line(row: Mapping) -> dict:
    """The CSV line of one run (what the verdicts read)."""
    sc, m = row["scenario"], row["measures"]
    generated = m["vehicles_generated"]
    kept = m["vehicles_completed"] + m["vehicles_in_network"] + m["vehicles_in_entry_queues"]
    return {"part": "B" if "controller_params" in row["values"] else "A",   # B varies max-pressure's variant
            "readings": "paper" if sc["keep_clear"] == "cell" else "physical",
            "controller": sc["controller"], "variant": sc["controller_params"].get("variant", ""),
            "stages": sc["stages"], "pocket_cells": sc["pocket_cells"], "q_veh_h": sc["q"], "seed": sc["seed"],
            "vehicles_generated": generated, "vehicles_completed": m["vehicles_completed"],
            "vehicles_in_network": m["vehicles_in_network"], "vehicles_in_entry_queues": m["vehicles_in_entry_queues"],
            "completed_share": m["vehicles_completed"] / generated if generated else 1.0,
            "conserved": kept == generated, "gridlock_s": m["gridlock_s"], "avg_delay_s": m["avg_delay_s"],
            "switches_per_intersection_h": m["switches_per_intersection_h"]}


def check_csv(lines: Sequence[Mapping]) -> str:
    buf = io.StringIO()
    writer = csv.DictWriter(buf, CSV_COLUMNS, lineterminator="\n")
    writer.writeheader()
    for line in lines:
        writer.writerow({k: (f"{v:.6g}" if isinstance(v, float) else ("" if v is None else v)) for k, v in line.items()})
    return buf.getvalue()


def _group(lines, *keys):
    out: dict[tuple, list] = {}
    for line in lines:
        out.setdefault(tuple(line[k] for k in keys), []).append(line)
    return out


def _cell(runs) -> str:
    """Mean completed share (lowest run), mean delay, locked runs."""
    share = [r["completed_share"] for r in runs]
    locked = sum(r["gridlock_s"] is not None for r in runs)
    delay = sum(r["avg_delay_s"] for r in runs) / len(runs)
    return f"{sum(share) / len(share):.2f} ({min(share):.2f}), {delay:.0f} s" + (f", ⊘{locked}" if locked else "")


def check_markdown(lines: Sequence[Mapping], prov: Provenance) -> str:
    """Part A's table (per controller, stage set and layout: before = paper readings, after =
    physical), part B's (per stage set, layout and q: varaiya against capacity), the verdicts."""
    out = ["# Issue 28's must-show check: the defaults rule and capacity-aware max-pressure with turns", ""]
    out += [f"- {line}" for line in prov.lines()]
    out += ["- 20 % left / 10 % right, f = 20 %, RVD; cells: mean completed share of the generated vehicles "
            "(lowest run), mean delay, ⊘k: k runs locked (no vehicle moved for 300 s)",
            "- paper: the readings set to the paper's (keep_clear = cell, empty_stage = hold, pocket_queues = apart, "
            "variant = varaiya: the design as committed before issue 28); physical: the defaults rule's (room, leave, "
            "coupled, capacity)", ""]
    a = [r for r in lines if r["part"] == "A"]
    b = [r for r in lines if r["part"] == "B"]
    layouts = [(s, p) for s in TURNS_STAGES for p in LAYOUTS]

    def label(stages, pockets):
        return f"{stages}, {'shared lane' if not pockets else f'{pockets}-cell pockets'}"

    if a:
        q = a[0]["q_veh_h"]
        out += [f"## A. q = {q:g} veh/h, every controller: paper readings → physical (the new defaults)", "",
                "| controller | " + " | ".join(label(*lay) for lay in layouts) + " |", "|---|" + "---|" * len(layouts)]
        groups = _group(a, "controller", "readings", "stages", "pocket_cells")
        for controller in registry.names():
            cells = []
            for stages, pockets in layouts:
                before, after = groups.get((controller, "paper", stages, pockets)), groups.get(
                    (controller, "physical", stages, pockets))
                cells.append(f"{_cell(before) if before else '–'} → {_cell(after) if after else '–'}")
            out.append(f"| {controller} | " + " | ".join(cells) + " |")
        phys = [r for r in a if r["readings"] == "physical"]
        below = [r for r in phys if r["completed_share"] <= 0.5]
        unconserved = [r for r in lines if not r["conserved"]]
        locked_pockets = [r for r in phys if r["pocket_cells"] and r["gridlock_s"] is not None]
        out += ["", "Must show (physical readings):", "",
                f"- every run completes more than half of its generated vehicles: {_verdict(below)}",
                f"- every run conserves its vehicles (every run of A and B): {_verdict(unconserved)}",
                f"- no pocket run locks: {_verdict(locked_pockets)}", ""]
    if b:
        out += ["## B. Max-pressure, q = " + ", ".join(f"{x:g}" for x in MP_Q) + " veh/h: variant = varaiya → "
                "capacity", "", "| stages, layout | " + " | ".join(f"q = {x:g}" for x in MP_Q) + " |",
                "|---|" + "---|" * len(MP_Q)]
        groups = _group(b, "variant", "stages", "pocket_cells", "q_veh_h")
        for stages, pockets in layouts:
            cells = []
            for x in MP_Q:
                before, after = groups.get(("varaiya", stages, pockets, x)), groups.get(("capacity", stages, pockets, x))
                cells.append(f"{_cell(before) if before else '–'} → {_cell(after) if after else '–'}")
            out.append(f"| {label(stages, pockets)} | " + " | ".join(cells) + " |")
        switches = _group(b, "variant")
        locked = [r for r in b if r["variant"] == "capacity" and r["gridlock_s"] is not None]
        out += ["", "Switches per intersection-hour (mean over B): " + "; ".join(
                    f"{v} {sum(r['switches_per_intersection_h'] for r in switches[(v,)]) / len(switches[(v,)]):.0f}"
                    for v in VARIANTS if (v,) in switches) + ".", "",
                f"Must show: the capacity-aware default locks in no run: {_verdict(locked)}", ""]
    return "\n".join(out)


def _verdict(failing: Sequence[Mapping]) -> str:
    """**yes**, or **no** with the failing runs per controller, stage set, layout and q (their
    count and lowest completed share)."""
    if not failing:
        return "**yes**"
    groups = _group(failing, "controller", "stages", "pocket_cells", "q_veh_h")
    return f"**no** ({len(failing)} runs): " + "; ".join(
        f"{c}, {st}, {'shared lane' if not p else f'{p}-cell pockets'}, q = {q:g}: {len(runs)} "
        f"(lowest {min(r['completed_share'] for r in runs):.2f} done)" for (c, st, p, q), runs in groups.items())


def run_check(seeds: int, out: str | Path, store: str | Path, *, grid=(4, 4), workers: Optional[int] = None,
              progress: bool = True, command: str = "", check_hours: float = CHECK_HOURS,
              mp_hours: float = MP_HOURS) -> dict:
    """Run (resuming ``store``) and write ``<out>/turns-check.md`` and ``.csv``; their paths."""
    from app.lab.executors import ProcessExecutor, SerialExecutor

    if not (isinstance(seeds, int) and seeds >= 1):
        raise ConfigError("seeds", f"must be an integer >= 1 (got {seeds!r})")
    specs = plan_check(seeds, grid=grid, check_hours=check_hours, mp_hours=mp_hours)
    prov = Provenance(command=command, runs=seeds, hours=check_hours, grid=tuple(grid), seed=1)
    executor = SerialExecutor() if workers == 1 else ProcessExecutor(workers)
    try:
        rows = run_sweep(specs, JsonlStore(store, header=prov.header()), executor,
                         progress=progress_bar("turns check") if progress else False)
    finally:
        executor.close()
    lines = [run_line(row) for row in rows]
    out = Path(out)
    out.mkdir(parents=True, exist_ok=True)
    paths = {"md": out / "turns-check.md", "csv": out / "turns-check.csv"}
    paths["md"].write_text(check_markdown(lines, prov))
    paths["csv"].write_text(check_csv(lines))
    return {k: str(v) for k, v in paths.items()}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.lab.turns_check", description=__doc__.split("\n\n")[0])
    parser.add_argument("--seeds", type=int, default=3, help="seeds per point (default 3: 1, 2, 3)")
    parser.add_argument("--out", default="docs/results", help="folder of turns-check.md / .csv (default docs/results)")
    parser.add_argument("--store", default="build/turns-check-runs.jsonl", help="the run store (resumable)")
    parser.add_argument("--grid", default="4x4", help="ROWSxCOLS (default 4x4)")
    parser.add_argument("--hours", type=float, default=CHECK_HOURS, help="hours of part A's runs (default 1)")
    parser.add_argument("--mp-hours", type=float, default=MP_HOURS, help="hours of part B's runs (default 3)")
    parser.add_argument("--workers", type=int, default=1, help="worker processes (default 1: this process)")
    parser.add_argument("--no-progress", action="store_true")
    args = parser.parse_args(argv)
    try:
        grid = Scenario(grid=args.grid).grid
        paths = run_check(args.seeds, args.out, args.store, grid=grid, workers=args.workers,
                          progress=not args.no_progress, command="python -m app.lab.turns_check " + " ".join(
                              argv if argv is not None else sys.argv[1:]), check_hours=args.hours,
                          mp_hours=args.mp_hours)
    except ConfigError as err:
        parser.error(str(err))
    print(f"turns check: {paths['md']}, {paths['csv']}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
