"""Sweep benchmark: throughput of 3 h runs on every core, and the paper's full design projected.

Two mixes (``--mix``):

* ``design`` (default): one replication of every point of the paper's design (Figs. 5–8:
  234 points, each its own q, f, controller and detection; 4 × 4, 3 h), so the measured
  throughput is the design's own and the projection is 100 × this sweep.
* ``q540``: ``--runs`` runs of the heaviest demand of the design (q = 540 veh/h, f = 0.2),
  cycling through its nine (controller, detection) pairs: a pessimistic bound, since most of
  the design's points have lower flows and cheaper runs.

Runs go through ``app.lab.sweep.run_sweep`` with a ``ProcessExecutor`` on ``--workers``
processes (default: every core). Timed in two parts: *start-up* (spawning the workers, which
load the cached kernels, measured on one short run of every pair per worker) and the *timed
batch*, whose wall-clock time gives the sweep throughput (runs per second). Projection for the
paper's design, 234 points × 100 runs × 3 h = 23 400 runs: start-up + 23 400 / throughput.
Results go to stdout and to bench/results/sweep-<timestamp>.json (and latest-sweep.json).

    python bench/bench_sweep.py [--mix design|q540] [--runs 18] [--workers N] [--hours 3]
"""

from __future__ import annotations

import argparse
import dataclasses
import platform
import sys
import tempfile
import time
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import core  # noqa: E402
from core.config import Scenario  # noqa: E402
from app.lab import (  # noqa: E402
    CORE_HASH,
    PAPER_DESIGN_POINTS,
    PAPER_FIGURES,
    PAPER_RUNS_PER_POINT,
    JsonlStore,
    ProcessExecutor,
    default_workers,
    plan_runs,
    run_sweep,
    warm_kernels,
)

PAPER_HOURS = 3.0


def design_pairs() -> list[tuple[str, str]]:
    """The (controller, detection) pairs of Figs. 5–8, in order of first appearance."""
    pairs: list[tuple[str, str]] = []
    for fig in PAPER_FIGURES.values():
        for controller in fig.controllers:
            if (controller, fig.detection) not in pairs:
                pairs.append((controller, fig.detection))
    return pairs


def mixed_specs(base: Scenario, n: int, pairs, first_point: int = 0):
    specs = []
    for i in range(n):
        controller, detection = pairs[i % len(pairs)]
        scenario = base.replace(controller=controller, detection=detection, seed=base.seed + i // len(pairs))
        spec = plan_runs(scenario, None, 1)[0]
        specs.append(dataclasses.replace(spec, point=first_point + i))
    return specs


def design_specs(hours: float):
    """One run of every point of Figs. 5–8 (seeds differ per figure, so that the points the
    figures share, such as q = 540 with f = 0.2, are separate runs)."""
    specs = []
    for fig in PAPER_FIGURES.values():
        for spec in fig.plan(1, duration_s=round(hours * 3600), seed=1 + 1000 * fig.number):
            specs.append(dataclasses.replace(spec, point=len(specs)))
    return specs


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--mix", choices=("design", "q540"), default="design",
                        help="design: one run of each of the 234 design points; q540: --runs runs at q = 540")
    parser.add_argument("--runs", type=int, default=18, help="q540 mix: runs in the timed batch (default 18 = 2 per pair)")
    parser.add_argument("--workers", type=int, default=None, help="worker processes (default: every core)")
    parser.add_argument("--hours", type=float, default=PAPER_HOURS, help="simulated hours per run (default 3)")
    args = parser.parse_args(argv)
    workers = args.workers or default_workers()
    pairs = design_pairs()
    base = Scenario(grid=(4, 4), q=540, slow_fraction=0.2, duration_s=round(args.hours * 3600), seed=1)

    start = time.perf_counter()
    warm_kernels(pairs)  # this process: load (or compile once) every kernel of the mix
    main_load_s = time.perf_counter() - start

    with tempfile.TemporaryDirectory() as tmp, ProcessExecutor(workers) as pool:
        start = time.perf_counter()
        startup = mixed_specs(base.replace(grid=(1, 1), duration_s=60, seed=10_000), len(pairs) * workers, pairs)
        run_sweep(startup, JsonlStore(Path(tmp) / "startup.jsonl"), pool, progress=False)
        startup_s = time.perf_counter() - start

        specs = design_specs(args.hours) if args.mix == "design" else mixed_specs(base, args.runs, pairs)
        start = time.perf_counter()
        rows = run_sweep(specs, JsonlStore(Path(tmp) / "timed.jsonl"), pool, progress=True)
        wall = time.perf_counter() - start

    runs_per_s = len(rows) / wall
    run_walls = [r["wall_s"] for r in rows]
    design_runs = PAPER_DESIGN_POINTS * PAPER_RUNS_PER_POINT
    scale = PAPER_HOURS / args.hours  # the design's runs are 3 h; shorter bench runs are scaled linearly
    projected_s = startup_s + design_runs * scale / runs_per_s
    per_pair: dict[str, list[float]] = {}
    for r in rows:
        per_pair.setdefault(f"{r['scenario']['controller']}/{r['scenario']['detection']}", []).append(r["wall_s"])

    report = {
        "socsim_version": core.__version__,
        "core_hash": CORE_HASH,
        "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine(),
                    "cores_usable": default_workers()},
        "workers": workers,
        "scenario": base.to_dict() if args.mix == "q540" else "one run of every point of Figs. 5-8 (4x4)",
        "mix_kind": args.mix,
        "mix": [f"{c}/{d}" for c, d in pairs],
        "runs": len(rows),
        "hours_per_run": args.hours,
        "main_process_kernel_load_s": main_load_s,
        "startup_s": startup_s,
        "wall_s": wall,
        "runs_per_s": runs_per_s,
        "runs_3h_per_s": runs_per_s / scale,
        "mean_run_wall_s": sum(run_walls) / len(run_walls),
        "parallel_efficiency": sum(run_walls) / (wall * workers),
        "run_wall_s_by_pair": {k: sum(v) / len(v) for k, v in per_pair.items()},
        "design": {"points": PAPER_DESIGN_POINTS, "runs_per_point": PAPER_RUNS_PER_POINT, "runs": design_runs,
                   "hours_per_run": PAPER_HOURS},
        "projected_full_design_s": projected_s,
        "projected_full_design_h": projected_s / 3600,
        "projection_extrapolated_from_hours": None if scale == 1 else args.hours,
    }
    what = ("the 234 design points" if args.mix == "design" else "q = 540, 9 controller/detection pairs")
    print(f"sweep: {len(rows)} runs of {args.hours:g} h (4x4, {what}) on "
          f"{workers} workers in {wall:.1f} s = {runs_per_s:.2f} runs/s"
          + (f" ({runs_per_s / scale:.3f} runs of 3 h per s, scaled)" if scale != 1 else "")
          + f"; mean run {report['mean_run_wall_s']:.2f} s, parallel efficiency {report['parallel_efficiency']:.0%}; "
          f"worker start-up {startup_s:.1f} s")
    print(f"paper's full design: {PAPER_DESIGN_POINTS} points × {PAPER_RUNS_PER_POINT} runs × 3 h = {design_runs:,} runs "
          f"→ projected {projected_s / 3600:.1f} h on this machine ({workers} workers)")

    write_report("sweep", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
