"""Left-turn pockets (core/network/pockets.py, Scenario.pocket_cells): geometry, the rules at every step,
and what they change."""

import numpy as np
import pytest

from core.config import ConfigError, Scenario
from core.jit import numba_threads
from core.network import LEFT, TURNED, Network
from core.simulation import Simulation
from tests.core.test_turns import check_cells_boxes_and_count


def test_without_pockets_every_line_is_an_approach():
    net = Network.grid(3, 2).arrays
    assert (net.appr_pocket == -1).all()
    assert np.array_equal(net.int_lines, net.int_appr)
    assert np.array_equal(net.line_appr, np.arange(len(net.appr_int)))
    assert np.array_equal(net.line_dir, net.appr_dir)


def test_pocket_geometry():
    plain, P = Network.grid(2, 3, link_cells=20), 6
    net = Network.grid(2, 3, link_cells=20, pocket_cells=P)
    a_, b = plain.arrays, net.arrays
    n_lanes, n_appr = plain.n_lanes, len(a_.appr_int)
    assert net.n_lanes == n_lanes + n_appr and net.n_entries == plain.n_entries
    assert net.pocket_cells == P and plain.pocket_cells == 0
    assert net.n_cells == plain.n_cells + n_appr * P
    # the grid's own lanes keep their cells; left turns now merge at the taper
    assert np.array_equal(b.lane_cell[:n_lanes, :a_.lane_cell.shape[1]], a_.lane_cell)
    assert np.array_equal(b.mv_merge[:, LEFT], a_.appr_stop - P)
    for a in range(n_appr):
        lane, stop, pocket = a_.appr_lane[a], a_.appr_stop[a], b.appr_pocket[a]
        assert b.lane_len[pocket] == P + 2
        cells = b.lane_cell[pocket, :P]
        assert (cells >= plain.n_cells).all() and len(set(cells.tolist())) == P
        assert (b.cell_link[cells] == b.cell_link[cells[0]]).all() and b.link_lane[b.cell_link[cells[0]]] == pocket
        # it ends in the approach's first two box cells, behind a stop line of its own
        assert np.array_equal(b.lane_cell[pocket, P:P + 2], a_.lane_cell[lane, stop:stop + 2])
        assert b.lane_stop[pocket, P] == n_appr + a and b.line_appr[n_appr + a] == a
        assert n_appr + a in b.int_lines[a_.appr_int[a]]
        # drawn half a cell inside its lane, beside the lane's last P link cells
        beside = net.cell_xy[a_.lane_cell[lane, stop - P:stop]]
        assert np.allclose(np.abs(net.cell_xy[cells] - beside).sum(1), 0.5)
        assert (b.lane_appr[pocket] == -1).all() and (b.lane_apprs[pocket] == -1).all()


@pytest.mark.parametrize("fields, name", [
    ({"pocket_cells": 39}, "pocket_cells"),
    ({"pocket_cells": -1}, "pocket_cells"),
])
def test_bad_pockets_are_refused_by_name(fields, name):
    with pytest.raises(ConfigError) as err:
        Scenario(**fields)
    assert err.value.field == name


def test_every_controller_runs_pockets_and_one_that_cannot_is_refused(monkeypatch):
    from core.controllers import registry
    from core.controllers.sotl import Sotl

    assert all(registry.get(name).pockets for name in registry.names())
    monkeypatch.setattr(Sotl, "pockets", False)
    with pytest.raises(ConfigError) as err:
        Scenario(pocket_cells=6, controller="sotl")
    assert err.value.field == "pocket_cells" and "sotl" in str(err.value)
    Scenario(pocket_cells=0, controller="sotl")


def test_line_tables_are_the_approach_tables_without_pockets_and_plain_with_them():
    for stages in ("two-phase", "protected-lefts", "lead-lefts"):
        net = Network.grid(2, 2, stages=stages).arrays
        for line, appr in (("line_green", "appr_green"), ("line_serving", "appr_serving"),
                           ("line_plain", "appr_plain"), ("act_line", "act_appr"), ("act_line_wait", "act_wait")):
            assert np.array_equal(getattr(net, line), getattr(net, appr)), (stages, line)
        pk = Network.grid(2, 2, stages=stages, pocket_cells=4).arrays
        n_appr = len(pk.appr_int)
        assert pk.line_plain.all()  # a line carries straight + right, or left: each stage shows all or none
        for a in range(n_appr):
            for act in range(pk.line_green.shape[1]):
                shown = int(pk.appr_green[a, act])
                assert bool(pk.line_green[a, act]) == bool(shown & 0b101)   # the lane: straight, right
                assert bool(pk.line_green[n_appr + a, act]) == bool(shown & 0b010)  # the pocket: left
        for i in range(len(pk.int_appr)):
            for act in range(pk.line_green.shape[1]):
                on, off = set(pk.act_line[i, act]) - {-1}, set(pk.act_line_wait[i, act]) - {-1}
                assert on | off == set(pk.int_lines[i]) and not on & off
                assert all(pk.line_serving[line, act] for line in on)


def _check_pocket_run(scenario, steps, each=None, network=None):
    """Every step: one vehicle per cell, occupancy agrees, no conflicting movements in a box,
    vehicles conserved; a left turn enters its pocket only from the taper into the pocket's first
    cell, nobody else enters one; every stop line (an approach's or a pocket's) is crossed only on
    a green shown for the vehicle's movement, with its exit free. Returns counts of what
    happened."""
    sim = Simulation(scenario, network=network)
    net, P = sim.network.arrays, sim.network.pocket_cells
    n_appr = len(net.appr_int)
    tr, sig = sim.world.tr, sim.world.sig
    seen = {"pocket_entries": 0, "pocket_crossings": 0, "lane_crossings": 0, "passed_a_waiting_left": 0}
    pocket_lanes = set(net.appr_pocket.tolist())
    pocket_appr = {int(lane): a for a, lane in enumerate(net.appr_pocket.tolist()) if lane >= 0}
    for _ in range(steps):
        v0 = sim.vehicles()
        before = {s: (lane, pos, turn, vel) for s, lane, pos, turn, vel in
                  zip(v0["serial"].tolist(), v0["lane"].tolist(), v0["pos"].tolist(), v0["turn"].tolist(),
                      v0["vel"].tolist())}
        occupied_before = tr.occ.copy()
        sim.step(1)
        v = sim.vehicles()
        check_cells_boxes_and_count(sim, v)
        green_during = (sig.setup_left == 0) & (sig.green_time >= 1)
        # only left turns are in pockets
        for lane, pos, turn in zip(v["lane"].tolist(), v["pos"].tolist(), v["turn"].tolist()):
            if lane in pocket_lanes and pos < P:
                assert turn == LEFT, "a vehicle other than a left turn in a pocket"
        standing_at_line = {lane for (lane, pos, _, vel) in before.values() if pos == P - 1 and vel == 0}
        waiting_left = {a for a in range(n_appr) if net.appr_pocket[a] in standing_at_line}
        for serial, lane, pos in zip(v["serial"].tolist(), v["lane"].tolist(), v["pos"].tolist()):
            if serial not in before:
                continue
            lane0, pos0, turn0, _ = before[serial]
            if lane0 in pocket_lanes:
                a = pocket_appr[lane0]
                if pos0 >= P or (lane == lane0 and pos < P):
                    continue
                seen["pocket_crossings"] += 1
            else:
                a = net.lane_appr[lane0, pos0]
                if a < 0:
                    continue
                if lane == net.appr_pocket[a]:
                    taper = net.appr_stop[a] - P  # reached this step, then moved sideways
                    assert turn0 == LEFT and taper - scenario.v_max <= pos0 <= taper and pos == 0, \
                        "entered a pocket off its taper"
                    seen["pocket_entries"] += 1
                    continue
                if lane == lane0 and pos < net.appr_stop[a]:
                    continue
                assert turn0 != LEFT, "a left turn crossed its approach's line instead of its pocket's"
                seen["lane_crossings"] += 1
                seen["passed_a_waiting_left"] += a in waiting_left
            i = net.appr_int[a]
            assert green_during[i] and net.stage_mv[i, sig.action[i], net.line_mv[a, turn0]], "crossed on red"
            assert occupied_before[net.mv_exit[a, turn0]] < 0, "entered a blocked box"
        if each is not None:
            each(sim, seen)
    return sim, seen


@pytest.mark.parametrize("controller", ["fixed", "maxpressure", "sotl", "soc2m"])
@pytest.mark.parametrize("stages", ["two-phase", "protected-lefts", "lead-lefts"])
def test_invariants_with_pockets_every_step(stages, controller):
    scenario = Scenario(grid=(2, 2), q=360, slow_fraction=0.3, turn_left=0.3, turn_right=0.1, pocket_cells=6,
                        stages=stages, controller=controller, duration_s=900, seed=3)
    _, seen = _check_pocket_run(scenario, 900)
    assert seen["pocket_entries"] > 50 and seen["pocket_crossings"] > 50
    assert seen["lane_crossings"] > 100
    if stages != "two-phase":  # lefts wait on red in their pockets while the through stage goes
        assert seen["passed_a_waiting_left"] > 20


@pytest.mark.parametrize("controller", ["fixed", "maxpressure", "sotl", "soc2m"])
def test_invariants_with_pockets_every_step_on_uneven_blocks(controller):
    """Pockets of 4 cells on a grid of uneven blocks (links of 6 to 30 cells, a compiled description)."""
    scenario = Scenario(grid=(2, 3), q=360, slow_fraction=0.3, turn_left=0.3, turn_right=0.1, pocket_cells=4,
                        stages="protected-lefts", controller=controller, duration_s=900, seed=3)
    net = Network.grid(2, 3, stages="protected-lefts", pocket_cells=4, we_links=(10, 25, 8, 30), ns_links=(12, 20, 6))
    _, seen = _check_pocket_run(scenario, 900, network=net)
    assert seen["pocket_entries"] > 50 and seen["pocket_crossings"] > 50 and seen["lane_crossings"] > 100


@pytest.mark.parametrize("controller", ["fixed", "maxpressure", "sotl", "soc", "soc2", "socm", "soc2m"])
def test_invariants_with_pockets_every_step_on_a_split_approach(controller):
    """A network not a grid whose approaches open a turn lane 10 cells before the junction
    (core.network.synthetic.split_approach): the lane is a left-turn pocket, with every rule
    of the grid's pockets."""
    from core.network import synthetic

    net = Network.from_description(synthetic.FIXTURES["split_approach"]())
    scenario = Scenario(q=360, slow_fraction=0.3, turn_left=0.3, turn_right=0.1, pocket_cells=10,
                        controller=controller, duration_s=900, seed=3)
    _, seen = _check_pocket_run(scenario, 900, network=net)
    assert seen["pocket_entries"] > 30 and seen["pocket_crossings"] > 20 and seen["lane_crossings"] > 60


@pytest.mark.parametrize("controller, detection", [("soc2", "vsn"), ("socm", "rvd"), ("soc2m", "rvd")])
def test_invariants_with_coupled_pocket_queues_every_step(controller, detection):
    """The agents with the reading ``pocket_queues = coupled`` (core/interval_pair.py) run the
    same checked plant; with long left-turn queues their prediction differs from the apart one
    (set: with pockets ``coupled`` is the default)."""
    base = Scenario(grid=(2, 2), q=360, slow_fraction=0.3, turn_left=0.3, turn_right=0.1, pocket_cells=4,
                    stages="lead-lefts", controller=controller, detection=detection, duration_s=900, seed=3,
                    controller_params={"pocket_queues": "apart"})
    sim, seen = _check_pocket_run(base.replace(controller_params={"pocket_queues": "coupled"}), 900)
    assert seen["pocket_entries"] > 50 and seen["pocket_crossings"] > 50 and seen["lane_crossings"] > 100
    assert sim.result().measures != Simulation(base).run().measures


def test_a_full_pocket_holds_up_its_lane():
    """Spill-back: with a one-cell pocket and long red for the left stages, a left turn waits at
    the taper while the pocket is full, and the vehicle behind it stands too."""
    scenario = Scenario(grid=(1, 1), q=900, turn_left=0.5, pocket_cells=1, stages="protected-lefts",
                        controller_params={"cycle_s": 400}, duration_s=300, seed=2)

    def spill_back(sim, seen):
        net, P = sim.network.arrays, sim.network.pocket_cells
        tr, cap = sim.world.tr, sim.world.tr.lv_pos.shape[1]
        for a in range(len(net.appr_int)):
            lane, taper = net.appr_lane[a], net.appr_stop[a] - P
            if tr.occ[net.lane_cell[net.appr_pocket[a], 0]] < 0:
                continue
            slots = [(tr.lane_head[lane] + k) % cap for k in range(tr.lane_count[lane])]
            for k, r in enumerate(slots[:-1]):
                behind = slots[k + 1]
                if (tr.lv_pos[lane, r] == taper and tr.lv_mv[lane, r] % 3 == LEFT
                        and tr.lv_pos[lane, behind] == taper - 1 and tr.lv_vel[lane, behind] == 0):
                    seen["spill_back"] = seen.get("spill_back", 0) + 1

    _, seen = _check_pocket_run(scenario, 300, spill_back)
    assert seen.get("spill_back", 0) > 10


@pytest.mark.parametrize("upstream, variant, ns, ns_left", [
    ("front_run", "varaiya", 3, 1), ("movement", "varaiya", 3, 2),
    ("front_run", "capacity", 3 / 40, 1 / 6), ("movement", "capacity", 3 / 40, 1 / 40 + 1 / 6)])
def test_max_pressure_reads_a_pocket_as_the_left_turns_own_queue(upstream, variant, ns, ns_left):
    """protected-lefts, north approach: two straight vehicles at the line, a left turn on the
    lane behind the taper, one more straight behind it, one left turn in the pocket. The left
    turn on the lane blocks no run (it leaves for the pocket): NS serves 3; NS-left serves the
    pocket's (and, read per movement, the lane's left turn too). Capacity-aware, each counts
    over its own link's capacity: the lane's 40 cells, the pocket's 6."""
    P, L = 6, 40
    sim = Simulation(Scenario(grid=(1, 1), q=0, controller="maxpressure", stages="protected-lefts", turn_left=0.2,
                              pocket_cells=P, duration_s=60, record_decisions=True,
                              controller_params={"upstream": upstream, "variant": variant}))
    north = 0
    for pos, turn in ((L - 1, "straight"), (L - 2, "straight"), (L - P - 2, "left"), (L - P - 3, "straight")):
        sim.place_vehicle(north, pos, vel=0, turn=turn)
    sim.place_vehicle(int(sim.network.arrays.appr_pocket[north]), P - 1, vel=0)
    sim.step(1)
    rec = sim.decisions(0)
    pressure = {n: -float(rec[f"cost_lo_{n}"][0, 0]) for n in sim.network.action_names}
    assert pressure["NS"] == pytest.approx(ns) and pressure["NS-left"] == pytest.approx(ns_left)   # exits empty
    assert pressure["WE"] == pressure["WE-left"] == 0


def test_a_left_turn_on_the_lane_is_no_front_of_its_lanes_line():
    """A left turn at the front of its approach's link leaves the lane at the taper and never
    crosses the lane's stop line: it is no front there (so it yields nobody by the gap rule),
    while the pocket's front is a left turn at its distance to the pocket's line."""
    from core.turns import find_fronts

    P, L = 6, 40
    sim = Simulation(Scenario(grid=(1, 1), q=0, turn_left=0.2, pocket_cells=P, duration_s=60))
    net, tr = sim.network.arrays, sim.world.tr
    north, south, n_appr = 0, 1, len(net.appr_int)
    sim.place_vehicle(north, L - P, vel=0, turn="left")        # waiting at its taper
    sim.place_vehicle(south, L - 1, vel=0, turn="straight")
    sim.place_vehicle(int(net.appr_pocket[south]), P - 3, vel=0)
    find_fronts(net.lane_cell, net.lane_apprs, net.appr_stop, net.appr_box, net.appr_first, net.appr_link_in,
                net.appr_pocket, net.lane_len,
                tr.link_count, tr.occ, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_mv, net.mv_turn, 0,
                tr.appr_front, tr.appr_front_gap, tr.line_since)
    assert tr.appr_front[north] == -1 and tr.appr_front[n_appr + north] == -1
    assert tr.appr_front[south] == 0 and tr.appr_front_gap[south] == 1
    assert tr.appr_front[n_appr + south] == LEFT and tr.appr_front_gap[n_appr + south] == 3


@pytest.mark.skipif(numba_threads() < 2, reason="numba has one thread here (NUMBA_NUM_THREADS)")
def test_pockets_give_the_same_run_on_two_threads():
    """Lanes move side by side on threads (core.ca.move_lanes_parallel): a pocket shares its box
    cells with its lane, and the run is still the serial one, measure for measure."""
    threaded = Simulation(Scenario(pocket_cells=6, turn_left=0.2), threads=2)
    assert threaded.threads == 2 and threaded.world.env.threads[0] == 2
    # the agents decide side by side too (one queue per line, or lane and pocket coupled)
    for controller, params in (("maxpressure", {}), ("soc2m", {}), ("soc2m", {"pocket_queues": "coupled"})):
        scenario = Scenario(grid=(3, 3), q=300, turn_left=0.25, turn_right=0.1, stages="lead-lefts", pocket_cells=6,
                            controller=controller, duration_s=1800, seed=4, controller_params=params)
        assert Simulation(scenario).run().measures == Simulation(scenario, threads=2).run().measures, controller


def _line_truth(sim, queue=True):
    """Per stop line (the agents' rows, core.detection): the cells of its vehicles front first in
    link coordinates. A pocket line's row is its pocket's vehicles, then the left turns still on
    the lane; one standing beside the pocket's first cell is counted a cell behind it (with
    ``queue``; a coupled model reads it on the taper)."""
    net, P, L = sim.network.arrays, sim.network.pocket_cells, sim.network.link_cells
    n_appr = len(net.appr_int)
    pocket_of = {int(lane): a for a, lane in enumerate(net.appr_pocket)}
    lane_rows, pocket_rows = {r: [] for r in range(2 * n_appr)}, {r: [] for r in range(2 * n_appr)}
    v = sim.vehicles()
    for lane, pos, turn in zip(v["lane"].tolist(), v["pos"].tolist(), v["turn"].tolist()):
        if lane in pocket_of:
            if pos < P:
                pocket_rows[n_appr + pocket_of[lane]].append(L - P + pos)
            continue
        a = int(net.lane_appr[lane, pos])
        if a >= 0:
            lane_rows[n_appr + a if turn == LEFT else a].append(pos - int(net.appr_first[a]))
    rows = {}
    for r in range(2 * n_appr):
        cells = pocket_rows[r] + lane_rows[r]
        for k in range(1, len(cells) if queue else 0):
            cells[k] = min(cells[k], cells[k - 1] - 1)
        rows[r] = cells
    return rows


@pytest.mark.parametrize("pocket_queues", ["apart", "coupled"])
@pytest.mark.parametrize("detection", ["rvd", "vsn"])
def test_the_agents_read_a_pocket_as_its_left_turns_own_line(detection, pocket_queues):
    """SOTL's and the agents' view with pockets (core.detection): a row per stop line. Under VSN
    each row is the truth; under RVD each row's estimate holds exactly the vehicles of its line
    at every step (the entry detector's turn indication sends a left turn to its pocket's row,
    each stop-line detector removes its own row's front), and never places one beyond its line
    (the coupled estimate, core.interval_pair, too: a left turn on the lane never beyond the
    taper, the pocket's vehicles in distinct cells). A short pocket makes left-turn queues
    longer than the pocket (spill-back onto the lane)."""
    P = 3
    scenario = Scenario(grid=(2, 2), q=420, slow_fraction=0.3, turn_left=0.35, turn_right=0.1, pocket_cells=P,
                        stages="protected-lefts", controller="soc2m", detection=detection, duration_s=900, seed=5,
                        controller_params={"pocket_queues": pocket_queues})
    sim = Simulation(scenario)
    obs = sim.controller.state.obs
    n_appr = len(sim.network.arrays.appr_int)
    taper = obs.stop - P
    assert obs.n.shape[0] == 2 * n_appr and not obs.movements  # every line plain: no turn is read
    assert obs.taper == (taper if pocket_queues == "coupled" else 0)
    seen_left, longer_than_pocket, at_taper = 0, 0, 0
    for _ in range(scenario.duration_s):
        truth = _line_truth(sim, queue=pocket_queues == "apart")
        sim.step(1)
        for r, cells in truth.items():
            n = int(obs.n[r])
            assert n == len(cells), f"row {r}: the view holds {n} vehicles, its line {len(cells)}"
            assert (obs.xhi[r, :n] < obs.stop).all() and (obs.xlo[r, :n] <= obs.xhi[r, :n]).all()
            if detection == "vsn":
                assert obs.xlo[r, :n].tolist() == cells == obs.xhi[r, :n].tolist()
            if r >= n_appr:
                seen_left += n
                longer_than_pocket += n > P
                if pocket_queues == "coupled":
                    for x in (obs.xlo, obs.xhi):
                        row = x[r, :n].tolist()
                        kp = 0   # in the pocket: the front ones on its cells, one per cell
                        while kp < n and row[kp] >= taper and (kp == 0 or row[kp] < row[kp - 1]):
                            kp += 1
                        lane = row[kp:]
                        assert all(c <= taper for c in lane) and all(b < f for f, b in zip(lane, lane[1:])), row
                        if lane and lane[0] == taper:  # on the taper only while the pocket's first cell is taken
                            assert kp > 0 and row[kp - 1] == taper, row
                            at_taper += 1
    assert seen_left > 2000 and longer_than_pocket > 50
    if pocket_queues == "coupled":
        assert at_taper > 0  # left turns seen waiting on the taper beside a full pocket


def test_an_agent_sees_the_left_turns_waiting_in_a_pocket():
    """protected-lefts, NS green, four left turns standing in the north pocket and nothing else:
    SOC_2's prediction (VSN) finds switching to NS-left certainly cheaper than keeping NS or
    going to either WE stage, which leave them waiting."""
    P = 6
    sim = Simulation(Scenario(grid=(1, 1), q=0, controller="soc2", stages="protected-lefts", turn_left=0.2,
                              pocket_cells=P, detection="vsn", duration_s=60, record_decisions=True))
    pocket = int(sim.network.arrays.appr_pocket[0])
    for pos in range(P - 1, P - 5, -1):
        sim.place_vehicle(pocket, pos, vel=0)
    sim.step(1)
    rec = sim.decisions(0)
    cost = {n: (float(rec[f"cost_lo_{n}"][0, 0]), float(rec[f"cost_hi_{n}"][0, 0]))
            for n in sim.network.action_names}
    assert cost["NS-left"][1] < min(cost[n][0] for n in ("NS", "WE", "WE-left"))
    assert cost["NS"][0] > 0


def test_placing_a_vehicle_in_a_pocket_makes_a_left_turn_and_a_refused_one_is_not_counted():
    P = 4
    sim = Simulation(Scenario(grid=(1, 1), q=0, turn_left=0.2, pocket_cells=P, duration_s=60))
    net, tr = sim.network.arrays, sim.world.tr
    pocket = int(net.appr_pocket[0])
    generated = sim.world.met.generated.copy()
    with pytest.raises(ValueError, match="left turns only"):
        sim.place_vehicle(pocket, P - 1, turn="straight")
    assert (sim.world.met.generated == generated).all() and tr.lane_count[pocket] == 0
    sim.place_vehicle(pocket, P - 1, vel=0)
    v = sim.vehicles()
    assert v["turn"][v["lane"] == pocket].tolist() == [LEFT]
    for _ in range(120):  # nothing else on the grid: it leaves the pocket through the box on its left turn
        sim.step(1)
        if tr.lane_count[pocket] == 0:
            break
    v = sim.vehicles()
    assert tr.lane_count[pocket] == 0 and len(v["lane"]) == 1 and sim.world.met.generated.sum() == generated.sum() + 1
    assert net.lane_dir[v["lane"][0]] == TURNED[int(net.appr_dir[0])][LEFT]
