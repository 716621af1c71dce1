"""Fixtures for the service tests: an app on a temporary SQLite file, a live uvicorn server."""

from __future__ import annotations

import sys

import os
import socket
import sqlite3
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def make_settings(tmp_path, **overrides):
    from app.settings import Settings

    values = dict(database_url=f"sqlite:///{tmp_path / 'socsim.db'}", workers=1, max_concurrent_jobs=2,
                  max_runs_per_job=50, max_grid=4, max_duration_s=3600, poll_s=0.05, api_token=None,
                  dask_scheduler=None, cors_origins=[], viser_port=0, warmup="off", warmup_function=None)
    values.update(overrides)
    return Settings(**values)


def serial_executor(_n_runs):
    from app.lab.executors import SerialExecutor

    return SerialExecutor()


@pytest.fixture
def settings(tmp_path):
    return make_settings(tmp_path)


@pytest.fixture
def client(settings):
    from fastapi.testclient import TestClient

    from app.main import create_app

    with TestClient(create_app(settings, make_executor=serial_executor)) as c:
        yield c


def wait_status(client, job_id, statuses=("done", "failed", "cancelled"), timeout=60.0):
    deadline = time.monotonic() + timeout
    while True:
        job = client.get(f"/api/jobs/{job_id}").json()
        if job["status"] in statuses:
            return job
        if time.monotonic() > deadline:
            raise AssertionError(f"job {job_id} still {job['status']} after {timeout} s: {job}")
        time.sleep(0.05)


def free_port() -> int:
    with socket.socket() as s:
        s.bind(("127.0.0.1", 0))
        return s.getsockname()[1]


class LiveServer:
    """``uvicorn app.main:app`` in its own process group, configured through SOCSIM_* (the kernels'
    warm-up off unless ``SOCSIM_WARMUP`` is given: the test session has compiled them already)."""

    def __init__(self, tmp_path, **env):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {**os.environ, "SOCSIM_DATABASE_URL": f"sqlite:///{tmp_path / 'live.db'}",
                    "SOCSIM_PORT": str(self.port), "SOCSIM_POLL_S": "0.1", "SOCSIM_VISER_PORT": "0", "SOCSIM_WARMUP": "off",
                    "SOCSIM_WARMUP_FUNCTION": "", **{k: str(v) for k, v in env.items()}}
        if "SOCSIM_API_TOKEN" not in env:
            self.env.pop("SOCSIM_API_TOKEN", None)
        self.log = open(tmp_path / f"server-{self.port}.log", "ab")
        self.proc = None

    def start(self, timeout=60.0):
        import httpx

        self.proc = subprocess.Popen(
            [sys.executable, "-m", "uvicorn", "app.main:app", "--host", "127.0.0.1", "--port", str(self.port)],
            cwd=REPO, env=self.env, stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise RuntimeError(f"server exited with {self.proc.returncode}; see {self.log.name}")
            try:
                if httpx.get(self.url + "/api/health", timeout=1.0).status_code == 200:
                    return self
            except httpx.HTTPError:
                pass
            time.sleep(0.1)
        raise RuntimeError("server did not come up")

    def kill(self):
        """SIGKILL the server and its worker processes at once (a crash)."""
        import signal

        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGKILL)
            self.proc.wait(10)

    def stop(self):
        import signal

        if self.proc is not None and self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(15)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        self.log.close()


@pytest.fixture
def live_server(tmp_path):
    servers = []

    def start(**env):
        server = LiveServer(tmp_path, **env).start()
        servers.append(server)
        return server

    yield start
    for server in servers:
        server.stop()


# -- processes (Linux /proc): a server's pool workers and resource tracker ----------------------
def _stat(pid: int):
    """(state, ppid) of a process, None if it is gone."""
    try:
        text = Path(f"/proc/{pid}/stat").read_text()
    except OSError:
        return None
    fields = text.rsplit(")", 1)[1].split()
    return fields[0], int(fields[1])


def alive(pid: int) -> bool:
    """Running (a zombie, waiting for a parent that may never reap it, counts as gone)."""
    st = _stat(pid)
    return st is not None and st[0] not in ("Z", "X")


def cmdline(pid: int) -> str:
    try:
        return Path(f"/proc/{pid}/cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace")
    except OSError:
        return ""


def children(pid: int) -> list[int]:
    """The living children of ``pid`` (the server's pool workers and resource tracker)."""
    out = []
    for entry in Path("/proc").iterdir():
        if entry.name.isdigit():
            st = _stat(int(entry.name))
            if st is not None and st[1] == pid and st[0] not in ("Z", "X"):
                out.append(int(entry.name))
    return out


def pool_workers(pid: int) -> list[int]:
    return [c for c in children(pid) if "spawn_main" in cmdline(c)]


def rss_mb(pid: int) -> float:
    for line in Path(f"/proc/{pid}/status").read_text().splitlines():
        if line.startswith("VmRSS:"):
            return int(line.split()[1]) / 1024
    return 0.0


@pytest.fixture(scope="module")
def module_server(tmp_path_factory):
    """``start(**env)``: live servers shared by a module's tests, stopped at its end."""
    servers = []

    def start(**env):
        server = LiveServer(tmp_path_factory.mktemp("server"), **env).start()
        servers.append(server)
        return server

    start.servers = servers
    yield start
    for server in servers:
        server.stop()


# -- helpers of the live-server tests -------------------------------------------------------
def health_s(url: str) -> float:
    t0 = time.monotonic()
    assert _httpx().get(url + "/api/health", timeout=10).status_code == 200
    return time.monotonic() - t0


def wait_job(url, job_id, until, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = _httpx().get(f"{url}/api/jobs/{job_id}", timeout=10).json()
        if until(job):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id}: {job}")


def finished(job) -> bool:
    return job["status"] in ("done", "failed", "cancelled")


def stored_keys(db, job_id):
    with sqlite3.connect(db) as conn:
        return [k for (k,) in conn.execute("SELECT key FROM run WHERE job_id = ?", (job_id,))]


def log_text(server) -> str:
    server.log.flush()
    return open(server.log.name, errors="replace").read()


def _httpx():
    import httpx

    return httpx
