"""Frame rate of the live session engine: server frames per second and bytes per frame.

For each grid, one live run (``app.live.LiveRun``: the simulation plus the decision records the
frames carry) is warmed up for ``--warmup-s`` simulated seconds so that the network is
loaded, then ``--frames`` frames are produced the way a session at ``--step-s`` simulated
seconds per frame produces them: ``sim.step(n)`` with the reading of its decision records, the
snapshot (all vehicles, signals, decision records, running measures) and its JSON encoding. Full detail: every vehicle in every frame. Reported
per grid: frames/s (step + snapshot + encoding), the encoding-only rate, bytes per frame and
vehicles per frame; targets ≥ 20 frames/s on 4 × 4 and ≥ 10 on 16 × 16. Results: stdout and
bench/results/live-<timestamp>.json (and latest-live.json).

    python bench/bench_live.py [--grids 4x4,16x16] [--frames 200] [--warmup-s 900] [--step-s 1] [--controller soc2m]
"""

from __future__ import annotations

import argparse
import platform
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE.parent))

import core  # noqa: E402
from app.live import Frame, LiveRun  # noqa: E402
from core.config import Scenario  # noqa: E402

TARGETS = {(4, 4): 20.0, (16, 16): 10.0}


def bench_grid(grid, frames: int, warmup_s: int, controller: str, detection: str, step_s: int = 1) -> dict:
    scenario = Scenario(grid=grid, controller=controller, detection=detection,
                        duration_s=warmup_s + frames * step_s + 10)
    run = LiveRun(scenario)
    run.advance(warmup_s)
    sizes, vehicles, encode_s = [], [], []
    t0 = time.perf_counter()
    for _ in range(frames):
        run.advance(step_s)
        frame = Frame({"type": "frame", "seq": 0, "t": run.sim.t, "paused": False, "finished": False,
                       "speed": None, "runs": [run.snapshot()]})
        e0 = time.perf_counter()
        text = frame.text()
        encode_s.append(time.perf_counter() - e0)
        sizes.append(len(text.encode()))
        vehicles.append(frame.data["runs"][0]["n_veh"])
    wall = time.perf_counter() - t0
    fps = frames / wall
    target = TARGETS.get(tuple(grid))
    return {"grid": f"{grid[0]}x{grid[1]}", "controller": controller, "detection": detection, "frames": frames,
            "warmup_s": warmup_s, "step_s": step_s, "frames_per_s": round(fps, 1),
            "encode_only_frames_per_s": round(1 / statistics.mean(encode_s), 1),
            "bytes_per_frame_mean": round(statistics.mean(sizes)), "bytes_per_frame_max": max(sizes),
            "vehicles_per_frame_mean": round(statistics.mean(vehicles)),
            "target_frames_per_s": target, "meets_target": None if target is None else fps >= target}


def main(argv=None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--grids", default="4x4,16x16")
    ap.add_argument("--frames", type=int, default=200)
    ap.add_argument("--warmup-s", type=int, default=900)
    ap.add_argument("--step-s", type=int, default=1, help="simulated seconds per frame")
    ap.add_argument("--controller", default="soc2m")
    ap.add_argument("--detection", default="vsn")
    args = ap.parse_args(argv)
    grids = [tuple(int(x) for x in g.lower().split("x")) for g in args.grids.split(",")]
    results = []
    for grid in grids:
        r = bench_grid(grid, args.frames, args.warmup_s, args.controller, args.detection, args.step_s)
        results.append(r)
        print(f"{r['grid']:>6} {r['controller']}/{r['detection']}: {r['frames_per_s']:7.1f} frames/s "
              f"(encoding alone {r['encode_only_frames_per_s']:.0f}/s), {r['bytes_per_frame_mean']:,} bytes/frame, "
              f"{r['vehicles_per_frame_mean']:,} vehicles; target {r['target_frames_per_s']} → "
              f"{'met' if r['meets_target'] else 'NOT met' if r['meets_target'] is False else '–'}")
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    out = {"benchmark": "live", "when": stamp, "version": core.__version__, "python": platform.python_version(),
           "machine": platform.machine(), "args": vars(args), "results": results}
    write_report("live", out)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
