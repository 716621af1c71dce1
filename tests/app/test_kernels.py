"""The kernels' warm-up (issue 27): its state machine with fake warm functions in a real spawned
process (compiling → ready, failed with the reason, a dead process → failed), what it covers per
``SOCSIM_WARMUP``, :func:`app.warmup.warm`'s progress with the compile replaced, and
``/api/health``'s ``kernels`` object."""

from __future__ import annotations

import os
import signal
import time

import pytest
import httpx
from fastapi.testclient import TestClient

from app import warmup
from app.kernels import KernelWarmup, default_controller, message
from app.main import create_app
from tests.app.conftest import make_settings
from tests.app.fake_warmup import GATE_ENV

FAKE = "tests.app.fake_warmup:"


def until(predicate, timeout=30.0, what="the state"):
    deadline = time.monotonic() + timeout
    while True:
        value = predicate()
        if value:
            return value
        if time.monotonic() > deadline:
            raise AssertionError(f"{what} never came")
        time.sleep(0.05)


@pytest.fixture
def gate(tmp_path, monkeypatch):
    path = tmp_path / "gate"
    monkeypatch.setenv(GATE_ENV, str(path))   # the spawned process inherits it
    return path


def test_compiling_then_ready(gate):
    k = KernelWarmup("all", warm_fn=FAKE + "gated", interval_s=0.1).start()
    try:
        until(lambda: k.pid is not None, what="the warm-up process")
        state = until(lambda: (s := k.state())["eta_s"] is not None and s, what="a progress report")
        assert state["state"] == "compiling" and state["controller"] == default_controller() == "soc2m"
        assert 0 <= state["done"] < 1 and state["eta_s"] > 0 and state["ready"] == [] and state["reason"] is None
        assert set(state["pending"]) == set(warmup.all_controllers())
        waiting = k.waiting_for([("soc2m", "rvd")])
        assert waiting["controller"] == waiting["compiling"] == "soc2m"
        assert waiting["message"].startswith("Preparing the simulator for first use: compiling soc2m (about ")
        later = k.waiting_for([("fixed", "rvd")])
        assert "compiling soc2m, then fixed" in later["message"] and later["eta_s"] > waiting["eta_s"]
        assert k.compiles_first([("soc2m", "rvd")]) is None, "the warm-up compiles it: nobody else does"
        assert not k.wait([("soc2m", "rvd")], timeout=0.3)
        gate.touch()
        assert k.wait([("soc2m", "rvd"), ("fixed", "vsn")], timeout=30)
        state = k.state()
        assert state["state"] == "ready" and state["done"] == 1.0 and state["eta_s"] == 0 and state["pending"] == {}
        assert state["ready"] == warmup.all_controllers()
        assert k.waiting_for([("soc2m", "rvd")]) is None
        until(lambda: k._thread is not None and not k._thread.is_alive(), 10, "the reader's end")
        assert k._proc.exitcode == 0
    finally:
        k.stop()


def test_an_exception_in_the_warm_up_is_failed_with_its_reason():
    k = KernelWarmup("default", warm_fn=FAKE + "failing").start()
    try:
        state = until(lambda: (s := k.state())["state"] == "failed" and s)
        assert state["reason"] == "RuntimeError: no compiler on this machine"
        assert state["pending"] == {} and k.waiting_for([("soc2m", "rvd")]) is None, "nobody waits for a failed one"
        own = k.compiles_first([("soc2m", "rvd")])
        assert own["controllers"] == ["soc2m"] and own["message"].startswith("Preparing the simulator for first use")
    finally:
        k.stop()


def test_a_warm_up_process_that_dies_is_failed():
    k = KernelWarmup("default", warm_fn=FAKE + "dying").start()
    try:
        state = until(lambda: (s := k.state())["state"] == "failed" and s)
        assert state["reason"] == "the warm-up process ended unexpectedly (killed by signal 9)"
        assert k.waiting_for([("soc2m", "rvd")]) is None
    finally:
        k.stop()


def test_stopping_the_server_ends_the_warm_up_process_without_a_failure(gate):
    k = KernelWarmup("default", warm_fn=FAKE + "gated", interval_s=0.1).start()
    until(lambda: k.state()["eta_s"] is not None)
    proc = k._proc
    k.stop()
    assert not proc.is_alive() and k.state()["state"] == "compiling"


def test_off_starts_nothing_and_waits_for_nothing():
    k = KernelWarmup("off").start()
    assert k.pid is None and k.state()["state"] == "off" and k.state()["pending"] == {}
    assert k.waiting_for([("soc2m", "rvd")]) is None and k.compiles_first([("soc2m", "rvd")]) is None
    k.stop()
    with pytest.raises(ValueError, match="warmup: one of all, default, off"):
        KernelWarmup("some")


def test_a_machine_with_every_kernel_warm_starts_no_process(monkeypatch):
    monkeypatch.setattr(warmup, "is_warm", lambda step: True)
    k = KernelWarmup("all").start()
    assert k.pid is None
    assert k.state()["state"] == "ready" and k.state()["ready"] == warmup.all_controllers()


def test_default_covers_the_dashboards_controller_only_and_reads_the_others_from_the_cache(monkeypatch):
    monkeypatch.setattr(warmup, "is_warm", lambda step: step.controller == "fixed")
    k = KernelWarmup("default")
    assert k.covered == ["soc2m"] and set(k._pending) == {"soc2m"}
    assert k.state()["ready"] == ["fixed"]
    pairs = [("soc2m", "rvd"), ("sotl", "vsn"), ("fixed", "rvd")]
    # soc2m is the warm-up's (not started here: still to compile), fixed is compiled: sotl compiles itself
    assert k.compiles_first(pairs)["controllers"] == ["sotl"] and k.waiting_for(pairs)["controller"] == "soc2m"
    k._set({"state": "failed", "reason": "x"})
    assert k.compiles_first(pairs)["controllers"] == ["soc2m", "sotl"] and k.waiting_for(pairs) is None


def test_warm_reports_progress_per_controller_then_ready_and_leaves_markers(tmp_path, monkeypatch):
    from core import kernel_cache

    monkeypatch.setattr(kernel_cache, "CACHE_DIR", tmp_path)
    ran = []
    monkeypatch.setattr(warmup, "_run_step", lambda step: (ran.append(step.tag), time.sleep(0.05)))
    warmup.mark_warm(warmup.Step("fixed"), 1.0)
    states = []
    final = warmup.warm(["soc2m", "fixed", "sotl"], on_progress=states.append, interval_s=0.01)
    assert ran == ["soc2m-rvd-serial", "soc2m-vsn-serial", "sotl-rvd-serial", "sotl-vsn-serial"], "fixed was warm"
    assert final["state"] == "ready" and final["ready"] == ["soc2m", "fixed", "sotl"] and states[-1] == final
    compiling = [s for s in states if s["state"] == "compiling"]
    assert compiling[0]["ready"] == ["fixed"] and set(compiling[0]["pending"]) == {"soc2m", "sotl"}
    assert all(s["pending"]["soc2m"]["eta_s"] <= s["pending"].get("sotl", {"eta_s": 1e9})["eta_s"]
               for s in compiling if "soc2m" in s["pending"])
    assert any(s["controller"] == "sotl" and s["ready"] == ["soc2m", "fixed"] for s in compiling)
    assert all(0 <= s["done"] <= 0.99 for s in compiling)
    assert all(warmup.is_warm(s) for s in warmup.steps_for(["soc2m", "fixed", "sotl"]))
    assert warmup.warm(["soc2m"], on_progress=states.append)["compiled"] == [], "nothing left to compile"


def test_progress_scales_the_table_by_this_machines_pace(monkeypatch):
    clock = [100.0]
    monkeypatch.setattr(warmup.time, "perf_counter", lambda: clock[0])
    steps = [warmup.Step("fixed"), warmup.Step("sotl")]
    p = warmup.Progress(steps, ["fixed", "sotl"])
    first, second = p.weights
    assert p.state()["eta_s"] == round(first + second)
    clock[0] += 2 * first              # this machine is twice as slow as the table
    p.next_step(1)
    state = p.state()
    assert state["ready"] == ["fixed"] and state["pending"]["sotl"]["eta_s"] == round(2 * second)
    assert state["done"] == round(2 * first / (2 * first + 2 * second), 3)
    clock[0] += 4 * second             # overrunning (2x the table's pace already): never "0 s left", never done
    late = p.state()
    assert late["eta_s"] == round(0.15 * 4 * second) and late["done"] <= 0.99
    clock[0] += 4 * second             # later still: the estimate grows with it instead of standing still
    later = p.state()
    assert later["eta_s"] > late["eta_s"] and late["done"] < later["done"] < 0.99, "the bar creeps on, never back"


def test_message_names_what_compiles_first():
    assert message("soc2m", "soc2m", 41.6) == "Preparing the simulator for first use: compiling soc2m (about 42 s left)"
    assert message("fixed", "soc2m", None) == "Preparing the simulator for first use: compiling soc2m, then fixed"


def test_health_reports_the_kernels(tmp_path, gate, monkeypatch):
    from core import kernel_cache

    monkeypatch.setattr(kernel_cache, "CACHE_DIR", tmp_path)   # no marker of this machine's: nothing else ready
    settings = make_settings(tmp_path, warmup="default", warmup_function=FAKE + "gated")
    with TestClient(create_app(settings)) as client:
        kernels = until(lambda: (k := client.get("/api/health").json()["kernels"])["eta_s"] is not None and k)
        assert kernels["state"] == "compiling" and kernels["controller"] == "soc2m" and kernels["ready"] == []
        assert kernels["pending"]["soc2m"]["detections"] == ["rvd", "vsn"]
        gate.touch()
        kernels = until(lambda: (k := client.get("/api/health").json()["kernels"])["state"] == "ready" and k)
        assert kernels["ready"] == ["soc2m"] and kernels["pending"] == {}


def test_the_real_warm_up_process_loads_this_machines_kernels_and_leaves_its_markers(tmp_path, monkeypatch):
    """app.warmup.warm itself in the spawned process, on a copy of the test session's kernel cache
    without its markers (the kernels load instead of compiling: seconds, where a cold compile takes
    minutes)."""
    import shutil

    from core import kernel_cache

    cache = tmp_path / "cache"
    shutil.copytree(kernel_cache.CACHE_DIR, cache, ignore=shutil.ignore_patterns("warm"))
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(cache))            # the child's cache, used as it is
    monkeypatch.setattr(kernel_cache, "CACHE_DIR", cache)        # and this process's markers
    k = KernelWarmup("default", interval_s=0.2).start()
    seen = []
    try:
        until(lambda: (seen.append(k.state()), k.state()["state"] != "compiling")[1], timeout=600)
        state = k.state()
        assert state["state"] == "ready", state
        assert state["ready"][0] == "soc2m" and state["pending"] == {}
        assert any(s["controller"] == "soc2m" and s["eta_s"] is not None for s in seen)
        assert {p.name for p in (cache / "warm").iterdir()} == {"soc2m-rvd-serial.json", "soc2m-vsn-serial.json"}
    finally:
        k.stop()
    assert KernelWarmup("default").start().pid is None, "warm now: no process at the next start"


def test_the_warm_up_process_ends_with_its_server_whatever_kills_it(live_server, tmp_path):
    from tests.app.conftest import alive, pool_workers

    gate = tmp_path / "never"
    server = live_server(SOCSIM_WARMUP="default", SOCSIM_WARMUP_FUNCTION=FAKE + "gated", **{GATE_ENV: gate})
    child = until(lambda: pool_workers(server.proc.pid), what="the warm-up process")[0]

    kernels = until(lambda: (k := httpx.get(server.url + "/api/health").json()["kernels"])["eta_s"] is not None and k)
    assert kernels["state"] == "compiling" and kernels["controller"] == "soc2m"
    os.kill(server.proc.pid, signal.SIGKILL)   # the server alone (not its process group): no lifespan, no clean-up
    server.proc.wait(10)
    until(lambda: not alive(child), timeout=10, what="the warm-up process's end")


def test_whatever_a_warm_function_reports_health_stays_valid(tmp_path):
    from app.models import KernelsHealth

    k = KernelWarmup("all", warm_fn=FAKE + "gated")
    k._set({"state": "compiling", "done": 7, "eta_s": -3, "pending": {"soc2m": {"done": "x"}, "nobody": {}}})
    state = KernelsHealth.model_validate(k.state())
    assert state.done == 1.0 and state.eta_s == 0 and list(state.pending) == ["soc2m"]
    assert state.pending["soc2m"].done is None and k.waiting_for([("soc2m", "rvd")]) is not None
    for odd in ({"state": "what"}, {"state": "compiling", "pending": "soc2m", "done": True}, {"no": "state"}):
        k._set(odd)
        KernelsHealth.model_validate(k.state())
    assert k.state()["done"] is None
