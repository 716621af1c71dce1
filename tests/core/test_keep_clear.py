"""Don't block the box (core.stoplines.exit_has_room): the SPEC's rule (the first cell after the
box free) and the reading keep_clear = "room" (room for the vehicles of the movement already in
the box too), docs/model.md, "Why the grid locks"."""

import pytest

from core.config import KEY_NEUTRAL, ConfigError, Scenario
from core.run import scenario_key
from core.simulation import Simulation


def _trapped(keep_clear, duration_s=3600):
    """Box vehicles standing because the first cell of their exit link is taken (sampled every
    10 s), and the run's vehicle count at the end."""
    sim = Simulation(Scenario(grid=(4, 4), q=300, turn_left=0.2, turn_right=0.1, stages="lead-lefts",
                              pocket_cells=8, controller="fixed", duration_s=duration_s, seed=1,
                              keep_clear=keep_clear))
    net = sim.network.arrays
    box = {int(c) for c in net.int_box.ravel()}
    trapped = 0
    for t in range(0, duration_s, 10):
        sim.step(10)
        v = sim.vehicles()
        taken = {int(c) for c in v["cell"]}
        for lane, pos, cell, vel in zip(v["lane"], v["pos"], v["cell"], v["vel"]):
            if int(cell) not in box:
                continue
            ahead = int(net.lane_cell[lane, pos + 1])   # a box cell is never a lane's last
            trapped += int(int(cell) in box and vel == 0 and ahead not in box and ahead in taken)
    return trapped, sim


def test_room_keeps_vehicles_out_of_a_box_they_could_not_leave():
    cell, _ = _trapped("cell")
    room, sim = _trapped("room")
    assert cell > 50                      # the SPEC's rule lets the vehicle ahead take the last cell
    assert room <= cell // 20
    m = sim.result().to_dict()
    assert m["vehicles_generated"] == m["vehicles_completed"] + m["vehicles_in_network"] + m["vehicles_in_entry_queues"]
    assert m["vehicles_completed"] > 0


def test_cell_is_the_default_and_keeps_the_stored_run_keys():
    data = Scenario().to_dict()
    assert data["keep_clear"] == "cell" and KEY_NEUTRAL["keep_clear"] == "cell"
    assert scenario_key(data) == scenario_key({k: v for k, v in data.items() if k != "keep_clear"})
    assert scenario_key(Scenario(keep_clear="room").to_dict()) != scenario_key(data)


@pytest.mark.parametrize("fields", [{"keep_clear": "wide"}, {"keep_clear": "room", "link_cells": 3}])
def test_bad_keep_clear_is_refused_by_name(fields):
    with pytest.raises(ConfigError) as err:
        Scenario(**fields)
    assert err.value.field == "keep_clear"
