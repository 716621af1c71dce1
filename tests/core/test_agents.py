"""The paper's agents: Algorithm 1's critical window, every controller under both detections."""

import numpy as np
import pytest

from core.config import Scenario
from core.controllers import registry
from core.simulation import Simulation


@pytest.mark.parametrize("controller", ["soc", "soc2", "socm", "soc2m"])
def test_no_approach_with_vehicles_waits_longer_than_t_crit_plus_setup_plus_min_green(controller):
    scenario = Scenario(grid=(3, 3), q=720, controller=controller, duration_s=1800, seed=4)
    sim = Simulation(scenario)
    net, sig, tr = sim.network.arrays, sim.world.sig, sim.world.tr
    bound = 120 + scenario.setup_time_s + scenario.min_green_s
    longest = 0
    for _ in range(scenario.duration_s):
        sim.step(1)
        for i in range(net.int_box.shape[0]):
            for axis in (0, 1):
                approaches = net.int_appr[i][net.appr_axis[net.int_appr[i]] == axis]
                waiting = sum(tr.link_count[net.appr_link_in[a]] for a in approaches)
                if waiting:
                    longest = max(longest, sig.red_time[i, axis])
                    assert sig.red_time[i, axis] <= bound, f"intersection {i}, axis {axis}"
    assert longest > 60  # the demand really made streams wait long


@pytest.mark.slow
@pytest.mark.parametrize("detection", ["rvd", "vsn"])
@pytest.mark.parametrize("controller", registry.names())
def test_every_controller_runs_3h_at_low_medium_high_demand_and_conserves_vehicles(controller, detection):
    for q in (144, 540, 720):
        sim = Simulation(Scenario(controller=controller, detection=detection, q=q, seed=1))
        m = sim.run().measures
        assert m["vehicles_generated"] == m["vehicles_completed"] + m["vehicles_in_network"] + \
            m["vehicles_in_entry_queues"]
        assert m["vehicles_completed"] > 0.5 * m["vehicles_generated"] or q > 144
        assert m["decisions"] > 0
        assert np.isfinite(m["avg_delay_s"])


def test_decision_records_of_an_interval_agent():
    scenario = Scenario(grid=(2, 2), q=500, controller="soc2m", duration_s=600, record_decisions=True, seed=3)
    sim = Simulation(scenario)
    sim.run()
    h = sim.decision_history()
    decided = h["decided"] == 1
    assert decided.sum() > 1500
    lo, hi = h["cost_lo_NS"][decided], h["cost_hi_NS"][decided]
    assert np.all(lo <= hi)
    uncertain = h["certain"][decided] == 0
    assert uncertain.any() and not uncertain.all()
    # an uncertain decision never leaves the current action (Algorithm 2); some certain ones do
    current, chosen = h["current"][decided], h["chosen"][decided]
    assert np.all(chosen[uncertain] == current[uncertain])
    assert np.any(chosen[~uncertain] != current[~uncertain])


@pytest.mark.parametrize("controller, threads", [("soc", 1), ("soc2", 1), ("socm", 1), ("soc2m", 1), ("soc2m", 2)])
def test_skipping_the_decisions_of_the_minimum_green_changes_no_vehicle_and_drops_exactly_those(controller, threads):
    """``in_min_green = skip`` (the default): no decision while the signal would refuse any
    switch. Every vehicle moves as under ``decide`` (Algorithm 1 as written); the records lack
    exactly the decisions taken before the green had lasted the minimum green, every other
    record is the same, and each skipped second records until when the minimum green holds."""
    base = Scenario(grid=(3, 3), q=540, controller=controller, duration_s=900, seed=6, record_decisions=True,
                    controller_params={"in_min_green": "decide"})
    full = Simulation(base)
    young = np.zeros((base.duration_s, full.network.n_intersections), bool)   # greens younger than the minimum green
    green = np.zeros(young.shape, np.int64)
    setup = np.zeros(young.shape, np.int64)
    for t in range(base.duration_s):
        sig = full.signals()
        green[t], setup[t] = sig["green_time"], sig["setup_left"]
        young[t] = (sig["green_time"] < base.min_green_s) & (sig["setup_left"] == 0)
        assert np.array_equal(sig["held_until"] >= 0, young[t])
        assert np.array_equal(sig["held_until"][young[t]], t + base.min_green_s - sig["green_time"][young[t]])
        full.step(1)
    skip = Simulation(base.replace(controller_params={}), threads=threads)
    assert skip.scenario.controller_params["in_min_green"] == "skip"
    skip.run()
    a, b = full.result(), skip.result()
    decision_keys = {"decisions", "uncertain_decision_share"}
    assert {k: v for k, v in a.measures.items() if k not in decision_keys} == \
           {k: v for k, v in b.measures.items() if k not in decision_keys}
    assert all(np.array_equal(a.timeseries[k], b.timeseries[k]) for k in a.timeseries)
    va, vb = full.vehicles(), skip.vehicles()
    assert all(np.array_equal(va[k], vb[k]) for k in va)
    ra, rb = full.decision_history(), skip.decision_history()
    dropped = (ra["decided"] > 0) & young
    assert dropped.sum() > 100, "the run really decided during minimum greens"
    assert np.array_equal(rb["decided"] > 0, (ra["decided"] > 0) & ~young)
    kept = rb["decided"] > 0
    for name in ra:
        if name != "decided":
            assert np.array_equal(ra[name][kept], rb[name][kept], equal_nan=True), name
    assert b.measures["decisions"] == a.measures["decisions"] - dropped.sum()
    # held_until: on every row of a young green (decided or not) the second the minimum green ends
    until = np.arange(base.duration_s)[:, None] + base.min_green_s - green
    assert np.array_equal(np.isfinite(rb["held_until"]), young & (setup == 0))
    assert np.array_equal(rb["held_until"][young & (setup == 0)], until[young & (setup == 0)])
