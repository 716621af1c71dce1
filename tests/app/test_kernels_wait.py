"""Who waits for the kernels' warm-up, and says so (issue 27): a live session sends a ``status``
message and no frame until its controller is compiled, then ``running`` and frames; a job waits
with a ``detail`` in its status, then runs. The warm-up's state is driven by hand here
(:class:`Driven`: the real state machine, no process)."""

from __future__ import annotations

import json
import time

import pytest
from fastapi.testclient import TestClient

from app.kernels import KernelWarmup
from app.main import create_app
from tests.app.conftest import make_settings, serial_executor, wait_status
from tests.app.live.conftest import receive

SCENARIO = {"grid": [2, 2], "link_cells": 20, "duration_s": 600, "seed": 3, "controller": "soc2m", "detection": "rvd"}


class Driven(KernelWarmup):
    """The warm-up's state machine without its process: the test reports for it (``_set``)."""

    def __init__(self):
        super().__init__("all", warm_fn="tests.app.fake_warmup:gated")

    def start(self):
        self._set({"state": "compiling", "controller": "soc2m", "detection": "rvd", "done": 0.25, "eta_s": 30,
                   "ready": [], "pending": {"soc2m": {"detections": ["rvd", "vsn"], "eta_s": 30, "done": 0.25},
                                            "fixed": {"detections": ["rvd"], "eta_s": 45, "done": 0.2}}})
        return self

    def stop(self, timeout=5.0):
        pass


@pytest.fixture
def driven(tmp_path, monkeypatch):
    from core import kernel_cache

    monkeypatch.setattr(kernel_cache, "CACHE_DIR", tmp_path / "cache")   # markers a session leaves go here
    kernels = Driven()
    settings = make_settings(tmp_path, max_live_sessions=2, live_idle_s=0.5)
    with TestClient(create_app(settings, make_executor=serial_executor, kernels=kernels)) as client:
        yield client, kernels


def test_a_live_session_says_it_waits_for_compilation_then_frames_start(driven):
    client, kernels = driven
    assert client.get("/api/health").json()["kernels"]["pending"]["soc2m"]["eta_s"] == 30
    sid = client.post("/api/live", json={"scenario": SCENARIO, "speed": "max"}).json()["id"]
    session = client.app.state.live.get(sid)
    with client.websocket_connect(f"/api/live/{sid}") as ws:
        assert json.loads(ws.receive_text())["type"] == "hello"
        status = json.loads(ws.receive_text())
        assert status == {"type": "status", "state": "compiling", "controller": "soc2m", "compiling": "soc2m",
                          "done": 0.25, "eta_s": 30,
                          "message": "Preparing the simulator for first use: compiling soc2m (about 30 s left)"}
        ws.send_text(json.dumps({"cmd": "step", "n": 5}))   # waits too: nothing compiles beside the warm-up
        time.sleep(1.5)
        assert session.t == 0 and session.seq == 0, "no step and no frame while the kernels compile"
        again = receive(ws, "status")
        assert again["state"] == "compiling", "told again while it waits"
        kernels._set({"state": "compiling", "controller": "soc2m", "detection": "vsn", "done": 0.5, "eta_s": 9,
                      "ready": [], "pending": {"soc2m": {"detections": ["vsn"], "eta_s": 9, "done": 0.8}}})
        assert receive(ws, "status", lambda m: m["state"] == "running")   # the rvd kernels are there
        assert receive(ws, "ack", lambda m: m["cmd"] == "step")["t"] == 5   # the step waited, then ran
        assert receive(ws, "frame")["t"] >= 5


def test_a_what_if_controller_still_compiling_stops_the_frames_until_it_is_there(driven):
    client, kernels = driven
    kernels._set({"state": "compiling", "controller": "fixed", "detection": "rvd", "done": 0.5, "eta_s": 20,
                  "ready": ["soc2m"], "pending": {"fixed": {"detections": ["rvd"], "eta_s": 20, "done": 0.5}}})
    sid = client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"]
    with client.websocket_connect(f"/api/live/{sid}") as ws:
        receive(ws, "frame")
        ws.send_text(json.dumps({"cmd": "set", "controller": "fixed"}))
        ws.send_text(json.dumps({"cmd": "step", "n": 3}))
        status = receive(ws, "status")
        assert status["controller"] == "fixed" and "compiling fixed (about 20 s left)" in status["message"]
        assert client.app.state.live.get(sid).t == 0
        kernels._set({"state": "ready", "ready": ["soc2m", "fixed"]})
        assert receive(ws, "ack", lambda m: m["cmd"] == "step")["t"] == 3


def test_a_controller_no_warm_up_compiles_is_announced_before_the_session_compiles_it(driven, tmp_path):
    from app import warmup

    client, kernels = driven
    kernels._set({"state": "failed", "reason": "RuntimeError: no compiler"})
    # paused: its first step (the compile) waits for the client, which sees the status first
    sid = client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"]
    with client.websocket_connect(f"/api/live/{sid}") as ws:
        assert json.loads(ws.receive_text())["type"] == "hello"
        status = json.loads(ws.receive_text())
        assert status["type"] == "status" and status["state"] == "compiling" and status["controllers"] == ["soc2m"]
        assert status["eta_s"] is None and "compiling soc2m" in status["message"]
        assert not warmup.is_warm(warmup.Step("soc2m", "rvd"))
        ws.send_text(json.dumps({"cmd": "step", "n": 5}))
        assert receive(ws, "status", lambda m: m["state"] == "running")
    assert warmup.is_warm(warmup.Step("soc2m", "rvd")), "the session left its marker"
    assert (tmp_path / "cache" / "warm" / "soc2m-rvd-serial.json").exists()


def test_a_job_waits_for_its_kernels_and_says_so(driven):
    client, kernels = driven
    job = client.post("/api/jobs", json={"scenario": {"grid": [1, 1], "duration_s": 60, "controller": "fixed"}})
    job_id = job.json()["id"]
    running = wait_status(client, job_id, ("running",), timeout=10)
    deadline = time.monotonic() + 5
    while running["detail"] is None and time.monotonic() < deadline:
        running = client.get(f"/api/jobs/{job_id}").json()
    assert running["done_runs"] == 0
    assert running["detail"] == "waiting for compilation: the kernels of soc2m, then fixed are compiling, about 45 s left"
    assert client.get("/api/jobs").json()["data"][0]["detail"] == running["detail"]
    time.sleep(0.5)
    assert client.get(f"/api/jobs/{job_id}").json()["status"] == "running", "still waiting"
    kernels._set({"state": "ready", "ready": ["soc2m", "fixed"]})
    done = wait_status(client, job_id, timeout=60)
    assert done["status"] == "done" and done["done_runs"] == 1 and done["detail"] is None


def test_a_job_cancelled_while_it_waits_is_cancelled(driven):
    client, kernels = driven
    job_id = client.post("/api/jobs", json={"scenario": {"grid": [1, 1], "duration_s": 60,
                                                         "controller": "soc2m"}}).json()["id"]
    wait_status(client, job_id, ("running",), timeout=10)
    assert client.delete(f"/api/jobs/{job_id}").status_code == 202
    assert wait_status(client, job_id, timeout=10)["status"] == "cancelled"
