"""Fixtures for the service tests: an app on a temporary SQLite file, a live uvicorn server."""

from __future__ import annotations

import sys

import os
import socket
import subprocess
import time
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]


def make_settings(tmp_path, **overrides):
    from app.settings import Settings

    values = dict(database_url=f"sqlite:///{tmp_path / 'socsim.db'}", workers=1, max_concurrent_jobs=2,
                  max_runs_per_job=50, max_grid=4, max_duration_s=3600, poll_s=0.05, api_token=None,
                  dask_scheduler=None, cors_origins=[], viser_port=0)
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
    """``uvicorn app.main:app`` in its own process group, configured through SOCSIM_*."""

    def __init__(self, tmp_path, **env):
        self.port = free_port()
        self.url = f"http://127.0.0.1:{self.port}"
        self.env = {**os.environ, "SOCSIM_DATABASE_URL": f"sqlite:///{tmp_path / 'live.db'}",
                    "SOCSIM_PORT": str(self.port), "SOCSIM_POLL_S": "0.1", "SOCSIM_VISER_PORT": "0", **{k: str(v) for k, v in env.items()}}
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
