"""Detection (SPEC §3): VSN sees the truth; the RVD estimate follows from events only."""

import numpy as np
import pytest

from core.config import Scenario
from core.simulation import Simulation


def _truth(sim):
    """Per approach: (cells on the incoming link front first, speeds)."""
    net = sim.network.arrays
    v = sim.vehicles()
    out = {a: ([], []) for a in range(len(net.appr_int))}
    for lane, pos, vel in zip(v["lane"], v["pos"], v["vel"]):  # lane by lane, front to back
        a = net.lane_appr[lane, pos]
        if a >= 0:
            out[a][0].append(int(pos - net.appr_first[a]))
            out[a][1].append(int(vel))
    return out


@pytest.mark.parametrize("controller", ["soc2m", "socm"])
def test_rvd_upper_endpoint_is_exact_in_a_deterministic_plant(controller):
    # p = 0 and every vehicle fast (v_max = 2): the upper endpoint runs the plant's own rule
    scenario = Scenario(grid=(2, 2), q=600, slow_fraction=0.0, p_fast=0.0, p_slow=0.0, controller=controller,
                        detection="rvd", duration_s=900, seed=6)
    sim = Simulation(scenario)
    obs = sim.controller.state.obs
    checked = 0
    for _ in range(scenario.duration_s):
        truth = _truth(sim)  # state at the start of the step = what the agent estimates in it
        sim.step(1)
        for a, (cells, _) in truth.items():
            n = obs.n[a]
            assert n == len(cells), f"approach {a}: estimate holds {n} vehicles, link holds {len(cells)}"
            assert obs.xhi[a, :n].tolist() == cells
            assert np.all(obs.xlo[a, :n] <= obs.xhi[a, :n])
            checked += n
    assert checked > 5000


@pytest.mark.parametrize("detection", ["rvd", "vsn"])
def test_estimate_counts_match_links_in_random_traffic(detection):
    scenario = Scenario(grid=(2, 3), q=500, controller="soc2m", detection=detection, duration_s=600, seed=2)
    sim = Simulation(scenario)
    obs = sim.controller.state.obs
    for _ in range(scenario.duration_s):
        truth = _truth(sim)
        sim.step(1)
        for a, (cells, speeds) in truth.items():
            assert obs.n[a] == len(cells)
            if detection == "vsn":
                n = obs.n[a]
                assert obs.xlo[a, :n].tolist() == cells == obs.xhi[a, :n].tolist()
                assert obs.vhi[a, :n].tolist() == [min(v, 2) for v in speeds]
                assert obs.vlo[a, :n].tolist() == [min(v, 1) for v in speeds]
