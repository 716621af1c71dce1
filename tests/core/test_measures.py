"""Measures of SPEC §6: free-flow delay ≈ 0; accrued delay of vehicles left in the network
and in entry queues; the per-minute series."""

import numpy as np
import pytest

from core.config import Scenario
from core.simulation import Simulation


@pytest.mark.parametrize("cls, f", [("fast", 0.0), ("slow", 1.0)])
def test_free_flow_delay_is_zero_for_vehicles_that_never_see_red(cls, f):
    # 1 × 1, NS green for the first 300 s: NS vehicles drive their 82 cells in free flow
    # (one class at a time and light demand: a vehicle caught behind a slower one is not in
    # free flow). Pooled over 20 seeds: ~150 vehicles, standard error ≈ 0.25 s.
    delay, n = 0.0, 0
    for seed in range(1, 21):
        scenario = Scenario(grid=(1, 1), q=60, slow_fraction=f, duration_s=290, seed=seed,
                            controller_params={"cycle_s": 600})
        b = Simulation(scenario).run().measures["by_class"][cls]
        delay += b["avg_delay_completed_s"] * b["vehicles_completed"]
        n += b["vehicles_completed"]
    assert n > 100
    assert delay / n == pytest.approx(0.0, abs=1.0)


def test_delay_counts_vehicles_left_in_network_and_queues():
    scenario = Scenario(grid=(1, 1), q=2400, duration_s=900, seed=2)
    sim = Simulation(scenario)
    m = sim.run().measures
    tr, env, met = sim.world.tr, sim.world.env, sim.world.met
    assert m["vehicles_in_entry_queues"] > 0 and m["vehicles_in_network"] > 0
    v = sim.vehicles()
    t = scenario.duration_s
    in_net = ((t - v["generated_s"]) - v["pos"] / env.ff_speed[v["cls"].astype(int)]).sum()
    cap = tr.q_gen.shape[1]
    queued = sum((t - tr.q_gen[e, (tr.q_head[e] + np.arange(tr.q_count[e])) % cap]).sum()
                 for e in range(len(tr.q_count)))
    total = met.delay_done.sum() + in_net + queued
    assert m["avg_delay_s"] == pytest.approx(total / met.generated.sum())
    assert m["avg_delay_s"] > m["avg_delay_completed_s"]  # the jam is not rewarded
    assert m["vehicles_generated"] == m["vehicles_completed"] + m["vehicles_in_network"] + \
        m["vehicles_in_entry_queues"]


def test_per_minute_series_ends_at_the_totals():
    scenario = Scenario(grid=(2, 2), q=400, duration_s=1200, seed=8)
    r = Simulation(scenario).run()
    ts, m = r.timeseries, r.measures
    assert len(ts["t_s"]) == 20 and ts["t_s"][-1] == 1200
    assert ts["vehicles_generated"][-1] == m["vehicles_generated"]
    assert ts["vehicles_completed"][-1] == m["vehicles_completed"]
    assert ts["vehicles_in_network"][-1] == m["vehicles_in_network"]
    assert np.all(np.diff(ts["vehicles_completed"]) >= 0)
    assert all(0 < s <= 2 for s in ts["mean_speed_cells_s"])
