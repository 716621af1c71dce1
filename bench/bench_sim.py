"""Simulator benchmark: socsim per controller beside SUMO on the same grid and demand.

Scenario (SPEC §1): 4 × 4 grid, 40-cell (300 m) links, q = 540 veh/h at every entry,
f = 0.2, 3 h, seed 1. socsim is timed after warm-up (kernels compiled and cached), best of
``--repeats`` runs on one core. SUMO (PyPI ``eclipse-sumo``, the ``bench`` extra) runs its
``netgenerate`` grid of the same size with its own actuated signals (bench/sumo_grid.py), in
the same invocation, so the ratio SUMO wall / socsim wall compares like with like on this
machine. Results go to stdout and to bench/results/sim-<timestamp>.json (and latest-sim.json).

Each predictive agent is timed a second time with ``in_min_green = decide`` (Algorithm 1 as
written: decisions also while the signal refuses any switch; the same traffic, more decision
records: what the default ``skip`` saves), reported beside the default as ``<name>+decide``
(``--no-decide`` leaves it out; before issue 27 the default was ``decide`` and the second timing
``<name>+skip``).

    python bench/bench_sim.py [--repeats 3] [--hours 3] [--no-sumo] [--no-decide]
"""

from __future__ import annotations

import argparse
import platform
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

import core  # noqa: E402
from core.config import Scenario  # noqa: E402
from core.controllers import registry  # noqa: E402
from core.simulation import Simulation  # noqa: E402


def time_socsim(scenario: Scenario, repeats: int) -> dict:
    Simulation(scenario.replace(duration_s=120)).run()  # warm-up: compile or load cached kernels
    walls, measures = [], None
    for _ in range(repeats):
        sim = Simulation(scenario)
        start = time.perf_counter()
        measures = sim.run().measures
        walls.append(time.perf_counter() - start)
    best = min(walls)
    return {
        "wall_s": best,
        "walls_s": walls,
        "vehicle_updates": measures["vehicle_updates"],
        "vehicle_updates_per_s": measures["vehicle_updates"] / best,
        "vehicles_generated": measures["vehicles_generated"],
        "vehicles_completed": measures["vehicles_completed"],
        "avg_delay_s": measures["avg_delay_s"],
        "decisions": measures["decisions"],
        "gridlock_s": measures["gridlock_s"],
    }


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--hours", type=float, default=3.0)
    parser.add_argument("--controllers", default=",".join(registry.names()))
    parser.add_argument("--no-sumo", action="store_true", help="skip the SUMO side of the comparison")
    parser.add_argument("--no-decide", action="store_true", help="no second timing with in_min_green = decide")
    args = parser.parse_args(argv)

    duration = round(args.hours * 3600)
    base = Scenario(grid=(4, 4), q=540, slow_fraction=0.2, duration_s=duration, seed=1)
    report = {
        "socsim_version": core.__version__,
        "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
        "scenario": base.to_dict(),
        "socsim": {},
    }
    runs = [(name, base.replace(controller=name)) for name in args.controllers.split(",")]
    if not args.no_decide:
        runs += [(f"{name}+decide", base.replace(controller=name, controller_params={"in_min_green": "decide"}))
                 for name in args.controllers.split(",") if any(p.name == "in_min_green" for p in registry.get(name).params)]
    for name, scenario in runs:
        result = time_socsim(scenario, args.repeats)
        report["socsim"][name] = result
        print(f"socsim {name:12s} {result['wall_s']:7.3f} s   {result['vehicle_updates_per_s'] / 1e6:6.1f} M "
              f"vehicle-updates/s   avg delay {result['avg_delay_s']:.1f} s   {result['decisions']} decisions",
              flush=True)

    sumo = None
    if not args.no_sumo:
        from sumo_grid import bench_sumo, sumo_available

        if sumo_available():
            sumo = bench_sumo(rows=4, cols=4, q_veh_h=540.0, slow_fraction=0.2, duration_s=duration, seed=1)
            report["sumo"] = sumo
            print(f"SUMO {sumo['sumo_version']} actuated  {sumo['wall_s']:7.3f} s   "
                  f"{sumo['vehicles_inserted']} inserted, {sumo['vehicles_arrived']} arrived", flush=True)
            report["ratio_sumo_over_socsim"] = {n: sumo["wall_s"] / r["wall_s"] for n, r in report["socsim"].items()}
            # SUMO's work: vehicle-seconds of the trips that arrived (those still driving at the
            # end add more, so this is a lower bound and the per-update ratio an upper bound)
            sumo_updates = sumo["vehicles_arrived"] * sumo["avg_trip_duration_s"]
            report["sumo_vehicle_seconds_arrived"] = sumo_updates
            for n, ratio in report["ratio_sumo_over_socsim"].items():
                r = report["socsim"][n]
                per_update = r["vehicle_updates_per_s"] / (sumo_updates / sumo["wall_s"])
                print(f"ratio SUMO wall / socsim wall, {n:12s} {ratio:6.1f}x   "
                      f"(socsim does {r['vehicle_updates'] / sumo_updates:.1f}x SUMO's vehicle-seconds; "
                      f"per vehicle update ≤ {per_update:.0f}x)")
        else:
            print("SUMO not found (install the bench extra: pip install -e '.[bench]'); ratio not measured")

    write_report("sim", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
