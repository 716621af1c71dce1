"""A socsim service started for a benchmark: its own SQLite file in a scratch folder, a free
port on the loopback, uvicorn in its own process group, stopped (SIGTERM, then SIGKILL) on exit."""

from __future__ import annotations

import contextlib
import os
import signal
import socket
import subprocess
import sys
import tempfile
import time
from pathlib import Path
from typing import Iterator

import httpx

REPO = Path(__file__).resolve().parents[1]


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


@contextlib.contextmanager
def service(env: dict, prefix: str = "socsim-bench-") -> Iterator[tuple[subprocess.Popen, str, int]]:
    """``(server process, base URL, port)`` of a service with the ``SOCSIM_*`` settings ``env``, once its
    health answers (SystemExit naming the log if it does not within 60 s)."""
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    with tempfile.TemporaryDirectory(prefix=prefix) as tmp:
        full = {**os.environ, "SOCSIM_DATABASE_URL": f"sqlite:///{tmp}/bench.db", "SOCSIM_PORT": str(port),
                "SOCSIM_HOST": "127.0.0.1", "SOCSIM_WARMUP": "off", **env}   # the benchmarks load the kernels themselves
        with open(Path(tmp) / "server.log", "wb") as log:
            server = subprocess.Popen([sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1",
                                       "--port", str(port), "--log-level", "warning"],
                                      cwd=REPO, env=full, stdout=log, stderr=subprocess.STDOUT,
                                      start_new_session=True)
            try:
                deadline = time.monotonic() + 60
                while True:
                    try:
                        if httpx.get(url + "/api/health", timeout=1).status_code == 200:
                            break
                    except httpx.HTTPError:
                        pass
                    if time.monotonic() > deadline or server.poll() is not None:
                        raise SystemExit(f"server did not start; see {log.name}")
                    time.sleep(0.2)
                yield server, url, port
            finally:
                if server.poll() is None:
                    os.killpg(server.pid, signal.SIGTERM)
                    try:
                        server.wait(20)
                    except subprocess.TimeoutExpired:
                        os.killpg(server.pid, signal.SIGKILL)
