"""Load check of the hardened service: ``GET /api/health`` latency while unauthenticated
55 MB bodies are being sent and 200 Server-Sent Events streams are open (issue 15).

A real server (``uvicorn app.main:app``, SQLite in a temporary folder, ``SOCSIM_API_TOKEN``
set, ``SOCSIM_MAX_EVENT_STREAMS=--streams``) runs one long job on one worker, so that its event
streams stay open. Three windows of ``--seconds`` each, one client polling health every
``--interval`` seconds on a keep-alive connection: idle; with ``--uploaders`` clients sending
55 MB bodies without a token, one after the other (each answered 401 from its headers); with
those and ``--streams`` event streams open on the job. Also reported: how fast the uploads were
answered and how much of each body the server took, the streams accepted and refused
(``--streams`` + 10 are asked for: the last 10 get 429), and the server's memory. Results:
stdout and bench/results/hardening-<timestamp>.json (and latest-hardening.json).

    python bench/bench_hardening.py [--seconds 10] [--streams 200] [--uploaders 2] [--interval 0.05]
"""

from __future__ import annotations

import argparse
import asyncio
import json
import os
import platform
import statistics
import sys
import time
from datetime import datetime, timezone
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402
from service import service  # noqa: E402

import httpx  # noqa: E402

HERE = Path(__file__).resolve().parent
REPO = HERE.parent
TOKEN = "bench-token"
BODY = 55_000_000


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return round(int(line.split()[1]) / 1024, 1)
    return float("nan")


def summary(values_s: list[float]) -> dict:
    ms = sorted(v * 1000 for v in values_s)
    if not ms:
        return {"n": 0}

    def pct(q: float) -> float:
        k = (len(ms) - 1) * q
        lo, hi = int(k), min(int(k) + 1, len(ms) - 1)
        return round(ms[lo] + (ms[hi] - ms[lo]) * (k - lo), 2)

    return {"n": len(ms), "p50": pct(0.5), "p99": pct(0.99), "max": round(ms[-1], 2),
            "mean": round(statistics.fmean(ms), 2)}


async def poll_health(port: int, seconds: float, interval: float) -> list[float]:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    request = f"GET /api/health HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode()
    out = []
    until = time.perf_counter() + seconds
    while time.perf_counter() < until:
        start = time.perf_counter()
        writer.write(request)
        head = await reader.readuntil(b"\r\n\r\n")
        length = next(int(line.split(b":", 1)[1]) for line in head.split(b"\r\n")
                      if line.lower().startswith(b"content-length:"))
        await reader.readexactly(length)
        out.append(time.perf_counter() - start)
        await asyncio.sleep(max(0.0, interval - (time.perf_counter() - start)))
    writer.close()
    return out


async def uploader(port: int, stop: asyncio.Event, answers: list) -> None:
    """Unauthenticated 55 MB bodies, one after the other: (status, seconds to the answer, bytes taken)."""
    chunk = b"x" * 65536
    while not stop.is_set():
        start = time.perf_counter()
        reader, writer = await asyncio.open_connection("127.0.0.1", port)
        writer.write(f"POST /api/jobs HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\nContent-Type: application/json\r\n"
                     f"Content-Length: {BODY}\r\n\r\n".encode())
        sent, status = 0, None
        read = asyncio.ensure_future(reader.readuntil(b"\r\n\r\n"))
        try:
            while sent < BODY and not read.done():
                writer.write(chunk)
                await writer.drain()
                sent += len(chunk)
            head = await asyncio.wait_for(read, 30)
            status = int(head.split(b" ", 2)[1])
        except (OSError, asyncio.IncompleteReadError, asyncio.TimeoutError):
            if read.done() and not read.cancelled() and read.exception() is None:
                status = int(read.result().split(b" ", 2)[1])
        read.cancel()
        answers.append((status, time.perf_counter() - start, sent))
        writer.close()


async def open_stream(port: int, job_id: int, hold: asyncio.Event, codes: list) -> None:
    reader, writer = await asyncio.open_connection("127.0.0.1", port)
    writer.write(f"GET /api/jobs/{job_id}/events HTTP/1.1\r\nHost: 127.0.0.1:{port}\r\n\r\n".encode())
    head = await reader.readuntil(b"\r\n\r\n")
    codes.append(int(head.split(b" ", 2)[1]))
    drain = asyncio.ensure_future(reader.read(1 << 20))
    while not hold.is_set():
        await asyncio.wait([drain, asyncio.ensure_future(hold.wait())], return_when=asyncio.FIRST_COMPLETED)
        if drain.done():
            if not drain.result():
                break
            drain = asyncio.ensure_future(reader.read(1 << 20))
    drain.cancel()
    writer.close()


async def measure(port: int, job_id: int, args) -> dict:
    out = {"idle": summary(await poll_health(port, args.seconds, args.interval))}
    stop, answers = asyncio.Event(), []
    ups = [asyncio.ensure_future(uploader(port, stop, answers)) for _ in range(args.uploaders)]
    out["uploads"] = summary(await poll_health(port, args.seconds, args.interval))
    hold, codes = asyncio.Event(), []
    streams = [asyncio.ensure_future(open_stream(port, job_id, hold, codes)) for _ in range(args.streams + 10)]
    await asyncio.sleep(2.0)   # every stream connected
    out["uploads_and_streams"] = summary(await poll_health(port, args.seconds, args.interval))
    stop.set()
    hold.set()
    await asyncio.gather(*ups, *streams, return_exceptions=True)
    out["upload_answers"] = {"n": len(answers), "statuses": sorted({a[0] for a in answers if a[0] is not None}),
                             "seconds_to_answer": summary([a[1] for a in answers]),
                             "max_body_bytes_written_before_the_answer": max((a[2] for a in answers), default=0)}
    out["streams"] = {"asked": args.streams + 10, "accepted": codes.count(200), "refused_429": codes.count(429)}
    return out


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--seconds", type=float, default=10.0)
    parser.add_argument("--streams", type=int, default=200)
    parser.add_argument("--uploaders", type=int, default=2)
    parser.add_argument("--interval", type=float, default=0.05)
    parser.add_argument("--out", default=str(HERE / "results"))
    args = parser.parse_args()

    env = {"SOCSIM_WORKERS": "1", "SOCSIM_API_TOKEN": TOKEN, "SOCSIM_MAX_EVENT_STREAMS": str(args.streams),
           "SOCSIM_VISER_PORT": "0", "SOCSIM_MAX_DURATION_S": "21600"}
    with service(env, prefix="socsim-bench-hardening-") as (server, url, port):
        body = {"scenario": {"grid": [16, 16], "duration_s": 21600}, "runs": 50}
        job_id = httpx.post(url + "/api/jobs", json=body, timeout=10,
                            headers={"Authorization": f"Bearer {TOKEN}"}).json()["id"]
        rss_before = rss_mb(server.pid)
        result = asyncio.run(measure(port, job_id, args))
        result["server_rss_mb"] = {"before": rss_before, "after": rss_mb(server.pid)}
        httpx.delete(f"{url}/api/jobs/{job_id}", timeout=10, headers={"Authorization": f"Bearer {TOKEN}"})

    report = {"benchmark": "hardening-health-latency", "when": datetime.now(timezone.utc).isoformat(timespec="seconds"),
              "machine": {"cpus": os.cpu_count(), "python": platform.python_version(), "platform": platform.platform()},
              "seconds": args.seconds, "interval_s": args.interval, "uploaders": args.uploaders,
              "body_bytes": BODY, "health_latency_ms": {k: result[k] for k in ("idle", "uploads", "uploads_and_streams")},
              **{k: v for k, v in result.items() if k not in ("idle", "uploads", "uploads_and_streams")}}
    print(json.dumps(report, indent=2))
    write_report("hardening", report, Path(args.out))
    ok = (report["upload_answers"]["statuses"] == [401] and report["streams"]["accepted"] == args.streams
          and report["streams"]["refused_429"] == 10)
    return 0 if ok else 1


if __name__ == "__main__":
    sys.exit(main())
