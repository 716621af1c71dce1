"""The named alternatives to the default readings (docs/model.md, `socsim reproduce --ablation`):
scenario fields ``entry`` and ``demand``, controller options, and their validation."""

import pytest

from core.config import ConfigError, Scenario
from core.simulation import Simulation


def test_a_dropped_arrival_is_one_the_queueing_run_generated():
    """Common random numbers: the arrival draws do not depend on the state, so every arrival of
    the queueing run is either generated or dropped in the dropping one; the dropping run's
    entry queues never hold a vehicle past its second."""
    base = Scenario(grid=(2, 2), q=720, duration_s=3600, seed=3, controller="fixed")
    queued = Simulation(base).run().to_dict()
    dropped = Simulation(base.replace(entry="drop")).run().to_dict()
    assert queued["vehicles_not_generated"] == 0
    assert dropped["vehicles_not_generated"] > 0
    assert dropped["vehicles_generated"] + dropped["vehicles_not_generated"] == queued["vehicles_generated"]
    for c in ("fast", "slow"):
        b = dropped["by_class"][c]
        assert b["vehicles_generated"] + b["vehicles_not_generated"] == queued["by_class"][c]["vehicles_generated"]
    assert dropped["vehicles_in_entry_queues"] == 0
    assert dropped["vehicles_generated"] == (dropped["vehicles_completed"] + dropped["vehicles_in_network"])


def test_network_demand_is_q_split_over_the_entries():
    """q = 720 veh/h for the 16 entries of 4 × 4 is 45 veh/h at each: the very same run."""
    network = Simulation(Scenario(q=720, demand="network", duration_s=1800, controller="fixed")).run().to_dict()
    per_entry = Simulation(Scenario(q=45, duration_s=1800, controller="fixed")).run().to_dict()
    for name in ("avg_delay_s", "vehicles_generated", "vehicles_completed"):
        assert network[name] == per_entry[name]


def test_set_demand_keeps_the_demand_reading():
    sim = Simulation(Scenario(grid=(2, 2), q=800, demand="network", duration_s=60))
    sim.set_demand(q=400)
    assert sim.world.env.demand_prob[0] == pytest.approx(400 / 8 / 3600)


@pytest.mark.parametrize("changes,field,text", [
    ({"entry": "vanish"}, "entry", "must be one of queue, drop"),
    ({"demand": 3}, "demand", "must be one of per_entry, network"),
    ({"controller": "soc2", "controller_params": {"window": "guess"}}, "controller_params.window",
     "must be one of interval, queue"),
    ({"controller": "soc2m", "controller_params": {"horizon": 1}}, "controller_params.horizon",
     "must be one of stream, common"),
    ({"controller": "sotl", "controller_params": {"platoon_count": "some"}}, "controller_params.platoon_count",
     "must be one of moving, all"),
    ({"controller": "socm", "controller_params": {"window": "queue"}}, "controller_params.window",
     "unknown parameter"),
    ({"controller": "soc", "controller_params": {"t_crit_s": -1}}, "controller_params.t_crit_s",
     "between 0 and 3600"),
])
def test_bad_readings_are_refused_by_name(changes, field, text):
    with pytest.raises(ConfigError) as err:
        Scenario(**changes)
    assert err.value.field == field and text in str(err.value)


def test_defaults_are_the_argued_readings():
    assert Scenario().entry == "queue" and Scenario().demand == "per_entry"
    assert dict(Scenario(controller="soc2m").controller_params)["window"] == "interval"
    assert dict(Scenario(controller="soc2").controller_params)["horizon"] == "stream"
    assert dict(Scenario(controller="sotl").controller_params)["platoon_count"] == "moving"
    assert dict(Scenario(controller="soc").controller_params)["t_crit_s"] == 120


def test_common_horizon_costs_the_green_streams_over_setup_plus_minimum_green():
    """1 × 1, VSN, NS green with 4 vehicles standing at the northbound stop line: under a
    switch they stand for the whole horizon, so the switch's cost grows by τ steps per vehicle
    and endpoint (the red-now streams are empty)."""
    from core.network import NORTHBOUND

    costs = {}
    for horizon in ("stream", "common"):
        sim = Simulation(Scenario(grid=(1, 1), q=0, duration_s=10, controller="soc2", detection="vsn",
                                  controller_params={"horizon": horizon}))
        lane = sim.network.arrays.appr_lane[NORTHBOUND]
        stop = sim.network.arrays.appr_stop[NORTHBOUND]
        for k in range(4):
            sim.place_vehicle(lane, stop - 1 - k, 0, vel=0)
        sim.step(1)
        costs[horizon] = (sim.world.dec.cost_lo[0, 1], sim.world.dec.cost_hi[0, 1])
    tau = 5
    assert costs["common"][0] == costs["stream"][0] + 4 * tau
    assert costs["common"][1] == costs["stream"][1] + 4 * tau
