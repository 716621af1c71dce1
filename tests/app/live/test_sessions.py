"""Live sessions: frames and commands over the WebSocket, two sessions side by side without
interference, resources freed when the clients leave, limits and validation."""

from __future__ import annotations

import base64
import gc
import json
import time
import weakref

import numpy as np
import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from core.config import Scenario
from core.simulation import Simulation
from tests.app.conftest import make_settings, serial_executor
from tests.app.live.conftest import receive

SCENARIO = {"grid": [2, 2], "link_cells": 20, "duration_s": 900, "seed": 5, "controller": "soc2m", "detection": "vsn"}




def step(ws, n):
    ws.send_text(json.dumps({"cmd": "step", "n": n}))
    return receive(ws, "ack", lambda m: m["cmd"] == "step")


def arr(b64, dtype):
    return np.frombuffer(base64.b64decode(b64), dtype=dtype)


def generated(sim):
    """Vehicles generated per class so far."""
    return {name: c["vehicles_generated"] for name, c in sim.measures()["by_class"].items()}


def test_hello_then_frames_with_vehicles_signals_and_decisions(app_client):
    r = app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True})
    assert r.status_code == 201, r.text
    sid = r.json()["id"]
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        hello = receive(ws, "hello")
        assert hello["grid"] == [2, 2] and hello["actions"] == ["NS", "WE"]
        assert len(arr(hello["cell_xy"], "<f4")) == 2 * hello["n_cells"]
        assert step(ws, 120)["t"] == 120
        frame = receive(ws, "frame", lambda m: m["t"] == 120)
        run = frame["runs"][0]
        sim = Simulation(Scenario.from_dict(SCENARIO))
        sim.step(120)
        veh = sim.vehicles()
        np.testing.assert_array_equal(arr(run["veh_cell"], "<i4"), veh["cell"])
        np.testing.assert_array_equal(arr(run["veh_cls"], "u1"), veh["cls"])
        np.testing.assert_array_equal(arr(run["sig_action"], "i1"), sim.signals()["action"])
        assert (arr(run["dec_t"], "<i4") >= 0).all(), "every intersection has decided at least once"
        lo, hi = arr(run["dec_lo"], "<f4"), arr(run["dec_hi"], "<f4")
        assert np.isfinite(lo).all() and (lo <= hi).all()
        assert run["measures"]["vehicles_generated"] == sim.result().measures["vehicles_generated"]

        ws.send_text(json.dumps({"cmd": "history", "intersection": 3, "limit": 5}))
        hist = receive(ws, "history")
        # decisions are skipped in setup time: the history ends at the intersection's last decision
        assert len(hist["rows"]) == 5 and hist["rows"][-1]["t"] == arr(run["dec_t"], "<i4")[3] <= 119
        assert set(hist["rows"][0]["cost"]) == {"NS", "WE"}


def test_commands_are_validated_and_name_the_field(app_client):
    sid = app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"]
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        for cmd, loc, text in [({"cmd": "set", "q": -5}, ["q"], "q: must be between 0 and 3600 veh/h (got -5)"),
                               ({"cmd": "set", "controller": "nope"}, ["controller"], "unknown controller"),
                               ({"cmd": "set", "grid": [3, 3]}, ["grid"], "cannot be changed while running"),
                               ({"cmd": "speed", "value": -1}, ["speed"], "above 0"),
                               ({"cmd": "step", "n": 0}, ["n"], "between 1 and 3600"),
                               ({"cmd": "jump"}, ["cmd"], "unknown command")]:
            ws.send_text(json.dumps(cmd))
            err = receive(ws, "error")
            assert err["loc"] == loc and text in err["msg"], err
        ws.send_text("not json")
        assert receive(ws, "error")["loc"] == ["cmd"]


def test_two_sessions_do_not_interfere(app_client):
    live = app_client.app.state.live
    a = app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"]
    b = app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"]
    assert a != b
    with app_client.websocket_connect(f"/api/live/{a}") as wa, app_client.websocket_connect(f"/api/live/{b}") as wb:
        step(wa, 200)
        step(wb, 100)
        wa.send_text(json.dumps({"cmd": "set", "q": 1440, "controller": "sotl"}))
        receive(wa, "ack", lambda m: m["cmd"] == "set")
        step(wa, 300)
        step(wb, 400)
        sim_a, sim_b = live.get(a).runs[0].sim, live.get(b).runs[0].sim
        assert sim_a.t == sim_b.t == 500
        assert (sim_a.scenario.q, sim_a.scenario.controller) == (1440, "sotl")
        assert (sim_b.scenario.q, sim_b.scenario.controller) == (540, "soc2m")
        alone = Simulation(Scenario.from_dict(SCENARIO))
        alone.step(500)
        assert sim_b.result().measures == alone.result().measures, "b is exactly what it would be alone"
        changed = Simulation(Scenario.from_dict(SCENARIO))
        changed.step(200)
        changed.set_demand(q=1440)
        changed.switch_controller("sotl")
        changed.step(300)
        assert sim_a.result().measures == changed.result().measures


def test_a_closed_session_frees_its_thread_and_simulation(app_client):
    live = app_client.app.state.live
    sid = app_client.post("/api/live", json={"scenario": SCENARIO, "speed": "max"}).json()["id"]
    session = live.get(sid)
    sim_ref = weakref.ref(session.runs[0].sim)
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        receive(ws, "frame", lambda m: m["t"] > 0)
        assert app_client.get("/api/live").json()[0]["clients"] == 1
    session.ended.wait(10)
    session._thread.join(5)
    assert not session.alive and len(live) == 0
    assert app_client.get("/api/live").json() == []
    del session
    gc.collect()
    assert sim_ref() is None, "nothing holds the simulation any more"
    with pytest.raises(Exception):
        with app_client.websocket_connect(f"/api/live/{sid}") as ws:
            ws.receive_text()


def test_session_limit_and_scenario_validation(app_client):
    bad = app_client.post("/api/live", json={"scenario": {"q": -5}})
    assert bad.status_code == 422
    assert bad.json()["detail"][0]["loc"] == ["body", "scenario", "q"]
    big = app_client.post("/api/live", json={"scenario": {"grid": [8, 8]}})
    assert big.status_code == 422 and "max_grid" in big.json()["detail"][0]["msg"]
    cmp_bad = app_client.post("/api/live", json={"scenario": SCENARIO, "compare": {"q": 10}})
    assert cmp_bad.status_code == 422 and cmp_bad.json()["detail"][0]["loc"] == ["body", "compare", "q"]
    ids = [app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"] for _ in range(2)]
    over = app_client.post("/api/live", json={"scenario": SCENARIO})
    assert over.status_code == 429 and "max_live_sessions = 2" in over.json()["detail"][0]["msg"]
    for sid in ids:
        assert app_client.delete(f"/api/live/{sid}").status_code == 204
    deadline = time.monotonic() + 5
    while len(app_client.app.state.live) and time.monotonic() < deadline:
        time.sleep(0.02)
    assert app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).status_code == 201


def test_compare_mode_runs_two_controllers_in_lock_step_on_the_same_demand(app_client):
    r = app_client.post("/api/live", json={"scenario": {**SCENARIO, "controller": "fixed"}, "paused": True,
                                           "compare": {"controller": "soc2m"}})
    assert r.status_code == 201 and r.json()["compare"]
    sid = r.json()["id"]
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        step(ws, 300)
        frame = receive(ws, "frame", lambda m: m["t"] == 300)
        assert [run["controller"] for run in frame["runs"]] == ["fixed", "soc2m"]
        session = app_client.app.state.live.get(sid)
        sims = [run.sim for run in session.runs]
        assert sims[0].t == sims[1].t == 300
        for k, name in enumerate(["fixed", "soc2m"]):
            alone = Simulation(Scenario.from_dict({**SCENARIO, "controller": name}))
            alone.step(300)
            assert sims[k].result().measures == alone.result().measures
        # same seed and demand: the same vehicles were generated at the entries
        assert generated(sims[0]) == generated(sims[1])


def test_speed_runs_about_real_time_multiples(app_client):
    sid = app_client.post("/api/live", json={"scenario": SCENARIO, "speed": 50}).json()["id"]
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        first = receive(ws, "frame", lambda m: m["t"] > 0)
        t0 = time.monotonic()
        time.sleep(1.0)
        last = receive(ws, "frame", lambda m: m["t"] > first["t"] + 20)
        rate = (last["t"] - first["t"]) / (time.monotonic() - t0)
        assert 20 < rate < 80, rate


def test_teaching_numbers_come_from_the_model(app_client):
    data = app_client.get("/api/teaching").json()
    assert [f["cost"] for f in data["fig1"]] == [[8, 14], [7, 13]]
    assert [f["chosen"] for f in data["fig2"]] == [1, 3]


def test_compare_mode_changes_the_controller_and_detection_of_one_side_and_the_demand_of_both(app_client):
    base = {**SCENARIO, "controller": "fixed", "detection": "rvd"}
    sid = app_client.post("/api/live", json={"scenario": base, "paused": True,
                                             "compare": {"controller": "soc2m"}}).json()["id"]
    session = app_client.app.state.live.get(sid)
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        step(ws, 100)
        ws.send_text(json.dumps({"cmd": "set", "controller": "sotl", "run": 1}))   # the right side only
        receive(ws, "ack", lambda m: m["cmd"] == "set")
        ws.send_text(json.dumps({"cmd": "set", "detection": "vsn", "run": 0}))     # the left side only
        receive(ws, "ack", lambda m: m["cmd"] == "set")
        # demand stays common: a q or f change for one side is refused and names the field
        ws.send_text(json.dumps({"cmd": "set", "q": 900, "run": 1}))
        err = receive(ws, "error")
        assert err["loc"] == ["run"] and "common to both" in err["msg"], err
        ws.send_text(json.dumps({"cmd": "set", "q": 900}))
        receive(ws, "ack", lambda m: m["cmd"] == "set")
        step(ws, 100)
        frame = receive(ws, "frame", lambda m: m["t"] == 200)
        assert [(r["controller"], r["detection"], r["q"]) for r in frame["runs"]] == \
            [("fixed", "vsn", 900), ("sotl", "rvd", 900)]
        listed = {s["id"]: s for s in app_client.get("/api/live").json()}[sid]
        assert [s["controller"] for s in listed["scenarios"]] == ["fixed", "sotl"]
        sims = [run.sim for run in session.runs]
        for k, (first, change) in enumerate([("fixed", dict(controller="fixed", detection="vsn")),
                                             ("soc2m", dict(controller="sotl"))]):
            alone = Simulation(Scenario.from_dict({**base, "controller": first}))
            alone.step(100)
            alone.switch_controller(change["controller"], detection=change.get("detection"),
                                    params=dict(alone.scenario.controller_params) if k == 0 else None)
            alone.set_demand(q=900)
            alone.step(100)
            assert sims[k].result().measures == alone.result().measures, k
        assert generated(sims[0]) == generated(sims[1]), "the same demand on both sides"


def test_with_a_token_set_the_websocket_needs_it_too(tmp_path):
    from starlette.websockets import WebSocketDisconnect

    settings = make_settings(tmp_path, api_token="s3cret", max_live_sessions=2, live_idle_s=0.2,
                             live_connect_grace_s=5.0)
    with TestClient(create_app(settings, make_executor=serial_executor)) as c:
        assert c.post("/api/live", json={"scenario": SCENARIO, "paused": True}).status_code == 401
        r = c.post("/api/live", json={"scenario": SCENARIO, "paused": True},
                   headers={"Authorization": "Bearer s3cret"})
        assert r.status_code == 201, r.text
        sid = r.json()["id"]
        refused = [("", {"cmd": "pause"}),                           # a command before the token
                   ("", {"cmd": "auth", "token": "wrong"}),          # a wrong token
                   ("", {"cmd": "auth"}),                            # no token
                   ("?token=wrong", None)]                           # a wrong one in the query
        for query, first in refused:
            with c.websocket_connect(f"/api/live/{sid}{query}") as ws:
                if first is not None:
                    ws.send_text(json.dumps(first))
                with pytest.raises(WebSocketDisconnect) as closed:
                    ws.receive_text()   # nothing from the session (no hello): the close
                assert closed.value.code == 4401, (query, first)
        assert c.app.state.live.get(sid).n_clients == 0
        with c.websocket_connect(f"/api/live/{sid}") as ws:              # the token as the first message
            ws.send_text(json.dumps({"cmd": "auth", "token": "s3cret"}))
            assert receive(ws, "hello")["id"] == sid
            assert step(ws, 5)["t"] == 5
        with c.websocket_connect(f"/api/live/{sid}?token=s3cret") as ws:  # or as the query parameter
            assert receive(ws, "hello")["id"] == sid
            ws.send_text(json.dumps({"cmd": "auth", "token": "s3cret"}))  # a repeated auth is a no-op
            receive(ws, "ack", lambda m: m["cmd"] == "auth")


def test_without_a_token_the_websocket_is_open_and_auth_is_a_no_op(app_client):
    sid = app_client.post("/api/live", json={"scenario": SCENARIO, "paused": True}).json()["id"]
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        assert receive(ws, "hello")["id"] == sid
        ws.send_text(json.dumps({"cmd": "auth", "token": "anything"}))
        receive(ws, "ack", lambda m: m["cmd"] == "auth")


def test_teaching_steps_come_from_the_model_kernel(app_client):
    from core.interval import lane_cost

    data = app_client.get("/api/teaching").json()
    for fig, end in zip(data["fig1"], [(8, 14), (7, 13)]):
        e1, e2 = fig["endpoints"]
        assert (e1["vmax"], e2["vmax"]) == (1, 2)
        assert len(e1["steps"]) == len(e2["steps"]) == fig["horizon"] + 1
        assert (e1["steps"][-1]["total"], e2["steps"][-1]["total"]) == end
        assert e1["steps"][0]["cells"] == sorted(fig["cells"], reverse=True)
        for t in range(fig["horizon"] + 1):   # every prefix is the model's cost over a shorter horizon
            got = sorted([e1["steps"][t]["total"], e2["steps"][t]["total"]])
            assert got == list(lane_cost(fig["cells"], stop_cell=fig["stop_cell"], horizon=t)), t
            for e in (e1, e2):
                s = e["steps"][t]
                assert s["zeros"] == s["velocity"].count(0)
                assert s["next_cells"] == [x + v for x, v in zip(s["cells"], s["velocity"])]
                assert all(c < fig["stop_cell"] for c in s["next_cells"]), "red: nobody crosses"
                if t:
                    assert s["cells"] == e["steps"][t - 1]["next_cells"]
    a, b = data["fig2"]
    assert [(c["action"], c["result"]) for c in a["trace"]] == [(2, False), (3, False)] and a["chosen"] == 1
    assert [(c["action"], c["result"]) for c in b["trace"]] == [(2, False), (3, True)] and b["chosen"] == 3
    assert a["trace"][0]["possibly"] and not b["certain"]
