"""Decision cost against the number of stages m (issue 16): every controller on the same 4 × 4
grid and demand with turning traffic (20 % left, 10 % right, q = 180 veh/h, f = 0.2, 1 h,
seed 1) under ``two-phase`` (m = 2), ``lead-lefts`` (m = 3) and ``protected-lefts`` (m = 4).

A run's wall time holds the plant and the decisions; fixed time decides nothing but a lookup,
so ``(wall − fixed's wall on the same stage set) / intersection-decisions`` is the cost of one
intersection's decision, and the ratio of each controller's wall to fixed's the overhead of its
decisions. The plant differs a little between controllers (different signals, different
queues), so these are estimates; every figure is measured in this run, best of ``--repeats``,
one core, kernels warm.

SUMO (the ``bench`` extra) runs the same grid and demand with the same turning shares in the
same invocation: netgenerate's grid with a left-turn lane before every junction
(``--turn-lanes 1``), routes drawn per vehicle by jtrrouter with the shares, SUMO's actuated
signals (bench/sumo_grid.py); the ratio SUMO wall / socsim wall is given for every controller
on two-phase signals (SUMO's actuated programs have their own phases). Results: stdout and
bench/results/stages-<stamp>.json.

    python bench/bench_stages.py [--repeats 3] [--hours 1] [--no-sumo]
"""

from __future__ import annotations

import argparse
import platform
import sys
from datetime import datetime, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))
sys.path.insert(0, str(HERE))

from bench_sim import time_socsim  # noqa: E402
from report import write_report  # noqa: E402

import core  # noqa: E402
from core.config import Scenario  # noqa: E402
from core.controllers import registry  # noqa: E402
from core.network import STAGE_SETS  # noqa: E402

STAGE_ORDER = ("two-phase", "lead-lefts", "protected-lefts")


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--hours", type=float, default=1.0)
    parser.add_argument("--controllers", default=",".join(registry.names()))
    parser.add_argument("--no-sumo", action="store_true", help="skip the SUMO side of the comparison")
    args = parser.parse_args(argv)
    names = args.controllers.split(",")
    if "fixed" not in names:
        names.insert(0, "fixed")
    base = Scenario(grid=(4, 4), q=180, slow_fraction=0.2, turn_left=0.2, turn_right=0.1,
                    duration_s=round(args.hours * 3600), seed=1)
    report = {"socsim_version": core.__version__, "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
              "machine": {"python": platform.python_version(), "processor": platform.processor() or platform.machine()},
              "scenario": base.to_dict(), "stages": {}}
    for stages in STAGE_ORDER:
        m = len(STAGE_SETS[stages])
        rows = {name: time_socsim(base.replace(controller=name, stages=stages), args.repeats) for name in names}
        fixed = rows["fixed"]["wall_s"]
        for name, row in rows.items():
            row["ratio_to_fixed"] = row["wall_s"] / fixed
            extra = row["wall_s"] - fixed
            row["us_per_decision"] = 1e6 * extra / row["decisions"] if name != "fixed" and row["decisions"] else None
            per = f"{row['us_per_decision']:7.2f} µs/decision" if row["us_per_decision"] is not None else " " * 18
            print(f"{stages:16s} m = {m}  {name:12s} {row['wall_s']:7.3f} s  × fixed {row['ratio_to_fixed']:5.2f}  "
                  f"{per}  delay {row['avg_delay_s']:.1f} s", flush=True)
        report["stages"][stages] = {"m": m, "controllers": rows}
    if not args.no_sumo:
        from sumo_grid import bench_sumo, sumo_available

        if sumo_available():
            sumo = bench_sumo(rows=4, cols=4, q_veh_h=base.q, slow_fraction=base.slow_fraction,
                              duration_s=base.duration_s, seed=1, turn_left=base.turn_left,
                              turn_right=base.turn_right)
            report["sumo"] = sumo
            two = report["stages"]["two-phase"]["controllers"]
            report["ratio_sumo_over_socsim_two_phase"] = {n: sumo["wall_s"] / r["wall_s"] for n, r in two.items()}
            print(f"SUMO {sumo['sumo_version']} actuated, turn lanes, jtrrouter routes  {sumo['wall_s']:7.3f} s  "
                  f"{sumo['vehicles_inserted']} inserted, {sumo['vehicles_arrived']} arrived, "
                  f"time loss {sumo['avg_time_loss_s']:.1f} s", flush=True)
            for n, ratio in report["ratio_sumo_over_socsim_two_phase"].items():
                print(f"ratio SUMO wall / socsim wall with turns, two-phase, {n:12s} {ratio:6.1f}x")
        else:
            print("SUMO not found (install the bench extra: pip install -e '.[bench]'); ratio not measured")
    write_report("stages", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
