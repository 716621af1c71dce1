"""The agents over m stages (docs/model.md, "Turning movements", "Agents over m stages"):
Algorithm 2 over m through the real SOC_2M (the paper's Fig. 2), SOTL's counters per red
stage, the traffic models reading each vehicle's turn (head-of-line blocking), and RVD's turn
indication."""

import numpy as np
import pytest

from core.config import ConfigError, Scenario
from core.interval import certainly_less, possibly_less
from core.run import scenario_key
from core.simulation import Simulation

L = 40  # link cells: the stop line is before lane cell 40 on every lane of a 1 × 1 grid
NORTH, SOUTH, WEST, EAST = 0, 1, 2, 3  # the lanes of a 1 × 1 grid = its approaches' directions


def _first_decision(controller, vehicles, stages="lead-lefts", **fields):
    """One intersection, no demand, VSN; ``vehicles``: (lane, pos, speed, turn), front first
    per lane. Returns the decision record of t = 0 (the current action is stage 0) by action
    name, and the simulation."""
    sim = Simulation(Scenario(grid=(1, 1), q=0, controller=controller, detection="vsn", stages=stages,
                              duration_s=120, seed=1, record_decisions=True, **fields))
    for lane, pos, vel, turn in vehicles:
        sim.place_vehicle(lane, pos, vel=vel, turn=turn)
    sim.step(1)
    rec = sim.decisions(0)
    names = sim.network.action_names
    cost = {n: (float(rec[f"cost_lo_{n}"][0, 0]), float(rec[f"cost_hi_{n}"][0, 0])) for n in names}
    return {"decided": bool(rec["decided"][0, 0]), "chosen": names[int(rec["chosen"][0, 0])],
            "certain": bool(rec["certain"][0, 0]), "cost": cost}, sim


def _moving(lanes, back_from, count):
    """``count`` straight vehicles per lane at speed 2, every third cell from ``back_from`` back."""
    return [(lane, back_from - 3 * k, 2, "straight") for lane in lanes for k in range(count)]


def _standing(lanes, count, turn="straight"):
    return [(lane, L - 1 - k, 0, turn) for lane in lanes for k in range(count)]


# -- the paper's Fig. 2 through SOC_2M's decision record (lead-lefts: 1 NS-left, 2 NS, 3 WE) --
def test_fig2_stage_3_certainly_below_1_and_possibly_below_2_is_chosen():
    """Fig. 2 (middle): C(3) < C(1) certainly, C(2) overlaps C(1), C(3) ≺ C(2): SOC_2M leaves
    the current stage 1 for stage 3. Queues stand on N and S (straight: NS-left holds them),
    vehicles approach on W and E."""
    rec, _ = _first_decision("soc2m", _standing((NORTH, SOUTH), 3) + _moving((WEST, EAST), L - 10, 3))
    c1, c2, c3 = rec["cost"]["NS-left"], rec["cost"]["NS"], rec["cost"]["WE"]
    assert rec["decided"]
    assert certainly_less(*c3, *c1)
    assert not certainly_less(*c2, *c1) and not certainly_less(*c1, *c2)   # 2 overlaps 1
    assert possibly_less(*c3, *c2)
    assert rec["chosen"] == "WE" and rec["certain"]


def test_fig2_stages_2_and_3_overlapping_1_keep_it():
    """Fig. 2 (left): neither C(2) nor C(3) is certainly below C(1): SOC_2M keeps stage 1,
    an uncertain decision, although stage 3's centre is the lowest (SOC_2 would switch)."""
    vehicles = _moving((NORTH, SOUTH), L - 12, 3) + _moving((WEST, EAST), L - 12, 3)
    rec, _ = _first_decision("soc2m", vehicles)
    c1, c2, c3 = rec["cost"]["NS-left"], rec["cost"]["NS"], rec["cost"]["WE"]
    assert not certainly_less(*c2, *c1) and not certainly_less(*c3, *c1)
    assert sum(c3) < sum(c1)
    assert rec["chosen"] == "NS-left" and not rec["certain"]
    centre, _ = _first_decision("soc2", vehicles)
    assert centre["chosen"] == "WE"


# -- the traffic models read each vehicle's turn ---------------------------------------------
@pytest.mark.parametrize("controller", ["soc", "soc2", "socm", "soc2m"])
def test_a_held_left_turner_blocks_the_straight_vehicles_behind_it(controller):
    """protected-lefts (NS, NS-left, WE, WE-left), current NS: on the north approach a left
    turner stands at the line with three straight vehicles behind. NS serves none of them
    (head-of-line blocking: one lane per approach); NS-left serves the turner, so only it
    has a window T(α) (eq. 13). SOC and SOC_M with eq. 12 as written (``empty_stage = hold``,
    set: beyond the paper's network the default is ``leave``)."""
    params = {"empty_stage": "hold"} if controller in ("soc", "socm") else {}
    held, sim = _first_decision(controller, [(NORTH, L - 1, 0, "left")] + _standing((NORTH,), 4)[1:],
                                stages="protected-lefts", controller_params=params)
    straight, _ = _first_decision(controller, _standing((NORTH,), 4), stages="protected-lefts",
                                  controller_params=params)
    windows = {n: float(sim.decisions(0)[f"window_{n}"][0, 0]) for n in sim.network.action_names}
    assert windows["NS-left"] > 5 and windows["NS"] == windows["WE"] == windows["WE-left"] == 0
    if controller in ("soc2", "soc2m"):
        # simulated S: NS holds the same standing vehicles as WE; NS-left lets the turner go
        assert held["cost"]["NS"] == held["cost"]["WE"] == held["cost"]["WE-left"]
        assert held["chosen"] == "NS-left"
        assert straight["cost"]["NS"][1] < straight["cost"]["WE"][0] and straight["chosen"] == "NS"
    else:
        # eq. 12: Δw of a switch counts the vehicles NS serves: none behind the turner, four straight
        assert straight["cost"]["WE"][0] - held["cost"]["WE"][0] == 4 * 5
        # and eq. 12 keeps a current stage that serves nobody while every switch costs more than
        # one second of everybody's waiting (docs/model.md, "Agents over m stages"; the reading
        # empty_stage = leave: the next test)
        assert held["chosen"] == "NS"


@pytest.mark.parametrize("controller", ["soc", "socm"])
def test_empty_stage_leave_chooses_among_the_stages_with_vehicles(controller):
    """The reading ``empty_stage = leave`` (docs/model.md, "Agents over m stages"): a current
    stage that serves nobody the agent knows is left for a stage with vehicles to serve, chosen
    by the agent's own rule among those; the costs are eq. 12's as before. Beyond the paper's
    network ``leave`` is the default (core/readings.py)."""
    turner = [(NORTH, L - 1, 0, "left")] + _standing((NORTH,), 4)[1:]   # NS serves nobody
    hold, _ = _first_decision(controller, turner, stages="protected-lefts", controller_params={"empty_stage": "hold"})
    leave, sim = _first_decision(controller, turner, stages="protected-lefts",
                                 controller_params={"empty_stage": "leave"})
    assert sim.scenario.controller_params["empty_stage"] == "leave"
    default, sim = _first_decision(controller, turner, stages="protected-lefts")
    assert sim.scenario.controller_params["empty_stage"] == "leave" and default == leave
    assert hold["chosen"] == "NS"                    # eq. 12 as written holds the empty stage
    assert leave["cost"] == hold["cost"]
    assert leave["chosen"] == "NS-left" and leave["certain"]   # the only stage that serves someone
    # W and E wait too: the choice is among NS-left and WE (never the empty WE-left), by the rule
    both = turner + _standing((WEST, EAST), 3)
    rec, _ = _first_decision(controller, both, stages="protected-lefts", controller_params={"empty_stage": "leave"})
    serving = ("NS-left", "WE")
    assert rec["chosen"] in serving
    other = next(n for n in serving if n != rec["chosen"])
    assert not certainly_less(*rec["cost"][other], *rec["cost"][rec["chosen"]])
    if controller == "soc":
        assert rec["cost"][rec["chosen"]][0] <= rec["cost"][other][0]
    # a current stage with vehicles to serve is not affected: the same decision record as eq. 12's
    straight, _ = _first_decision(controller, _standing((NORTH,), 4), stages="protected-lefts",
                                  controller_params={"empty_stage": "leave"})
    assert straight == _first_decision(controller, _standing((NORTH,), 4), stages="protected-lefts",
                                       controller_params={"empty_stage": "hold"})[0]
    assert straight["chosen"] == "NS"


@pytest.mark.parametrize("controller", ["soc", "socm"])
def test_empty_stage_hold_is_the_default_and_keeps_the_stored_run_keys(controller):
    data = Scenario(controller=controller).to_dict()
    assert data["controller_params"]["empty_stage"] == "hold"
    before = {**data, "controller_params": {k: v for k, v in data["controller_params"].items()
                                            if k != "empty_stage"}}   # a run stored before the option existed
    assert scenario_key(data) == scenario_key(before)
    leave = Scenario(controller=controller, controller_params={"empty_stage": "leave"}).to_dict()
    assert scenario_key(leave) != scenario_key(data)
    with pytest.raises(ConfigError) as err:
        Scenario(controller=controller, controller_params={"empty_stage": "skip"})
    assert err.value.field == "controller_params.empty_stage"


# -- SOTL over m stages: a counter per red stage, the next due stage in cycle order ------------
def _sotl_first_switch(vehicles):
    sim = Simulation(Scenario(grid=(1, 1), q=0, controller="sotl", detection="vsn", stages="lead-lefts",
                              duration_s=120, seed=1, controller_params={"theta": 20}))
    for lane, pos, vel, turn in vehicles:
        sim.place_vehicle(lane, pos, vel=vel, turn=turn)
    for _ in range(60):
        sim.step(1)
        if sim.signals()["switches"][0] > 0:
            break
    return sim.network.action_names[int(sim.signals()["action"][0])], sim


def test_sotl_skips_a_stage_without_vehicles_and_keeps_cycle_order():
    # only W / E wait: NS's counter stays 0, so SOTL goes from NS-left straight to WE
    to, _ = _sotl_first_switch(_standing((WEST, EAST), 3))
    assert to == "WE"
    # N / S straight and W / E both wait: the next stage in cycle order (NS) goes first
    to, sim = _sotl_first_switch(_standing((NORTH, SOUTH), 3) + _standing((WEST, EAST), 3))
    assert to == "NS"
    assert sim.controller.state.counters[0, 2] >= 20   # WE's counter went on counting, due next


# -- what the agents know of turns ----------------------------------------------------------
@pytest.mark.parametrize("detection", ["rvd", "vsn"])
def test_the_agents_know_each_vehicles_turn(detection):
    """Where a stage shows part of an approach's turns, the observation keeps each vehicle's
    turn: the truth under VSN, the entry detector's turn indication under RVD (FIFO per link:
    the estimate's k-th vehicle is the link's k-th). Without such stages no turn is read."""
    sim = Simulation(Scenario(grid=(2, 2), q=360, turn_left=0.2, turn_right=0.1, controller="soc2m",
                              detection=detection, stages="protected-lefts", duration_s=600, seed=3))
    obs, net = sim.controller.state.obs, sim.network.arrays
    assert obs.movements
    compared = 0
    for _ in range(600):
        v = sim.vehicles()
        sim.step(1)   # observed at the step's start, before anyone moves
        appr = net.lane_appr[v["lane"], v["pos"]]
        for a in range(len(net.appr_int)):
            on = np.flatnonzero(appr == a)
            truth = v["turn"][on[np.argsort(-v["pos"][on], kind="stable")]]
            assert obs.n[a] == len(truth)
            assert np.array_equal(obs.turn[a, :obs.n[a]], truth)
            compared += len(truth)
    assert compared > 5000
    plain = Simulation(Scenario(grid=(2, 2), turn_left=0.2, controller="soc2m", detection=detection))
    assert not plain.controller.state.obs.movements   # two-phase shows every turn of an approach or none


@pytest.mark.parametrize("upstream, served", [("front_run", 0), ("movement", 3)])
def test_max_pressure_reads_a_held_lane_by_its_upstream_reading(upstream, served):
    """protected-lefts, a left turner at the north line with three straight vehicles behind:
    NS's upstream on that approach is the front run its green can serve (none: the turner
    holds the lane) or, read as Varaiya's per-movement queue, the three straight vehicles."""
    rec, _ = _first_decision("maxpressure", [(NORTH, L - 1, 0, "left")] + _standing((NORTH,), 4)[1:],
                             stages="protected-lefts", turn_left=0.2, turn_right=0.1,
                             controller_params={"upstream": upstream, "variant": "varaiya"})
    pressure = {n: -lo for n, (lo, _) in rec["cost"].items()}
    assert pressure["NS"] == served and pressure["NS-left"] == 1   # exits empty: pressure = upstream
    assert pressure["WE"] == pressure["WE-left"] == 0
