"""Before / after: socsim's run time per controller on two source trees, interleaved.

A change to the kernels must not slow the paper's grid down (issue 29: every controller's 4 × 4
wall within 5 %). Timing two checkouts one after the other mixes the change with the machine's
drift; this bench keeps one warm worker process per tree (kernels compiled or loaded from the
cache first) and alternates them, controller by controller, round by round, so both see the same
machine. It reports, per controller, the best wall of each tree and the ratio after / before.

    git worktree add /tmp/base <commit>
    python bench/bench_ab.py --before /tmp/base [--after .] [--rounds 4] [--repeats 3] [--grid 4]

Results go to stdout and to bench/results/ab-<timestamp>.json.
"""

from __future__ import annotations

import argparse
import json
import subprocess
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

HERE = Path(__file__).resolve().parent

WORKER = r"""
import json, sys, time
sys.path.insert(0, sys.argv[1])
from core.config import Scenario
from core.simulation import Simulation
base = json.loads(sys.argv[2])
repeats = int(sys.argv[3])
for line in sys.stdin:
    job = json.loads(line)
    sc = Scenario(**{**base, **job})
    Simulation(sc.replace(duration_s=60)).run()          # warm: compiled or loaded kernels
    walls = []
    for _ in range(repeats):
        sim = Simulation(sc)
        t0 = time.perf_counter()
        m = sim.run().measures
        walls.append(time.perf_counter() - t0)
    print(json.dumps({"walls": walls, "delay": m["avg_delay_s"], "completed": m["vehicles_completed"]}), flush=True)
"""


def _worker(tree: Path, base: dict, repeats: int) -> subprocess.Popen:
    return subprocess.Popen([sys.executable, "-c", WORKER, str(tree.resolve()), json.dumps(base), str(repeats)],
                            stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True, cwd=str(tree))


def _ask(proc: subprocess.Popen, job: dict) -> dict:
    proc.stdin.write(json.dumps(job) + "\n")
    proc.stdin.flush()
    line = proc.stdout.readline()
    if not line:
        raise RuntimeError("a worker died (see its error above)")
    return json.loads(line)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--before", required=True, type=Path, help="the source tree to compare against")
    parser.add_argument("--after", default=HERE.parent, type=Path, help="the changed tree (default: this one)")
    parser.add_argument("--rounds", type=int, default=4)
    parser.add_argument("--repeats", type=int, default=3, help="runs per controller per round (best counts)")
    parser.add_argument("--grid", type=int, default=4)
    parser.add_argument("--hours", type=float, default=3.0)
    parser.add_argument("--controllers", default="fixed,maxpressure,sotl,soc,soc2,socm,soc2m")
    args = parser.parse_args()
    base = {"grid": [args.grid, args.grid], "q": 540, "slow_fraction": 0.2, "duration_s": int(args.hours * 3600),
            "seed": 1}
    trees = {"before": args.before, "after": args.after}
    workers = {k: _worker(t, base, args.repeats) for k, t in trees.items()}
    best = {k: {} for k in trees}
    same = {}
    try:
        for r in range(args.rounds):
            for c in args.controllers.split(","):
                order = ("before", "after") if r % 2 == 0 else ("after", "before")
                out = {k: _ask(workers[k], {"controller": c}) for k in order}
                for k in trees:
                    best[k][c] = min(best[k].get(c, float("inf")), min(out[k]["walls"]))
                same[c] = out["before"]["delay"] == out["after"]["delay"]
                print(f"round {r + 1} {c:12s} before {min(out['before']['walls']):7.3f} s  after "
                      f"{min(out['after']['walls']):7.3f} s", flush=True)
    finally:
        for p in workers.values():
            p.stdin.close()
            p.wait()
    rows = {c: {"before_s": best["before"][c], "after_s": best["after"][c],
                "ratio": best["after"][c] / best["before"][c], "same_result": same[c]} for c in best["after"]}
    print("\ncontroller     after / before   same result")
    for c, row in rows.items():
        print(f"{c:12s} {row['ratio']:8.3f}        {row['same_result']}")
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    out = HERE / "results" / f"ab-{stamp}.json"
    out.write_text(json.dumps({"when": stamp, "scenario": base, "rounds": args.rounds, "repeats": args.repeats,
                               "before": str(args.before), "after": str(args.after), "controllers": rows,
                               "measured": time.strftime("%Y-%m-%d %H:%M:%S")}, indent=2))
    print(f"\nwrote {out}")


if __name__ == "__main__":
    main()
