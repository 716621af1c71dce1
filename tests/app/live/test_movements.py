"""Turning movements and stage sets in the live views (issue 16, item 4): the hello carries each
stage's movements (``stage_mv``), the frames one cost per stage, every vehicle appears once at its
cell (turning ones on their movement's box path, also in the step they are handed over between
lanes), and the viser view colours a head per movement by the current stage."""

from __future__ import annotations

import base64
import json

import numpy as np
import pytest

from app.live import LiveSession, frames
from core.config import Scenario
from core.network import N_MOVEMENTS, STAGE_SETS, movement_paths

TURNS = Scenario(grid=(2, 2), link_cells=20, duration_s=900, seed=3, controller="fixed", stages="lead-lefts",
                 turn_left=0.2, turn_right=0.1, q=600)


def decoded(part: str, message: dict) -> dict:
    """The message's base64 arrays decoded by their types in frames.py."""
    return {f.name: np.frombuffer(base64.b64decode(message[f.name]), np.dtype(frames.ARRAY_TYPES[f.type]).newbyteorder("<"))
            for f in frames.TABLES[part] if f.is_array}


@pytest.mark.parametrize("stages", list(STAGE_SETS))
def test_the_hello_carries_the_movements_of_every_stage(stages):
    session = LiveSession([TURNS.replace(stages=stages, controller="maxpressure")], paused=True)
    hello = json.loads(json.dumps(session.hello()))
    net = session.runs[0].sim.network
    m = len(hello["actions"])
    assert hello["actions"] == [name for name, _, _ in STAGE_SETS[stages]] == list(net.action_names)
    stage_mv = decoded("hello", hello)["stage_mv"].reshape(hello["n_intersections"], m, N_MOVEMENTS)
    np.testing.assert_array_equal(stage_mv, np.asarray(net.arrays.stage_mv, np.uint8))
    # a stage serves an approach (appr_serving) exactly when it shows one of its movements green
    serving = np.array(hello["appr_serving"], bool)
    for a in range(4 * hello["n_intersections"]):
        i, d = divmod(a, 4)
        np.testing.assert_array_equal(stage_mv[i, :, 3 * d:3 * d + 3].any(axis=1), serving[a])
    # one cost interval per stage in the frames and the history's columns
    session.advance(60)
    run = decoded("run", json.loads(session.snapshot().text())["runs"][0])
    for name in ("dec_lo", "dec_hi", "dec_win"):
        assert run[name].size == hello["n_intersections"] * m
    assert [c for c in hello["history_columns"] if c.startswith("cost_lo_")] == [f"cost_lo_{a}" for a in hello["actions"]]


def test_on_the_two_phase_grid_every_movement_of_a_served_approach_is_green_together():
    session = LiveSession([Scenario(grid=(2, 2), link_cells=20, duration_s=600)], paused=True)
    hello = json.loads(json.dumps(session.hello()))
    assert hello["actions"] == ["NS", "WE"]
    stage_mv = decoded("hello", hello)["stage_mv"].reshape(hello["n_intersections"], 2, N_MOVEMENTS).astype(bool)
    serving = np.array(hello["appr_serving"], bool)
    for a in range(4 * hello["n_intersections"]):
        i, d = divmod(a, 4)
        for turn in range(3):
            np.testing.assert_array_equal(stage_mv[i, :, 3 * d + turn], serving[a])
        assert serving[a].tolist() == [d < 2, d >= 2], "NS serves the N and S approaches, WE the W and E ones"


@pytest.mark.parametrize("scenario", [TURNS, TURNS.replace(stages="protected-lefts", pocket_cells=6)],
                         ids=["shared-lane", "pockets"])
def test_every_vehicle_appears_once_at_its_cell_turning_ones_on_their_box_paths(scenario):
    """Second by second: the frame's vehicles are the model's, one per occupied cell (a turning
    vehicle handed over to its new lane at its merge cell is there once, not in both lanes), and a
    vehicle in a box is on a cell of its movement's path through that box; with turn pockets, the
    hello draws the pockets' cells and left turns are drawn in them."""
    session = LiveSession([scenario], paused=True)
    hello = json.loads(json.dumps(session.hello()))
    pocket_cells = set()
    if scenario.pocket_cells:
        arrays = session.runs[0].sim.network.arrays
        pocket_cells = {int(c) for lane in arrays.appr_pocket for c in arrays.lane_cell[lane, :scenario.pocket_cells]}
        xy = decoded("hello", hello)["cell_xy"].reshape(-1, 2)
        assert hello["n_cells"] == len(xy) and max(pocket_cells) < len(xy)
    drawn_in_pockets = 0
    sim = session.runs[0].sim
    net = sim.network
    box_of = {int(c): (i, k) for i, cells in enumerate(net.arrays.int_box) for k, c in enumerate(cells)}
    paths = movement_paths()
    in_box = {0: 0, 1: 0, 2: 0}               # vehicle-seconds in a box, by turn
    third = 0                                  # left turners on the third cell of their path
    for _ in range(400):
        session.advance(1)
        run = decoded("run", json.loads(session.snapshot().text())["runs"][0])
        cells = run["veh_cell"]
        veh = sim.vehicles()
        np.testing.assert_array_equal(cells, veh["cell"])
        assert len(np.unique(cells)) == len(cells), "a vehicle drawn twice, or two in one cell"
        occupied = np.flatnonzero(np.asarray(sim.world.tr.occ) >= 0)
        np.testing.assert_array_equal(np.sort(cells), occupied)
        for cell, mv in zip(cells, veh["movement"]):
            if int(cell) in box_of:
                _, k = box_of[int(cell)]
                assert k in paths[mv], f"a vehicle of movement {mv} in box cell {k}, off its path {paths[mv]}"
                in_box[mv % 3] += 1
                third += mv % 3 == 1 and k == paths[mv][2]
            if int(cell) in pocket_cells:
                assert mv % 3 == 1, "a vehicle other than a left turn drawn in a pocket"
                drawn_in_pockets += 1
    assert min(in_box.values()) > 0 and third > 0, (in_box, third)
    assert bool(drawn_in_pockets) == bool(scenario.pocket_cells)


def test_the_viser_view_colours_a_head_per_movement_by_the_current_stage(tmp_path):
    pytest.importorskip("viser")
    from app.live import LiveManager
    from app.live.viser_view import STATE_RGB, ViserView
    from tests.app.conftest import free_port, make_settings

    settings = make_settings(tmp_path, viser_port=free_port(), viser_host="127.0.0.1", max_duration_s=3600)
    live = LiveManager(max_sessions=1, idle_s=1.0, connect_grace_s=60.0)
    view = ViserView(settings, live, scenario=TURNS.replace(controller="maxpressure"))
    try:
        net = view.net
        stage_mv = np.asarray(net.arrays.stage_mv, bool)
        heads = view._heads
        assert len(heads["movement"]) == net.n_intersections * N_MOVEMENTS, "three heads per approach"
        # heads stand off the road, none on another
        road = {tuple(xy) for xy in net.cell_xy.astype(int).tolist()}
        assert not {tuple(xy) for xy in np.floor(heads["xy"]).astype(int).tolist()} & road
        assert len({tuple(xy) for xy in heads["xy"].tolist()}) == len(heads["xy"])
        assert "(NS-left · NS · WE)" in view.gui_legend.content
        session = LiveSession([view.scenario], paused=True)
        seen = set()
        for _ in range(12):
            session.advance(10)
            data = session.snapshot().data
            run = data["runs"][0]
            state = view.head_states(run)
            for h, (i, mv) in enumerate(zip(heads["intersection"], heads["movement"])):
                want = 1 if run["sig_setup"][i] > 0 else (0 if stage_mv[i, run["sig_action"][i], mv] else 2)
                assert state[h] == want
            seen |= set(run["sig_action"].tolist())
            view._draw(data)
            np.testing.assert_array_equal(view._handles["signals"].batched_colors, STATE_RGB[state])
            pos, scales, rgb, fam, _ = view.bars(run, int(data["t"]))
            assert fam == "pressure" and len(pos) == net.n_intersections * 3, "one bar per stage"
        assert len(seen) >= 2, seen
    finally:
        view.stop()
        live.stop()
