"""Big-grid benchmark: one run of a 32 × 32 grid on one core, × real time.

Scenario (issue 12): 32 × 32, 40-cell links, q = 300 veh/h at every entry, f = 0.2, 1 h,
RVD, seed 1. Each controller is timed after a warm-up (kernels compiled or loaded from the
cache), best of ``--repeats``; the figure is simulated seconds per wall second (× real time),
which is its own baseline: a simulator at 1× keeps up with the traffic it simulates.
Results go to stdout and to bench/results/grid-<timestamp>.json (and latest-grid.json).

    python bench/bench_grid.py [--repeats 1] [--hours 1] [--controllers fixed,socm,soc2m]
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
from core.simulation import Simulation  # noqa: E402

TARGETS = {"fixed": 1000.0}  # × real time; every agent: 400
AGENT_TARGET = 400.0


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=1)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--grid", type=int, default=32)
    parser.add_argument("--controllers", default="fixed,sotl,soc,socm,soc2m")
    args = parser.parse_args(argv)
    duration = round(args.hours * 3600)
    base = Scenario(grid=(args.grid, args.grid), q=300, slow_fraction=0.2, duration_s=duration, seed=1)
    report = {"scenario": base.to_dict(), "runs": {}}
    for name in args.controllers.split(","):
        scenario = base.replace(controller=name)
        Simulation(scenario.replace(grid=(2, 2), duration_s=60)).run()  # kernels
        best = float("inf")
        for _ in range(args.repeats):
            sim = Simulation(scenario)
            start = time.perf_counter()
            measures = sim.run().measures
            best = min(best, time.perf_counter() - start)
        target = TARGETS.get(name, AGENT_TARGET)
        report["runs"][name] = {"wall_s": best, "x_real_time": duration / best, "target_x_real_time": target,
                                "vehicle_updates": measures["vehicle_updates"],
                                "avg_delay_s": measures["avg_delay_s"]}
        print(f"{args.grid}x{args.grid} {name:12s} {best:7.2f} s  {duration / best:7.0f}x real time "
              f"(target {target:.0f}x)", flush=True)
    write_report("grid", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
