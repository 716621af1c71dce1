"""Compile-time benchmark: what a cold start compiles, kernel by kernel, with numba's compile events.

One process, an empty kernel cache (a scratch ``NUMBA_CACHE_DIR``): the controllers are run one
after another for one simulated second on the dashboard's default scenario (4 × 4, RVD, q = 300),
each with every detection it uses (RVD, VSN), serial (and, with ``--threads``, threaded). Every
``numba:compile`` event is recorded with its wall time; a kernel compiled inside another's type
inference is that caller's child, so each kernel's *own* time is its wall minus its children's.
A kernel is charged to the first controller that needed it: the table reads "what this controller
adds to a process that already ran the ones above it". ``--order`` picks that order.

Beside it, R: the wall time of SUMO's 3 h run of the 4 × 4 bench grid (``bench/sumo_grid.py``,
actuated, q = 540), measured in the same invocation where ``eclipse-sumo`` is installed (the
``bench`` extra), so every figure is also a ratio to R.

Results go to stdout and to bench/results/compile-<timestamp>.json (and latest-compile.json).

    python bench/bench_compile.py [--order soc2m,fixed,...] [--threads] [--no-sumo] [--top 25]
"""

from __future__ import annotations

import argparse
import json
import os
import subprocess
import sys
import tempfile
import time
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(ROOT))  # this checkout's core, not an installed one
sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py

DEFAULT_ORDER = "soc2m,socm,soc2,soc,sotl,maxpressure,fixed"


def _child(order: list[str], threads: bool) -> dict:
    """Runs in the scratch-cache process: compile everything, return the events."""
    from numba.core import event

    records: list[dict] = []
    stack: list[dict] = []

    class Recorder(event.Listener):
        def on_start(self, ev):
            disp = ev.data["dispatcher"]
            fn = disp.py_func
            stack.append({"kernel": f"{fn.__module__}.{fn.__qualname__}",
                          "args": str(ev.data["args"])[:200], "t0": time.process_time(), "children_s": 0.0})

        def on_end(self, ev):
            rec = stack.pop()
            rec["total_s"] = time.process_time() - rec.pop("t0")  # CPU seconds: compiling is serial
            rec["own_s"] = rec["total_s"] - rec.pop("children_s")
            if stack:
                stack[-1]["children_s"] += rec["total_s"]
            rec["owner"] = current[0]
            records.append(rec)

    current = [""]
    from core.config import Scenario
    from core.controllers import registry
    from core.simulation import Simulation

    per_controller = {}
    with event.install_listener("numba:compile", Recorder()):
        for name in order:
            cls = registry.get(name)
            detections = ["rvd", "vsn"] if cls.uses_detection else ["rvd"]
            start = time.process_time()
            for det in detections:
                for th in ([1, 2] if threads else [1]):
                    current[0] = name
                    sc = Scenario(controller=name, q=300, detection=det, duration_s=1, seed=1)
                    Simulation(sc, threads=th).run()
            per_controller[name] = time.process_time() - start
    return {"records": records, "per_controller_wall_s": per_controller}


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--order", default=DEFAULT_ORDER)
    parser.add_argument("--threads", action="store_true", help="also run each controller with 2 threads")
    parser.add_argument("--no-sumo", action="store_true", help="skip the SUMO reference R")
    parser.add_argument("--top", type=int, default=25)
    parser.add_argument("--child", help=argparse.SUPPRESS)
    args = parser.parse_args(argv)
    order = args.order.split(",")
    if args.child:
        Path(args.child).write_text(json.dumps(_child(order, args.threads)))
        return 0

    from report import write_report
    from sumo_grid import reference_wall_s

    with tempfile.TemporaryDirectory(prefix="socsim-compile-") as tmp:
        out = Path(tmp) / "events.json"
        env = {**os.environ, "NUMBA_CACHE_DIR": str(Path(tmp) / "cache"), "SOCSIM_KERNEL_CACHE": str(Path(tmp) / "cache")}
        cmd = [sys.executable, __file__, "--order", args.order, "--child", str(out)]
        if args.threads:
            cmd.append("--threads")
        start = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, env=env, check=True)
        total = time.perf_counter() - start
        data = json.loads(out.read_text())
    records = data["records"]
    kernels: dict[str, dict] = {}
    for r in records:
        k = kernels.setdefault(r["kernel"], {"kernel": r["kernel"], "own_s": 0.0, "specialisations": 0,
                                             "owner": r["owner"], "signatures": []})
        k["own_s"] += r["own_s"]
        k["specialisations"] += 1
        k["signatures"].append(r["args"])
    table = sorted(kernels.values(), key=lambda k: -k["own_s"])
    by_owner: dict[str, float] = {}
    for k in table:
        by_owner[k["owner"]] = by_owner.get(k["owner"], 0.0) + k["own_s"]
    r_ref = None if args.no_sumo else reference_wall_s()
    print(f"cold process, every controller in the order {args.order}: {total:.1f} s wall"
          + (f" ({total / r_ref:.2f} R; R = SUMO 3 h 4x4 = {r_ref:.1f} s)" if r_ref else ""))
    print(f"{len(table)} kernels compiled, {sum(k['specialisations'] for k in table)} specialisations")
    print("controller   first-run CPU (s)   compile own CPU (s)")
    for name in order:
        print(f"  {name:11s} {data['per_controller_wall_s'][name]:10.1f} {by_owner.get(name, 0.0):16.1f}")
    print(f"top {args.top} kernels by own compile time:")
    for k in table[:args.top]:
        print(f"  {k['own_s']:7.1f} s  x{k['specialisations']}  {k['kernel']}  (first for {k['owner']})")
    write_report("compile", {"order": order, "threads": args.threads, "total_wall_s": total, "sumo_R_s": r_ref,
                             "per_controller_cpu_s": data["per_controller_wall_s"], "per_controller_compile_cpu_s": by_owner,
                             "kernels": table})
    return 0


if __name__ == "__main__":
    sys.exit(main())
