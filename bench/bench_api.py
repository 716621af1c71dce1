"""Load check of the web service: 50 concurrent clients poll ``GET /api/jobs/{id}`` while a
sweep keeps every core simulating; reports p50/p99 latency (target: p99 < 50 ms).

A real server (``uvicorn app.main:app``, SQLite in a temporary folder, the local worker pool
with one worker per core) runs a sweep of 8 × 8-grid, 6 h runs sized to outlast the
measurement. Once its workers are busy, ``--clients`` asyncio clients (one httpx connection
pool) each request the job's status, wait ``--interval`` seconds, and again, for
``--seconds`` (after a 2 s warm-up in which they connect). Latency is measured at the client, from sending the request to the parsed
answer, so it includes the load generator's own scheduling on the same loaded machine (a
pessimistic figure). Results: stdout and bench/results/api-<timestamp>.json (and
latest-api.json).

    python bench/bench_api.py [--clients 50] [--seconds 20] [--interval 0.1] [--workers N]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import random
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402
from service import service  # noqa: E402

import httpx

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
RUN_S = 2.0  # about one 8 x 8, 6 h run on one core
WARM_UP_S = 2.0  # the clients poll this long before latencies count


def cpu_times() -> tuple[int, int]:
    """(busy, total) jiffies of all cores, from /proc/stat (Linux)."""
    try:
        fields = [int(x) for x in Path("/proc/stat").read_text().split("\n", 1)[0].split()[1:]]
    except OSError:
        return 0, 0
    idle = fields[3] + (fields[4] if len(fields) > 4 else 0)
    return sum(fields) - idle, sum(fields)


def percentile(sorted_values: list[float], q: float) -> float:
    if not sorted_values:
        return float("nan")
    k = (len(sorted_values) - 1) * q
    lo, hi = int(k), min(int(k) + 1, len(sorted_values) - 1)
    return sorted_values[lo] + (sorted_values[hi] - sorted_values[lo]) * (k - lo)


async def poll(host: str, port: int, path: str, since: float, until: float, interval: float, out: list,
               errors: list):
    """One client: a keep-alive HTTP/1.1 connection, GET, read the whole answer, wait, again.

    A minimal client on asyncio streams, so that the load generator costs far less CPU than
    the server it measures (httpx's async pool costs milliseconds per request at this
    concurrency, which would be measured as server latency)."""
    request = f"GET {path} HTTP/1.1\r\nHost: {host}:{port}\r\nAccept: application/json\r\n\r\n".encode()
    reader = writer = None
    await asyncio.sleep(random.uniform(0.0, interval))  # clients poll independently, not in lock-step
    while time.perf_counter() < until:
        start = time.perf_counter()
        try:
            if writer is None:
                reader, writer = await asyncio.open_connection(host, port)
            writer.write(request)
            head = await reader.readuntil(b"\r\n\r\n")
            status = int(head.split(b" ", 2)[1])
            length = 0
            for line in head.split(b"\r\n")[1:]:
                if line.lower().startswith(b"content-length:"):
                    length = int(line.split(b":", 1)[1])
            body = await reader.readexactly(length)
            json.loads(body)
            if status != 200:
                errors.append(status)
            elif start >= since:
                out.append((time.perf_counter() - start, start))
        except (OSError, asyncio.IncompleteReadError, ValueError) as err:
            errors.append(type(err).__name__)
            if writer is not None:
                writer.close()
            reader = writer = None
        await asyncio.sleep(max(0.0, interval - (time.perf_counter() - start)))
    if writer is not None:
        writer.close()


async def load(port: int, job_id: int, clients: int, seconds: float, interval: float) -> tuple[list, list]:
    latencies: list[float] = []
    errors: list = []
    since = time.perf_counter() + WARM_UP_S  # connections opened, server threads and pools warm
    until = since + seconds
    await asyncio.gather(*(poll("127.0.0.1", port, f"/api/jobs/{job_id}", since, until, interval, latencies, errors)
                           for _ in range(clients)))
    return latencies, errors


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--clients", type=int, default=50)
    parser.add_argument("--seconds", type=float, default=20.0, help="measurement window (default 20)")
    parser.add_argument("--interval", type=float, default=0.1, help="each client's poll period, s (default 0.1)")
    parser.add_argument("--workers", type=int, default=os.cpu_count() or 1, help="simulation workers (all cores)")
    parser.add_argument("--idle", action="store_true", help="reference: the same load with no sweep running")
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args()

    env = {"SOCSIM_WORKERS": str(args.workers), "SOCSIM_API_TOKEN": "", "SOCSIM_MAX_RUNS_PER_JOB": "100000",
           "SOCSIM_MAX_GRID": "8"}
    with service(env, prefix="socsim-bench-api-") as (_server, url, port):
        runs = max(4, int(args.workers * (args.seconds + 20) / RUN_S) + args.workers)
        body = {"scenario": {"grid": [8, 8], "duration_s": 21600, "controller": "fixed"}, "runs": runs}
        job = httpx.post(url + "/api/jobs", json=body, timeout=10).json()
        job_id = job["id"]
        if args.idle:
            httpx.delete(f"{url}/api/jobs/{job_id}", timeout=10)
        # wait until the workers are simulating (started, kernels loaded, first runs under way)
        deadline = time.monotonic() + 120
        while not args.idle and httpx.get(f"{url}/api/jobs/{job_id}", timeout=5).json()["status"] != "running":
            if time.monotonic() > deadline:
                raise SystemExit("the sweep did not start")
            time.sleep(0.2)
        time.sleep(3.0)
        before = httpx.get(f"{url}/api/jobs/{job_id}", timeout=5).json()["done_runs"]
        busy0, total0 = cpu_times()
        latencies, errors = asyncio.run(load(port, job_id, args.clients, args.seconds, args.interval))
        busy1, total1 = cpu_times()
        after = httpx.get(f"{url}/api/jobs/{job_id}", timeout=5).json()
        httpx.delete(f"{url}/api/jobs/{job_id}", timeout=10)

    if os.environ.get("BENCH_DEBUG"):
        t0 = min(t for _, t in latencies)
        worst = sorted(latencies, reverse=True)[:15]
        print("worst (ms @ s):", [(round(x * 1000, 1), round(t - t0, 2)) for x, t in worst], file=sys.stderr)
        buckets: dict = {}
        for x, t in latencies:
            buckets.setdefault(int((t - t0) * 2), []).append(x * 1000)
        print("median per 0.5 s:", [round(statistics.median(v), 1) for _, v in sorted(buckets.items())],
              file=sys.stderr)
    lat = sorted(x * 1000 for x, _ in latencies)
    cpu = (busy1 - busy0) / (total1 - total0) if total1 > total0 else None
    result = {
        "benchmark": "api-status-latency-idle" if args.idle else "api-status-latency-under-load",
        "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
        "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
        "clients": args.clients, "seconds": args.seconds, "interval_s": args.interval, "workers": args.workers,
        "requests": len(lat), "errors": len(errors), "requests_per_s": round(len(lat) / args.seconds, 1),
        "latency_ms": {"p50": round(percentile(lat, 0.50), 2), "p90": round(percentile(lat, 0.90), 2),
                       "p99": round(percentile(lat, 0.99), 2), "max": round(lat[-1], 2) if lat else None,
                       "mean": round(statistics.fmean(lat), 2) if lat else None},
        "target_p99_ms": 50, "p99_ok": bool(lat) and percentile(lat, 0.99) < 50,
        "machine_cpu_busy_share": round(cpu, 3) if cpu is not None else None,
        "sweep": {"total_runs": after["total_runs"], "runs_done_during_window": after["done_runs"] - before,
                  "scenario": body["scenario"]},
    }
    print(json.dumps(result, indent=2))
    write_report("api", result, Path(args.out), latest="latest-api-idle.json" if args.idle else "latest-api.json")
    return 0 if lat and not errors else 1


if __name__ == "__main__":
    sys.exit(main())
