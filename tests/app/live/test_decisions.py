"""A live session reads its simulations through their API and loses nothing: after N frames of n
seconds each (``sim.step`` in chunks of the decision ring, records read between chunks) its
decisions and measures are those of a plain Simulation run N·n seconds, and the history reply
is ``record_dicts`` of the same steps."""

from __future__ import annotations

import base64
import json
import math
import time

import numpy as np
import pytest

from app.live import LiveSession
from app.live.commands import HISTORY_STEPS
from app.live.frames import ARRAY_TYPES, history_columns, layout
from app.live.run import DECISION_RING_S
from core.config import Scenario
from core.decisions import record_dicts
from core.simulation import Simulation
from tests.app.live.conftest import receive

BASE = Scenario(grid=(2, 2), link_cells=20, duration_s=3000, seed=7, controller="soc2m", detection="vsn")
# frame lengths below, at and above the ring, and one a few rings long
FRAMES_S = [1, 7, DECISION_RING_S - 1, DECISION_RING_S, DECISION_RING_S + 1, 3 * DECISION_RING_S + 50]


def reference(scenario: Scenario, t: int) -> Simulation:
    """The plain simulation, every decision kept, run ``t`` seconds."""
    sim = Simulation(scenario.replace(record_decisions=True))
    sim.step(t)
    return sim


def decoded(frame) -> dict:
    """A frame's JSON text, its run arrays decoded by the layout."""
    data = json.loads(frame.text())
    for run in data["runs"]:
        for name, kind in layout()["run"].items():
            if kind in ARRAY_TYPES:
                run[name] = np.frombuffer(base64.b64decode(run[name]),
                                          np.dtype(ARRAY_TYPES[kind]).newbyteorder("<"))
    return data


def assert_run_matches(run: dict, sim: Simulation, live_run) -> None:
    """One run of a decoded frame, and the history its LiveRun keeps, against the plain
    simulation at the same second."""
    names = sim.network.action_names
    records = sim.decisions(0)
    m = len(names)
    for i in range(sim.network.n_intersections):
        rows = record_dicts(records, i, names)
        assert live_run.history(i, HISTORY_STEPS) == rows[-HISTORY_STEPS:], i
        rows = [r for r in rows if r["chosen"] is not None]   # decisions, not minimum greens held without one
        if not rows:
            assert run["dec_t"][i] == -1
            continue
        last = rows[-1]
        assert run["dec_t"][i] == last["t"], i
        assert names[run["dec_chosen"][i]] == last["chosen"] and bool(run["dec_certain"][i]) == last["certain"], i
        for j, a in enumerate(names):
            for got, want in ((run["dec_lo"][m * i + j], last["cost"][a][0]), (run["dec_hi"][m * i + j], last["cost"][a][1]),
                              (run["dec_win"][m * i + j], last["window"][a])):
                assert (math.isnan(got) and want is None) or got == want, (i, a, got, want)
    np.testing.assert_array_equal(run["veh_cell"], sim.vehicles()["cell"])
    np.testing.assert_array_equal(run["sig_action"], sim.signals()["action"])
    np.testing.assert_array_equal(run["sig_held_until"], sim.signals()["held_until"])
    ref = sim.measures()
    measures = run["measures"]
    for key in ("avg_delay_s", "avg_stopped_s", "uncertain_decision_share"):
        assert measures[key] == (None if ref[key] is None else round(ref[key], 3)), key
    for key in ("vehicles_in_network", "vehicles_in_entry_queues", "vehicles_generated", "vehicles_completed",
                "gridlock_s"):
        assert measures[key] == ref[key], key
    assert measures["switches"] == int(sim.signals()["switches"].sum())
    assert measures["halted_vehicles"] == int((sim.vehicles()["vel"] == 0).sum())


@pytest.mark.parametrize("controller", ["soc2m", "fixed"])
def test_after_n_frames_the_decisions_and_measures_are_those_of_a_plain_simulation(controller):
    scenario = BASE.replace(controller=controller)
    session = LiveSession([scenario], paused=True)   # never started: the frames are made here
    for n in FRAMES_S:
        assert session.advance(n) == n
        frame = decoded(session.snapshot())
        sim = reference(scenario, frame["t"])
        assert frame["t"] == sim.t
        assert session.runs[0].sim.measures() == sim.measures()
        assert_run_matches(frame["runs"][0], sim, session.runs[0])
    assert session.t == sum(FRAMES_S)


def test_frames_stepped_against_the_clock_lose_nothing_either():
    """As fast as possible: every tick steps what fits its time budget, in chunks sized by the
    measured step rate; whatever the chunks, the records are the plain simulation's."""
    session = LiveSession([BASE], paused=True)
    for _ in range(6):
        session.advance(None, time.monotonic() + 0.05)
    assert session.t > 0
    sim = reference(BASE, session.t)
    assert_run_matches(decoded(session.snapshot())["runs"][0], sim, session.runs[0])


def test_compare_mode_steps_both_simulations_through_the_same_chunks():
    scenarios = [BASE.replace(controller="fixed"), BASE]
    session = LiveSession(scenarios, paused=True)
    for n in (5, 2 * DECISION_RING_S + 3):
        session.advance(n)
    frame = decoded(session.snapshot())
    for run, live_run, scenario in zip(frame["runs"], session.runs, scenarios):
        assert_run_matches(run, reference(scenario, frame["t"]), live_run)




def test_the_history_reply_is_record_dicts_of_the_same_steps(app_client):
    steps = 3 * HISTORY_STEPS + 2 * DECISION_RING_S   # more decisions than the panel keeps, over several chunks
    sid = app_client.post("/api/live", json={"scenario": BASE.to_dict(), "paused": True}).json()["id"]
    sim = reference(BASE, steps)
    names = sim.network.action_names
    records = sim.decisions(0)
    with app_client.websocket_connect(f"/api/live/{sid}") as ws:
        assert receive(ws, "hello")["history_columns"] == list(history_columns(names))
        ws.send_text(json.dumps({"cmd": "step", "n": steps}))
        assert receive(ws, "ack", lambda m: m["cmd"] == "step")["t"] == steps
        for i in range(sim.network.n_intersections):
            want = record_dicts(records, i, names)
            assert len(want) > HISTORY_STEPS, "the panel's ring has wrapped"
            for limit in (HISTORY_STEPS, 5):
                ws.send_text(json.dumps({"cmd": "history", "intersection": i, "limit": limit}))
                reply = receive(ws, "history")
                assert (reply["run"], reply["intersection"]) == (0, i)
                assert reply["columns"] == list(history_columns(names))
                assert reply["rows"] == want[-limit:], (i, limit)
