"""Big-grid benchmark: one run of a 32 × 32 grid on one core and on several threads, × real time.

Scenario (issue 12): 32 × 32, 40-cell links, q = 300 veh/h at every entry, f = 0.2, 1 h,
RVD, seed 1. Each controller is timed after a warm-up (kernels compiled or loaded from the
cache), best of ``--repeats``; the figure is simulated seconds per wall second (× real time),
which is its own baseline: a simulator at 1× keeps up with the traffic it simulates. Each
controller runs on one thread and then on ``--threads`` (default: every core numba may use),
``Simulation(threads=…)``: lanes move and intersections decide side by side within a step;
the report gives the speed-up and checks that both runs have the same measures.
Results go to stdout and to bench/results/grid-<timestamp>.json (and latest-grid.json).

    python bench/bench_grid.py [--repeats 1] [--hours 1] [--controllers fixed,socm,soc2m] [--threads 2]
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from core.config import Scenario  # noqa: E402
from core.jit import numba_threads  # noqa: E402
from core.simulation import Simulation  # noqa: E402

TARGETS = {"fixed": 1000.0}  # × real time; every agent: 400
AGENT_TARGET = 400.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--grid", type=int, default=32)
    parser.add_argument("--controllers", default="fixed,sotl,soc,socm,soc2m")
    parser.add_argument("--threads", type=int, default=numba_threads(),
                        help="threads of the second run of each controller (default: NUMBA_NUM_THREADS)")
    args = parser.parse_args(argv)
    duration = round(args.hours * 3600)
    base = Scenario(grid=(args.grid, args.grid), q=300, slow_fraction=0.2, duration_s=duration, seed=1)
    report = {"scenario": base.to_dict(), "threads": args.threads, "runs": {}}
    for name in args.controllers.split(","):
        scenario = base.replace(controller=name)
        walls, measures = {}, {}
        for threads in (1, args.threads):
            Simulation(scenario.replace(grid=(2, 2), duration_s=60), threads=threads).run()  # kernels
            best = float("inf")
            for _ in range(args.repeats):
                sim = Simulation(scenario, threads=threads)
                start = time.perf_counter()
                measures[threads] = sim.run().measures
                best = min(best, time.perf_counter() - start)
            walls[threads] = best
        target = TARGETS.get(name, AGENT_TARGET)
        one, many = walls[1], walls[args.threads]
        report["runs"][name] = {"wall_s": one, "x_real_time": duration / one, "target_x_real_time": target,
                                "threads_wall_s": many, "threads_x_real_time": duration / many,
                                "threads_speedup": one / many,
                                "threads_same_measures": measures[1] == measures[args.threads],
                                "vehicle_updates": measures[1]["vehicle_updates"],
                                "avg_delay_s": measures[1]["avg_delay_s"]}
        print(f"{args.grid}x{args.grid} {name:12s} {one:7.2f} s  {duration / one:7.0f}x real time "
              f"(target {target:.0f}x); {args.threads} threads {many:7.2f} s {duration / many:7.0f}x "
              f"= {one / many:.2f}x, same measures: {measures[1] == measures[args.threads]}", flush=True)
    write_report("grid", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
