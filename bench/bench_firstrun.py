"""First-run benchmark: from ``socsim serve`` start to the first live frame of the dashboard's
default scenario, on an empty kernel cache, against R measured in the same invocation.

Two cases, each a fresh service (``bench/service.py``, the background warm-up on: ``SOCSIM_WARMUP=all``)
on the same scratch kernel cache (``SOCSIM_KERNEL_CACHE``):

* **cold** — the cache is empty and Start is pressed as soon as the service answers (the page has
  loaded): ``POST /api/live`` with the dashboard's default scenario (``static/live-defaults.json``),
  then the session's WebSocket until its first ``frame`` (status messages say it waits for the
  warm-up meanwhile); the time from the server's start. Target ≤ 5 R.
* **warm** — a second service on the same cache, after the first one's warm-up finished: Start
  right after the service answers; the time from the server's start. Target ≤ 0.2 R.

R is the wall time of SUMO's 3 h run of the 4 x 4 bench grid (``bench/sumo_grid.py``, actuated,
q = 540; the ``bench`` extra), so the figures are ratios on this machine and day. Results:
stdout and bench/results/firstrun-<timestamp>.json (and latest-firstrun.json).

    python bench/bench_firstrun.py [--no-sumo] [--timeout 1200]
"""

from __future__ import annotations

import argparse
import json
import sys
import tempfile
import time
from pathlib import Path

HERE = Path(__file__).resolve().parent
sys.path.insert(0, str(HERE))
from report import write_report  # noqa: E402
from service import service  # noqa: E402
from sumo_grid import reference_wall_s  # noqa: E402

import httpx  # noqa: E402

DEFAULTS = json.loads((HERE.parent / "static" / "live-defaults.json").read_text())


def first_frame(url: str, t0: float, timeout: float) -> dict:
    """Start the default live session and wait for its first frame; seconds from ``t0``."""
    from websockets.sync.client import connect

    body = {"scenario": DEFAULTS["scenario"], "speed": DEFAULTS.get("speed", 10)}
    created = httpx.post(url + "/api/live", json=body, timeout=30).json()
    pressed = time.perf_counter() - t0
    statuses = 0
    with connect(url.replace("http", "ws") + created["ws"], open_timeout=30) as ws:
        deadline = time.perf_counter() + timeout
        while time.perf_counter() < deadline:
            msg = json.loads(ws.recv(timeout=max(1.0, deadline - time.perf_counter())))
            if msg.get("type") == "status":
                statuses += 1
            if msg.get("type") == "frame":
                return {"start_pressed_s": pressed, "first_frame_s": time.perf_counter() - t0,
                        "status_messages": statuses}
    raise SystemExit(f"no frame within {timeout} s")


def wait_ready(url: str, timeout: float) -> float:
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < timeout:
        kernels = httpx.get(url + "/api/health", timeout=10).json().get("kernels", {})
        if kernels.get("state") in ("ready", "failed", "off"):
            return time.perf_counter() - t0
        time.sleep(1.0)
    raise SystemExit("the warm-up did not finish")


def case(cache: str, timeout: float, wait_warmup: bool) -> dict:
    t0 = time.perf_counter()
    with service({"SOCSIM_WARMUP": "all", "SOCSIM_KERNEL_CACHE": cache}) as (_proc, url, _port):
        answered = time.perf_counter() - t0
        out = first_frame(url, t0, timeout)
        out["service_answered_s"] = answered
        if wait_warmup:
            out["warmup_rest_s"] = wait_ready(url, timeout)
    return out


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--no-sumo", action="store_true")
    parser.add_argument("--timeout", type=float, default=1200.0)
    args = parser.parse_args(argv)
    r_ref = None if args.no_sumo else reference_wall_s()
    if r_ref:
        print(f"R = SUMO's 3 h 4 x 4 run, wall: {r_ref:.1f} s")
    with tempfile.TemporaryDirectory(prefix="socsim-firstrun-") as cache:
        cold = case(cache, args.timeout, wait_warmup=True)
        warm = case(cache, args.timeout, wait_warmup=False)
    report = {"sumo_R_s": r_ref, "scenario": DEFAULTS["scenario"], "cold": cold, "warm": warm}
    for name, res, target in (("cold", cold, 5.0), ("warm", warm, 0.2)):
        ratio = res["first_frame_s"] / r_ref if r_ref else None
        res["ratio_to_R"] = ratio
        print(f"{name}: serve start -> first frame {res['first_frame_s']:.1f} s"
              + (f" = {ratio:.2f} R (target <= {target} R)" if ratio else "")
              + f"; {res['status_messages']} status messages before it")
    write_report("firstrun", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
