"""``socsim serve --host H --port P --workers N``: the flags parse and override the settings, bad
values are refused naming the flag, the server answers on the port it was given, and several
server processes are refused while live sessions are on (a session lives in one process's memory)
and serve the API, jobs included, when they are off."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time

import httpx
import pytest

from app.cli import build_parser, main
from app.settings import get_settings
from tests.app.conftest import REPO, free_port, pool_workers


@pytest.fixture
def serve_env(monkeypatch):
    """The SOCSIM_* variables serve reads, as the environment of a plain machine (restored
    after; cmd_serve writes SOCSIM_HOST and SOCSIM_PORT for the app's own settings)."""
    for name in ("SOCSIM_HOST", "SOCSIM_PORT", "SOCSIM_MAX_LIVE_SESSIONS", "SOCSIM_VISER_PORT"):
        monkeypatch.setenv(name, "x")   # recorded as unset, so that the test's own values are undone
        monkeypatch.delenv(name)
    get_settings.cache_clear()
    calls = []
    import uvicorn

    monkeypatch.setattr(uvicorn, "run", lambda app, **kw: calls.append((app, kw)))
    yield calls
    get_settings.cache_clear()


def test_the_flags_parse_and_default_to_the_settings():
    args = build_parser().parse_args(["serve", "--host", "0.0.0.0", "--port", "8123", "--workers", "3"])
    assert (args.host, args.port, args.workers) == ("0.0.0.0", 8123, 3)
    args = build_parser().parse_args(["serve"])
    assert (args.host, args.port, args.workers) == (None, None, 1)


def test_defaults_unchanged_and_flags_override_the_environment(serve_env, monkeypatch):
    assert main(["serve"]) == 0
    app, kw = serve_env[-1]
    assert app == "app.main:app" and (kw["host"], kw["port"], kw["workers"]) == ("127.0.0.1", 8000, 1)

    monkeypatch.setenv("SOCSIM_HOST", "127.0.0.2")
    monkeypatch.setenv("SOCSIM_PORT", "9001")
    get_settings.cache_clear()
    assert main(["serve"]) == 0
    assert (serve_env[-1][1]["host"], serve_env[-1][1]["port"]) == ("127.0.0.2", 9001)
    assert main(["serve", "--host", "0.0.0.0", "--port", "8123"]) == 0
    assert (serve_env[-1][1]["host"], serve_env[-1][1]["port"]) == ("0.0.0.0", 8123)
    assert os.environ["SOCSIM_PORT"] == "8123" and get_settings().port == 8123, "the app's settings agree"


@pytest.mark.parametrize("argv, message", [
    (["--port", "0"], "argument --port: must be from 1 to 65535 (got 0)"),
    (["--port", "65536"], "argument --port: must be from 1 to 65535 (got 65536)"),
    (["--port", "http"], "argument --port: must be an integer from 1 to 65535 (got 'http')"),
    (["--workers", "0"], "argument --workers: must be >= 1 (got 0)"),
    (["--workers", "two"], "argument --workers: must be an integer >= 1 (got 'two')"),
    (["--host", " "], "argument --host: must be an address or host name to bind"),
])
def test_bad_values_are_refused_naming_the_flag(serve_env, capsys, argv, message):
    with pytest.raises(SystemExit) as exit_:
        main(["serve", *argv])
    assert exit_.value.code == 2 and message in capsys.readouterr().err
    assert serve_env == [], "nothing started"


def test_several_processes_are_refused_while_live_sessions_are_on(serve_env, capsys, monkeypatch):
    with pytest.raises(SystemExit) as exit_:
        main(["serve", "--workers", "2"])
    err = capsys.readouterr().err
    assert exit_.value.code == 2 and err.startswith("socsim: error: --workers: 2 server processes refused")
    assert "SOCSIM_MAX_LIVE_SESSIONS=4" in err and "SOCSIM_VISER_PORT=8080" in err
    assert "SOCSIM_MAX_LIVE_SESSIONS=0 SOCSIM_VISER_PORT=0" in err, "it says what works"
    monkeypatch.setenv("SOCSIM_VISER_PORT", "0")
    get_settings.cache_clear()
    with pytest.raises(SystemExit):
        main(["serve", "--workers", "2"])
    err = capsys.readouterr().err
    assert "SOCSIM_MAX_LIVE_SESSIONS=4" in err and "viser view is on" not in err
    assert serve_env == [], "nothing started"


class Served:
    """``python -m app serve ARGS`` from ``cwd`` (outside the checkout), in its own process group."""

    def __init__(self, args, cwd, **env):
        self.env = {**os.environ, "PYTHONPATH": str(REPO), "SOCSIM_VISER_PORT": "0", "SOCSIM_WARMUP": "off",
                    **{k: str(v) for k, v in env.items()}}
        for name in ("SOCSIM_HOST", "SOCSIM_PORT", "SOCSIM_DATABASE_URL", "SOCSIM_API_TOKEN"):
            if name not in env:
                self.env.pop(name, None)
        self.log = open(cwd / "server.log", "wb")
        self.proc = subprocess.Popen([sys.executable, "-m", "app", "serve", *args], cwd=cwd, env=self.env,
                                     stdout=self.log, stderr=subprocess.STDOUT, start_new_session=True)

    def wait(self, url, timeout=90.0):
        deadline = time.monotonic() + timeout
        while time.monotonic() < deadline:
            if self.proc.poll() is not None:
                raise AssertionError(f"server exited with {self.proc.returncode}: {self.text()}")
            try:
                r = httpx.get(url + "/api/health", timeout=2.0)
                if r.status_code == 200:
                    return r.json()
            except httpx.HTTPError:
                pass
            time.sleep(0.2)
        raise AssertionError(f"server did not answer on {url}: {self.text()}")

    def text(self):
        self.log.flush()
        with open(self.log.name, errors="replace") as fh:
            return fh.read()[-3000:]

    def stop(self):
        if self.proc.poll() is None:
            os.killpg(self.proc.pid, signal.SIGTERM)
            try:
                self.proc.wait(20)
            except subprocess.TimeoutExpired:
                os.killpg(self.proc.pid, signal.SIGKILL)
                self.proc.wait(10)
        self.log.close()


def test_the_server_answers_on_the_port_of_the_flag_not_the_environment(tmp_path):
    port, other = free_port(), free_port()
    server = Served(["--host", "127.0.0.1", "--port", str(port)], tmp_path, SOCSIM_PORT=other)
    try:
        health = server.wait(f"http://127.0.0.1:{port}")
        assert (health["status"], health["version"]) == ("ok", "0.2.0")
        with pytest.raises(httpx.HTTPError):
            httpx.get(f"http://127.0.0.1:{other}/api/health", timeout=1.0)
    finally:
        server.stop()
    assert (tmp_path / "socsim.db").exists(), "its database is in the working folder"


def test_several_processes_serve_the_api_and_run_jobs_with_live_sessions_off(tmp_path):
    port = free_port()
    url = f"http://127.0.0.1:{port}"
    server = Served(["--port", str(port), "--workers", "2"], tmp_path, SOCSIM_MAX_LIVE_SESSIONS=0,
                    SOCSIM_WORKERS=1, SOCSIM_POLL_S=0.1)
    try:
        server.wait(url)
        deadline = time.monotonic() + 30
        while len(pool_workers(server.proc.pid)) < 2 and time.monotonic() < deadline:
            time.sleep(0.2)
        assert len(pool_workers(server.proc.pid)) == 2, "two uvicorn worker processes"
        job = httpx.post(url + "/api/jobs", json={"scenario": {"grid": [2, 2], "duration_s": 60, "controller": "fixed"},
                                                  "runs": 2}, timeout=10).json()
        deadline = time.monotonic() + 120
        while time.monotonic() < deadline:
            status = httpx.get(f"{url}/api/jobs/{job['id']}", timeout=10).json()
            if status["status"] not in ("queued", "running"):
                break
            time.sleep(0.2)
        assert status["status"] == "done" and status["done_runs"] == 2, status
        r = httpx.post(url + "/api/live", json={"scenario": {"controller": "fixed"}}, timeout=10)
        assert r.status_code == 429 and "max_live_sessions = 0" in r.text, "live sessions are off, and say so"
    finally:
        server.stop()
