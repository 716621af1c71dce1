"""Same seed, same bytes; common random numbers across controllers."""

import json

import numpy as np

from core.config import Scenario
from core.simulation import Simulation


def test_same_seed_gives_byte_identical_results():
    scenario = Scenario(grid=(3, 3), q=500, duration_s=1800, seed=42, controller="maxpressure")
    a = json.dumps(Simulation(scenario).run().to_dict(timeseries=True), sort_keys=True)
    b = json.dumps(Simulation(scenario).run().to_dict(timeseries=True), sort_keys=True)
    assert a == b
    c = json.dumps(Simulation(scenario.replace(seed=43)).run().to_dict(timeseries=True), sort_keys=True)
    assert a != c


def _new_arrivals(sim, t):
    """(entry, class) of every vehicle generated at second t: still queued or just entered."""
    tr = sim.world.tr
    cap = tr.q_gen.shape[1]
    found = []
    for e in range(tr.q_count.shape[0]):
        idx = (tr.q_head[e] + np.arange(tr.q_count[e])) % cap
        found += [(e, int(c)) for g, c in zip(tr.q_gen[e, idx], tr.q_cls[e, idx]) if g == t]
    v = sim.vehicles()
    n_entries = sim.network.n_entries
    found += [(int(s % n_entries), int(c)) for s, c, g in zip(v["serial"], v["cls"], v["generated_s"]) if g == t]
    return sorted(found)


def test_controllers_on_one_seed_see_identical_arrivals_and_classes():
    base = Scenario(grid=(2, 3), q=900, slow_fraction=0.4, duration_s=900, seed=9)
    sims = [Simulation(base.replace(controller=c)) for c in ("fixed", "maxpressure")]
    total = 0
    differed = False
    for t in range(base.duration_s):
        for sim in sims:
            sim.step(1)
        arrivals = [_new_arrivals(sim, t) for sim in sims]
        assert arrivals[0] == arrivals[1]
        total += len(arrivals[0])
        differed |= not np.array_equal(sims[0].world.tr.occ, sims[1].world.tr.occ)
    assert total > 0.8 * 900 / 3600 * base.duration_s * sims[0].network.n_entries
    assert differed  # the controllers did make the traffic differ
