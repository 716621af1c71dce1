"""Detection (SPEC §3): VSN sees the truth; the RVD estimate follows from events only."""

import numpy as np
import pytest

from core.config import Scenario
from core.controllers import agent
from core.interval import endpoint_step
from core.network import Network
from core.simulation import Simulation


def _truth(sim):
    """Per approach: (cells on the incoming link front first, speeds)."""
    net = sim.network.arrays
    v = sim.vehicles()
    out = {a: ([], []) for a in range(len(net.appr_int))}
    for lane, pos, vel in zip(v["lane"], v["pos"], v["vel"]):  # lane by lane, front to back
        a = net.lane_appr[lane, pos]
        if a >= 0:
            out[a][0].append(int(pos - net.appr_origin[a]))   # the agents' coordinates (the stop cell at obs.stop)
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


UNEVEN = {"we_links": (10, 25, 8, 30), "ns_links": (12, 20, 6)}   # blocks of 8 to 25 cells, entries of 10 to 30


@pytest.mark.parametrize("uneven", [False, True])
@pytest.mark.parametrize("detection", ["rvd", "vsn"])
def test_estimate_counts_match_links_in_random_traffic(detection, uneven):
    """Also on a grid of uneven blocks: every approach viewed over the longest incoming link,
    a shorter one starting further along (``appr_origin``), its stop cell where the others' is."""
    scenario = Scenario(grid=(2, 3), q=500, controller="soc2m", detection=detection, duration_s=600, seed=2)
    sim = Simulation(scenario, network=Network.grid(2, 3, **UNEVEN) if uneven else None)
    obs = sim.controller.state.obs
    net = sim.network.arrays
    assert obs.stop == sim.network.link_cells == (30 if uneven else 40)
    assert np.array_equal(net.appr_stop - net.appr_origin, np.full(len(net.appr_int), obs.stop))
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


@pytest.mark.parametrize("detection", ["rvd", "vsn"])
def test_estimate_moves_by_red_updates_between_events(detection):
    """What SOC_M's reuse of recorded red runs rests on: while ``epoch[a]`` stays the same,
    approach a's estimate at the next step is its state now advanced by one red update of
    the interval model (each endpoint with its own v_max); VSN starts a new epoch every step."""
    scenario = Scenario(grid=(2, 2), q=540, slow_fraction=0.2, controller="socm", detection=detection,
                        duration_s=900, seed=4)
    sim = Simulation(scenario)
    obs = sim.controller.state.obs
    stop, vmax_lo, vmax_hi = obs.stop, obs.vmax_lo, obs.vmax_hi
    sim.step(1)
    same = 0
    for _ in range(scenario.duration_s - 1):
        before = [a.copy() for a in (obs.n, obs.epoch, obs.xlo, obs.vlo, obs.xhi, obs.vhi)]
        sim.step(1)
        n0, epoch0, xlo, vlo, xhi, vhi = before
        for a in range(len(n0)):
            if detection == "vsn":
                assert obs.epoch[a] == epoch0[a] + 1
                continue
            if obs.epoch[a] != epoch0[a] or n0[a] == 0:
                continue
            n = n0[a]
            assert obs.n[a] == n
            for x, v, vmax, xs, vs in ((xlo, vlo, vmax_lo, obs.xlo, obs.vlo), (xhi, vhi, vmax_hi, obs.xhi, obs.vhi)):
                endpoint_step(x, v, a, n, vmax, stop, True)
                assert xs[a, :n].tolist() == x[a, :n].tolist() and vs[a, :n].tolist() == v[a, :n].tolist()
            same += 1
    assert detection == "vsn" or same > 2000


@pytest.mark.parametrize("max_updates", [None, 12])
def test_reusing_recorded_red_runs_changes_no_decision(max_updates, monkeypatch):
    """SOC_M under RVD answers its waiting counts from recorded red runs (memo_waiting);
    switched off (every query stepped afresh), every cost, window and choice is the same.
    With records of 12 updates only, longer queries are stepped and records restart often."""
    if max_updates is not None:
        monkeypatch.setattr(agent, "MEMO_MAX_UPDATES", max_updates)
    histories = []
    for memo in (1, 0):
        scenario = Scenario(grid=(3, 3), q=540, slow_fraction=0.2, controller="socm", detection="rvd",
                            duration_s=1800, record_decisions=True, seed=5)
        sim = Simulation(scenario)
        assert sim.controller.state.memo.counts.shape[1] == 1 + min(125, max_updates or 256)
        state = sim.controller.state
        sim.controller.state = state._replace(config=state.config._replace(reuse_red_runs=bool(memo)))
        sim.run()
        histories.append(sim.decision_history())
    with_memo, without = histories
    assert with_memo.keys() == without.keys()
    for key in with_memo:
        assert np.array_equal(with_memo[key], without[key], equal_nan=True), key
    assert (with_memo["decided"] == 1).sum() > 10000
