"""``python -m app.lab.turns_readings``: the turns design's readings, paired seed by seed.

Issue 28 made the physical readings the defaults beyond the paper's network (:mod:`core.readings`)
and reran the turns design under them (``turns-runs.jsonl``). The design as committed before,
with the paper's readings set (``turns-paper-runs.jsonl``), and the four stores that changed one
of those readings at a time are now the ablation of the old readings. This writes
``docs/results/turns-readings.md``, every table paired run by run (the same point and seed:
common random numbers):

1. the design under the defaults rule against the paper's readings: per controller and lane
   layout the runs that locked, the mean delay and switches over the points, and how many points
   got significantly better or worse; then per stage set and detection the delay at every q;
2. each one-reading store against the same paper-readings base, with the same overview.

A run's point is read from its scenario (controller, stage set, detection, pockets, q), so stores
that vary different fields pair all the same::

    python -m app.lab.turns_readings [--results docs/results] [--out docs/results/turns-readings.md]
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Mapping, Sequence

from app.lab.paired import paired_points
from app.lab.turns import TURNS_Q, _panels, detections, variant_label, variants

BASE = "turns-paper-runs.jsonl"
DESIGN = "turns-runs.jsonl"
# The one-reading stores of the paper's readings: (file, reading changed, its value there).
SINGLE_READINGS = (
    ("turns-keep-clear-room-runs.jsonl", "keep_clear", "room"),
    ("turns-empty-stage-leave-runs.jsonl", "empty_stage", "leave"),
    ("turns-pocket-queues-coupled-runs.jsonl", "pocket_queues", "coupled"),
    ("turns-maxpressure-movement-runs.jsonl", "upstream", "movement"),
)


def _rows(path: Path) -> list[dict]:
    return [row for row in map(json.loads, path.read_text().splitlines()) if "_header" not in row]


def design_point(row: Mapping) -> dict:
    """The design's coordinates of a run, from its scenario (the fields every store shares)."""
    sc = row["scenario"]
    return {"stages": sc["stages"], "detection": sc["detection"], "controller": sc["controller"],
            "pocket_cells": sc.get("pocket_cells", 0), "q": float(sc["q"])}


def pair_runs(base: Sequence[Mapping], alt: Sequence[Mapping]) -> list[tuple[dict, dict]]:
    """(base run, alternative run) at the same design point and seed, for every alternative run
    that has a twin; each pair's ``values`` are the design point (for :func:`paired_points`)."""
    twins = {}
    for row in base:
        twins.setdefault((json.dumps(design_point(row), sort_keys=True), row["seed"]), row)
    pairs = []
    for row in alt:
        label = json.dumps(design_point(row), sort_keys=True)
        twin = twins.get((label, row["seed"]))
        if twin is not None:
            pairs.append(({**twin, "values": design_point(twin)}, {**row, "values": design_point(row)}))
    return pairs


def _switches(pairs: Sequence[tuple[Mapping, Mapping]]) -> dict[str, tuple[float, float]]:
    out: dict[str, list] = {}
    for base, alt in pairs:
        out.setdefault(json.dumps(alt["values"], sort_keys=True), []).append(
            (base["measures"]["switches_per_intersection_h"], alt["measures"]["switches_per_intersection_h"]))
    return {k: (sum(b for b, _ in v) / len(v), sum(a for _, a in v) / len(v)) for k, v in out.items()}


def overview(pairs: Sequence[tuple[Mapping, Mapping]]) -> list[dict]:
    """Per controller and lane layout: paired runs, locked runs under each, the mean over the
    points of the mean delay and of the switches per intersection-hour under each, and the
    points whose paired difference's 95 % interval lies below / above zero."""
    points = paired_points(pairs)
    switches = _switches(pairs)
    groups: dict[tuple, list] = {}
    for p in points:
        groups.setdefault((p["values"]["controller"], p["values"]["pocket_cells"]), []).append(p)
    out = []
    for controller, pockets in variants():
        ps = groups.get((controller, pockets))
        if not ps:
            continue
        sw = [switches[json.dumps(p["values"], sort_keys=True)] for p in ps]
        out.append({
            "controller": controller, "pocket_cells": pockets, "points": len(ps), "runs": sum(p["n"] for p in ps),
            "locked_base": sum(p["locked_base"] for p in ps), "locked_alt": sum(p["locked_alt"] for p in ps),
            "delay_base": sum(p["mean_base"] for p in ps) / len(ps), "delay_alt": sum(p["mean_alt"] for p in ps) / len(ps),
            "switches_base": sum(b for b, _ in sw) / len(sw), "switches_alt": sum(a for _, a in sw) / len(sw),
            "better": sum(1 for p in ps if p["diff"]["ci_hi"] is not None and p["diff"]["ci_hi"] < 0),
            "worse": sum(1 for p in ps if p["diff"]["ci_lo"] is not None and p["diff"]["ci_lo"] > 0),
        })
    return out


def overview_markdown(rows: Sequence[Mapping], base: str, alt: str) -> list[str]:
    out = [f"| controller | points | runs | locked runs, {base} → {alt} | mean delay (s), {base} → {alt} | "
           f"switches per intersection-hour, {base} → {alt} | points better / worse (95 %) |",
           "|---|---|---|---|---|---|---|"]
    for r in rows:
        out.append(f"| {variant_label(r['controller'], r['pocket_cells'])} | {r['points']} | {r['runs']} | "
                   f"{r['locked_base']} → {r['locked_alt']} | {r['delay_base']:.0f} → {r['delay_alt']:.0f} | "
                   f"{r['switches_base']:.0f} → {r['switches_alt']:.0f} | {r['better']} / {r['worse']} |")
    return out


def panels_markdown(pairs: Sequence[tuple[Mapping, Mapping]], base: str, alt: str) -> list[str]:
    """Per stage set and detection: each controller's mean delay at every q under both readings,
    the paired difference with its 95 % interval, and the locked runs (⊘ base → alt)."""
    points = {json.dumps(p["values"], sort_keys=True): p for p in paired_points(pairs)}
    out = []
    header = ["| controller | " + " | ".join(f"q = {q:g}" for q in TURNS_Q) + " |", "|---|" + "---|" * len(TURNS_Q)]
    for stages, detection in _panels():
        out += ["", f"### {stages}, {detection.upper()}", "",
                f"Mean delay {base} → {alt} (s), paired difference [95 % interval]; ⊘ locked runs {base} → {alt}:",
                ""] + header
        for controller, pockets in variants():
            det = detection if detection in detections(controller) else "rvd"
            cells = []
            for q in TURNS_Q:
                p = points.get(json.dumps({"stages": stages, "detection": det, "controller": controller,
                                           "pocket_cells": pockets, "q": q}, sort_keys=True))
                if p is None:
                    cells.append("–")
                    continue
                d = p["diff"]
                band = f" [{d['ci_lo']:+.0f}, {d['ci_hi']:+.0f}]" if d["ci_lo"] is not None else ""
                locks = f" ⊘{p['locked_base']}→{p['locked_alt']}" if p["locked_base"] or p["locked_alt"] else ""
                cells.append(f"{p['mean_base']:.0f} → {p['mean_alt']:.0f} ({d['mean']:+.0f}{band}){locks}")
            if any(c != "–" for c in cells):
                out.append(f"| {variant_label(controller, pockets)} | " + " | ".join(cells) + " |")
    return out


def readings_markdown(results: Path) -> str:
    base_rows = _rows(results / BASE)
    out = ["# The turns design's readings, paired seed by seed", "",
           "Written by `python -m app.lab.turns_readings` from the committed stores. Every run is paired with the "
           "run of the same design point (stage set, detection, controller, pockets, q) and seed in the other "
           "store (common random numbers). `paper`: the readings set to the paper's (`keep_clear = cell`, "
           "`empty_stage = hold`, `pocket_queues = apart`, max-pressure `variant = varaiya`; "
           f"`{BASE}`, the design as committed before issue 28); `physical`: the defaults rule's beyond the "
           f"paper's network (`room`, `leave`, `coupled`, `capacity`; `{DESIGN}`, the design now). "
           "\"Better / worse\": points whose paired difference's 95 % Student-t interval lies below / above zero. "
           "The delay means and switches in the overview are the means over the points of the per-point means.",
           "", "## 1. The design under the defaults rule against the paper's readings", ""]
    pairs = pair_runs(base_rows, _rows(results / DESIGN))
    out += [f"{len(pairs)} paired runs.", ""] + overview_markdown(overview(pairs), "paper", "physical")
    out += panels_markdown(pairs, "paper", "physical")
    out += ["", "## 2. The ablation of the old readings: one reading at a time from the paper's", "",
            f"Each store below changed one reading of the paper's set; its runs paired with `{BASE}`.", ""]
    for name, reading, value in SINGLE_READINGS:
        path = results / name
        if not path.is_file():
            continue
        pairs = pair_runs(base_rows, _rows(path))
        out += [f"### `{reading} = {value}` (`{name}`, {len(pairs)} paired runs)", ""]
        out += overview_markdown(overview(pairs), "paper", value) + [""]
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.lab.turns_readings", description=__doc__.split("\n\n")[0])
    parser.add_argument("--results", default="docs/results", help="the folder of the run stores (default docs/results)")
    parser.add_argument("--out", default=None, help="the tables, Markdown (default RESULTS/turns-readings.md)")
    args = parser.parse_args(argv)
    results = Path(args.results)
    for name in (BASE, DESIGN):
        if not (results / name).is_file():
            parser.error(f"--results: no run store {results / name}")
    out = Path(args.out) if args.out else results / "turns-readings.md"
    out.write_text(readings_markdown(results))
    print(f"-> {out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
