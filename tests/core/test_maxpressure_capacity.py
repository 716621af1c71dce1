"""Max-pressure's capacity-aware variant (core/controllers/maxpressure.py, ``variant = capacity``;
docs/model.md, "Max-pressure that respects finite links"): occupancies over capacities, no
upstream where the stage cannot let the front go, and a stage that can serve nobody now is
never chosen while another stage can."""

import pytest

from core.config import Scenario
from core.simulation import Simulation

L = 40                        # link cells; on a 1 × 1 grid the stop line is before lane cell 40
NORTH, SOUTH, EAST = 0, 1, 2  # lanes of a 1 × 1 grid: southbound, northbound, eastbound
EXIT = L + 2                  # a lane's first exit-link cell (after its 2 box cells)


def _decision(variant, vehicles, **fields):
    """protected-lefts (NS, NS-left, WE, WE-left), current NS, no demand; ``vehicles``: (lane,
    cell, turn), each lane's front first (turn None on an exit link). The pressures of t = 0
    (−cost) and the stage chosen."""
    sim = Simulation(Scenario(grid=(1, 1), q=0, controller="maxpressure", stages="protected-lefts", turn_left=0.2,
                              duration_s=60, seed=1, record_decisions=True,
                              controller_params={"variant": variant}, **fields))
    for lane, cell, turn in vehicles:
        sim.place_vehicle(lane, cell, vel=0, turn=turn)
    sim.step(1)
    rec, names = sim.decisions(0), sim.network.action_names
    return {n: -float(rec[f"cost_lo_{n}"][0, 0]) for n in names}, names[int(rec["chosen"][0, 0])]


def test_varaiya_holds_a_stage_that_serves_nobody_and_capacity_leaves_it():
    """A left turner at the north line, nothing else waiting, two vehicles on the eastbound exit
    link (the left turn's exit, and the west approach's straight exit). Varaiya: NS 0 (it serves
    nobody: the turner holds the lane), NS-left 1 − 2 = −1, WE −2, WE-left 0: NS ties with
    WE-left and is kept, a stage that serves nobody. Capacity-aware: NS and WE-left can serve no
    vehicle, NS-left can (its exit is not full): it is chosen."""
    vehicles = [(NORTH, L - 1, "left"), (EAST, EXIT + 20, None), (EAST, EXIT + 10, None)]
    pressure, chosen = _decision("varaiya", vehicles)
    assert pressure == {"NS": 0, "NS-left": -1, "WE": -2, "WE-left": 0}
    assert chosen == "NS"
    pressure, chosen = _decision("capacity", vehicles)
    assert chosen == "NS-left"
    assert pressure == {"NS": 0, "NS-left": pytest.approx((1 - 2) / L), "WE": pytest.approx(-2 / L), "WE-left": 0}


def test_a_full_exit_link_attracts_no_green():
    """Five straight vehicles at the west line (eastbound) and a full eastbound exit link (40
    vehicles): Varaiya weighs WE at 5 − 40; capacity-aware at −1 (no upstream: its front cannot
    go; the full exit's occupancy 1). A single straight vehicle at the north line wins either way."""
    vehicles = [(EAST, EXIT + L - 1 - k, None) for k in range(L)] + [(EAST, L - 1 - k, "straight") for k in range(5)]
    vehicles += [(NORTH, L - 1, "straight")]
    pressure, chosen = _decision("varaiya", vehicles)
    assert pressure["WE"] == 5 - L and chosen == "NS"
    pressure, chosen = _decision("capacity", vehicles)
    assert pressure["WE"] == pytest.approx(-1.0) and pressure["NS"] == pytest.approx(1 / L) and chosen == "NS"


def test_capacity_is_the_default_beyond_the_papers_network_only():
    assert Scenario(controller="maxpressure").controller_params["variant"] == "varaiya"
    for fields in ({"turn_left": 0.1}, {"turn_right": 0.1}, {"stages": "lead-lefts"},
                   {"turn_left": 0.2, "pocket_cells": 8}):
        assert Scenario(controller="maxpressure", **fields).controller_params["variant"] == "capacity", fields


def test_a_saturated_2x2_grid_with_turns_keeps_completing_vehicles_for_3_hours():
    """2 × 2, protected-lefts, 8-cell pockets, 20 % left / 10 % right, q = 360 veh/h per entry
    (saturated: entry queues grow for 3 h under every variant). Capacity-aware max-pressure
    (the default here) never locks and completes vehicles in every half hour; Varaiya's rule
    locks the grid (measured: every one of seeds 1–5 by 1 h)."""
    base = Scenario(grid=(2, 2), q=360, duration_s=10800, seed=1, controller="maxpressure",
                    stages="protected-lefts", turn_left=0.2, turn_right=0.1, pocket_cells=8)
    assert base.controller_params["variant"] == "capacity"
    sim = Simulation(base)
    done = []
    for _ in range(6):
        sim.step(1800)
        done.append(int(sim.world.met.completed.sum()))
    result = sim.result().to_dict()
    assert result["gridlock_s"] is None
    assert all(b - a > 100 for a, b in zip([0] + done, done)), done   # > 100 vehicles out every half hour
    assert result["vehicles_in_entry_queues"] > 1000                    # saturated
    varaiya = Simulation(base.replace(controller_params={"variant": "varaiya"})).run().to_dict()
    assert varaiya["gridlock_s"] is not None and varaiya["gridlock_s"] < 3600
