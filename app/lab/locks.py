"""Why the turns design's runs lock: a census of the wait-for cycles of their locked states.

Each analysed run is run again from its stored scenario up to one second after its
``gridlock_s`` (the state is then frozen: nobody moves again) and its wait-for graph is read
(:func:`core.locks.lock_cycles`). Per stage set, pocket variant and controller the census
counts the runs with a cycle of each kind (``block``: full links around blocks; ``box``: a
vehicle trapped in a box holds the conflicting movements out) and, for the block cycles, the
turns their fronts make. ``python -m app.lab.locks`` writes ``docs/results/turns-locks.md``
from the first ``--per-point`` locked runs of every point of a committed store of the turns
design (``--runs``: by default ``turns-runs.jsonl``, the design under the defaults rule;
``turns-paper-locks.md`` is the census of ``turns-paper-runs.jsonl``).
"""

from __future__ import annotations

import argparse
import json
from collections import Counter
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path
from typing import Mapping, Sequence

from app.lab.store import JsonlStore


def _point_of(row: Mapping):
    """A run's point: its scenario but the seed where it has one (a store may hold rows another
    sweep stored, numbered by that sweep's points), else its ``point`` number."""
    if "scenario" not in row:
        return row["point"]
    return json.dumps({k: v for k, v in row["scenario"].items() if k != "seed"}, sort_keys=True)


def locked_rows(rows: Sequence[Mapping], per_point: int) -> list[Mapping]:
    """The first ``per_point`` locked runs (by seed) of every point, the points in store order."""
    by_point: dict = {}
    for row in sorted(rows, key=lambda r: (r["point"], r["seed"] if "seed" in r else r["rep"])):
        if row["measures"]["gridlock_s"] is not None:
            picked = by_point.setdefault(_point_of(row), [])
            if len(picked) < per_point:
                picked.append(row)
    return [r for picked in by_point.values() for r in picked]


def _matches(stored, value: str) -> bool:
    """``--where``'s test: the stored value's text, or the same number (``q=180`` matches 180.0)."""
    if str(stored) == value:
        return True
    try:
        return not isinstance(stored, bool) and float(stored) == float(value)
    except (TypeError, ValueError):
        return False


def turn_pattern(cycle) -> str:
    """The turns of a block cycle's fronts at their stop lines: all right, all left, or mixed."""
    turns = {turn for _, _, turn, wait in cycle.steps if wait == "exit full"}
    return f"all {turns.pop()}" if len(turns) == 1 else "mixed"


def lock_state(row: Mapping) -> dict:
    """Run ``row``'s scenario to one second after its lock; its cycles and whether the state
    is frozen (no vehicle moved in the next 10 s)."""
    from core.config import Scenario
    from core.locks import held_at_lines, lock_cycles, wait_for
    from core.simulation import Simulation

    sim = Simulation(Scenario.from_stored(row["scenario"]))
    sim.step(int(row["measures"]["gridlock_s"]) + 1)
    before = sim.vehicles()
    cycles = lock_cycles(sim)
    held = held_at_lines(sim, wait_for(sim)[1])
    sim.step(10)
    after = sim.vehicles()
    frozen = (len(before["cell"]) == len(after["cell"])
              and bool((before["cell"] == after["cell"]).all()))
    sc = row["scenario"]   # complete, whatever the sweep varied
    return {"stages": sc["stages"], "pockets": sc.get("pocket_cells", 0), "controller": sc["controller"],
            "detection": sc["detection"], "q": sc["q"], "seed": row["seed"], "frozen": frozen, "held_at_lines": held,
            "cycles": [dict(c.to_dict(), pattern=turn_pattern(c) if c.kind == "block" else "") for c in cycles]}


def census(rows: Sequence[Mapping], per_point: int = 3, workers: int = 2) -> list[dict]:
    picked = locked_rows(rows, per_point)
    if workers <= 1:
        return [lock_state(r) for r in picked]
    with ProcessPoolExecutor(workers) as pool:
        return list(pool.map(lock_state, picked, chunksize=4))


def census_markdown(states: Sequence[Mapping], source: str, per_point: int) -> str:
    out = ["# Why the turns design's runs lock: the cycles of their locked states", "",
           f"- source: `{source}`, the first {per_point} locked runs of every point (seed order), each run again "
           "from its stored scenario to one second after its `gridlock_s`; `core.locks.lock_cycles` reads the "
           "wait-for graph there",
           "- `block`: a cycle of full links around blocks, each front turning into the next full link; "
           "`box`: the cycle passes a front held by a vehicle of a conflicting movement trapped in a box",
           f"- {len(states)} locked states, {sum(1 for s in states if s['frozen'])} of them frozen for the next 10 s; "
           f"{sum(1 for s in states if s['cycles'])} with at least one cycle", ""]
    groups: dict = {}
    for s in states:
        groups.setdefault((s["stages"], s["pockets"], s["controller"]), []).append(s)
    out += ["| stage set | pockets | controller | locked states | frozen | with a block cycle | with a box cycle | "
            "no cycle | fronts held by signal or gap rule (mean) | block cycles: fronts' turns | links per cycle |",
            "|---|---|---|---|---|---|---|---|---|---|---|"]
    for (stages, pockets, controller), group in sorted(groups.items()):
        block = sum(1 for s in group if any(c["kind"] == "block" for c in s["cycles"]))
        box = sum(1 for s in group if any(c["kind"] == "box" for c in s["cycles"]))
        none = sum(1 for s in group if not s["cycles"])
        patterns = Counter(c["pattern"] for s in group for c in s["cycles"] if c["kind"] == "block")
        links = Counter(c["links"] for s in group for c in s["cycles"])
        frozen = sum(1 for s in group if s["frozen"])
        held = sum(s["held_at_lines"] for s in group) / len(group)
        out.append(f"| {stages} | {pockets or '–'} | {controller} | {len(group)} | {frozen} | {block} | {box} | {none} | "
                   f"{held:.1f} | "
                   + ", ".join(f"{k} {n}" for k, n in patterns.most_common()) + " | "
                   + ", ".join(f"{k}: {n}" for k, n in sorted(links.items())) + " |")
    total = Counter(c["kind"] for s in states for c in s["cycles"])
    patterns = Counter(c["pattern"] for s in states for c in s["cycles"] if c["kind"] == "block")
    out += ["", f"All states: {total['block']} block cycles ("
            + ", ".join(f"{k} {n}" for k, n in patterns.most_common()) + f"), {total['box']} box cycles.", ""]
    return "\n".join(out)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.lab.locks", description=__doc__.splitlines()[0])
    parser.add_argument("--runs", default="docs/results/turns-runs.jsonl", help="a run store of the turns design")
    parser.add_argument("--per-point", type=int, default=3, help="locked runs analysed per point (default 3)")
    parser.add_argument("--out", default="docs/results/turns-locks.md", help="the census, Markdown")
    parser.add_argument("--where", action="append", default=[], metavar="FIELD=VALUE",
                        help="only the runs whose scenario has FIELD = VALUE (repeatable; for example "
                             "--where stages=protected-lefts --where pocket_cells=8)")
    parser.add_argument("--workers", type=int, default=2)
    args = parser.parse_args(argv)
    if args.per_point < 1:
        parser.error("--per-point: must be >= 1")
    if not Path(args.runs).is_file():
        parser.error(f"--runs: no run store at {args.runs}")
    rows = list(JsonlStore(Path(args.runs)).rows())
    for clause in args.where:
        field, sep, value = clause.partition("=")
        if not sep or not field:
            parser.error(f"--where: must be FIELD=VALUE (got {clause!r})")
        if not any(field in r["scenario"] for r in rows):
            parser.error(f"--where: no run's scenario has a field {field!r}")
        rows = [r for r in rows if _matches(r["scenario"].get(field), value)]
    states = census(rows, args.per_point, args.workers)
    source = args.runs + (f"` where `{', '.join(args.where)}" if args.where else "")
    Path(args.out).write_text(census_markdown(states, source, args.per_point))
    print(f"{len(states)} locked states analysed -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
