"""Turning movements (docs/model.md, "Turning movements"): routes drawn per vehicle, the hand-
over through the box, movement conflicts and the gap rule; the physics invariants at every step
with turns, for every controller; the straight grid unchanged (its fingerprints:
tests/core/test_fingerprints.py)."""

import math

import numpy as np
import pytest

from core.config import KEY_NEUTRAL, ConfigError, Scenario
from core.controllers import registry
from core.network import BOX_PATH, LEFT, RIGHT, STRAIGHT, TURNED, Network, movement_paths
from core.run import scenario_key
from core.simulation import Simulation


# -- scenario fields ------------------------------------------------------------------------
def test_straight_routes_are_the_default_and_keep_the_stored_run_keys():
    base = Scenario()
    assert (base.turn_left, base.turn_right) == (0.0, 0.0)
    data = base.to_dict()
    before = {k: v for k, v in data.items() if k not in KEY_NEUTRAL}  # a run stored before turns existed
    assert scenario_key(data) == scenario_key(before)
    assert scenario_key(Scenario(turn_left=0.1).to_dict()) != scenario_key(data)
    assert scenario_key(Scenario(turn_gap_cells=4).to_dict()) != scenario_key(data)


@pytest.mark.parametrize("fields, name", [
    ({"turn_left": 0.7, "turn_right": 0.4}, "turn_right"),
    ({"turn_left": -0.1}, "turn_left"),
    ({"turn_right": 1.5}, "turn_right"),
    ({"turn_gap_cells": 1}, "turn_gap_cells"),          # below v_max = 2
    ({"turn_gap_cells": 41}, "turn_gap_cells"),
])
def test_bad_turn_fields_are_refused_by_name(fields, name):
    with pytest.raises(ConfigError) as err:
        Scenario(**fields)
    assert err.value.field == name


# -- geometry -------------------------------------------------------------------------------
def test_box_paths_and_conflicts():
    paths = movement_paths()
    net = Network.grid(3, 3).arrays
    assert net.int_kind.tolist() == [0] * 9      # one kind of junction: the paper's box
    conflict = net.kind_conflict[0]
    for d in range(4):
        assert paths[3 * d + STRAIGHT] == BOX_PATH[d]
        assert len(paths[3 * d + LEFT]) == 3 and len(paths[3 * d + RIGHT]) == 1
        opposite = {0: 1, 1: 0, 2: 3, 3: 2}[d]
        # a left turn crosses the opposing through stream; a right turn does not
        assert conflict[3 * d + LEFT, 3 * opposite + STRAIGHT]
        assert not conflict[3 * d + RIGHT, 3 * opposite + STRAIGHT]
        assert not conflict[3 * d + STRAIGHT, 3 * opposite + STRAIGHT]
        # movements of one approach never conflict (one lane: they are ordered)
        assert not conflict[3 * d:3 * d + 3, 3 * d:3 * d + 3].any()
    assert (conflict == conflict.T).all()
    # every two movements of different approaches that leave into the same link conflict
    for i in range(9):
        appr = net.int_appr[i]
        for a in appr:
            for b in appr:
                if a == b:
                    continue
                for s in range(3):
                    for u in range(3):
                        if net.mv_exit[a, s] == net.mv_exit[b, u]:
                            assert conflict[3 * (a % 4) + s, 3 * (b % 4) + u]
    # the merge cell is one global cell on both lanes, and the new lane is the turned direction's
    for a in range(len(net.appr_int)):
        for turn in (LEFT, RIGHT):
            lane, lane2 = net.appr_lane[a], net.mv_lane[a, turn]
            assert net.lane_cell[lane, net.mv_merge[a, turn]] == net.lane_cell[lane2, net.mv_join[a, turn]]
            assert net.lane_dir[lane2] == TURNED[a % 4][turn]
            assert net.lane_cell[lane, net.mv_merge[a, turn]] in net.int_box[net.appr_int[a]]


# -- routes ---------------------------------------------------------------------------------
def _passages(scenario, steps, network=None):
    """Step by step: every vehicle's lane changes (turns, by kind) and boxes passed."""
    sim = Simulation(scenario, network=network)
    net = sim.network.arrays
    last, passed, turns, first_planned, first_done = {}, {}, {LEFT: 0, RIGHT: 0}, {}, {}
    for _ in range(steps):
        v = sim.vehicles()
        for serial, lane, hops, turn in zip(v["serial"].tolist(), v["lane"].tolist(), v["boxes_passed"].tolist(),
                                            v["turn"].tolist()):
            if serial in last and last[serial] != lane:
                kind = TURNED[int(net.lane_dir[last[serial]])].index(int(net.lane_dir[lane]))
                turns[kind] += 1
                if serial not in first_done:
                    first_done[serial] = kind
            if hops == 0:
                first_planned.setdefault(serial, turn)
            elif hops >= 1 and serial not in first_done:
                first_done[serial] = STRAIGHT
            last[serial] = lane
            passed[serial] = hops
        sim.step(1)
    return sum(passed.values()), turns, first_planned, first_done


UNEVEN = {"we_links": (10, 25, 8, 30), "ns_links": (12, 20, 6)}   # a 2 × 3 grid of uneven blocks


@pytest.mark.parametrize("uneven", [False, True])
def test_routes_realise_their_shares_within_the_binomial_interval(uneven):
    left, right = 0.2, 0.1
    grid = (2, 3) if uneven else (3, 3)
    n, turns, planned, done = _passages(Scenario(grid=grid, q=450 if uneven else 300, turn_left=left,
                                                 turn_right=right, controller="fixed", duration_s=1800, seed=3), 1800,
                                        Network.grid(*grid, **UNEVEN) if uneven else None)
    assert n > 2000
    for kind, share in ((LEFT, left), (RIGHT, right)):
        # a turn counts when the vehicle is handed over, its passage when it leaves the box: at most
        # one turn per vehicle in the network at the end is not yet a passage
        sd = math.sqrt(n * share * (1 - share))
        assert abs(turns[kind] - n * share) < 4 * sd + 60, (kind, turns[kind], n * share)
    # the route is fixed when the vehicle is generated: its first box goes as drawn at entry
    both = [s for s in done if s in planned]
    assert len(both) > 500
    assert all(done[s] == planned[s] for s in both)


def test_the_same_seed_gives_every_controller_the_same_routes():
    def first_turns(controller):
        sim = Simulation(Scenario(grid=(2, 2), q=400, turn_left=0.3, turn_right=0.2, controller=controller,
                                  duration_s=300, seed=9))
        seen = {}
        for _ in range(300):
            v = sim.vehicles()
            for serial, hops, turn in zip(v["serial"].tolist(), v["boxes_passed"].tolist(), v["turn"].tolist()):
                seen.setdefault((serial, hops), turn)
            sim.step(1)
        return seen

    a, b = first_turns("fixed"), first_turns("soc2m")
    common = set(a) & set(b)
    assert len(common) > 300
    assert all(a[k] == b[k] for k in common)


# -- invariants every step ----------------------------------------------------------------
def check_cells_boxes_and_count(sim, v):
    """After a step (``v``: ``sim.vehicles()``): one vehicle per cell and the occupancy array
    agrees with the vehicles; no box holds two vehicles of conflicting movements; vehicles are
    conserved (generated = completed + in the network + in the entry queues)."""
    net, tr, met = sim.network.arrays, sim.world.tr, sim.world.met
    assert len(np.unique(v["cell"])) == len(v["cell"])
    assert (tr.occ >= 0).sum() == len(v["cell"])
    assert np.array_equal(tr.occ[v["cell"]], v["lane"])
    present = (net.int_box >= 0) & (tr.occ[net.int_box] >= 0)   # [box, cell] (-1: a padding column)
    mv = np.where(present, tr.occ_mv[net.int_box], 0)
    both = present[:, :, None] & present[:, None, :]          # every pair of occupied cells of a box
    kind = net.int_kind[:, None, None]
    clash = net.kind_conflict[kind, mv[:, :, None], mv[:, None, :]] & both
    if clash.any():
        i, j, k = np.argwhere(clash)[0]
        raise AssertionError(f"box {i}: movements {mv[i, j]} and {mv[i, k]} at once")
    assert met.generated.sum() == met.completed.sum() + len(v["cell"]) + tr.q_count.sum()


def _check_turn_run(scenario, steps, network=None):
    sim = Simulation(scenario, network=network)
    net = sim.network.arrays
    tr, sig = sim.world.tr, sim.world.sig
    crossings = handed = 0
    movements = [0, 0, 0]
    for _ in range(steps):
        v0 = sim.vehicles()
        before = {s: (lane, pos, turn) for s, lane, pos, turn in
                  zip(v0["serial"].tolist(), v0["lane"].tolist(), v0["pos"].tolist(), v0["turn"].tolist())}
        occupied_before = tr.occ.copy()
        standing = {(lane, pos) for lane, pos, vel in zip(v0["lane"].tolist(), v0["pos"].tolist(), v0["vel"].tolist())
                    if vel == 0}
        sim.step(1)
        v = sim.vehicles()
        check_cells_boxes_and_count(sim, v)
        # a vehicle leaves only past the end of an exit link, never from a lane that ends inside a junction
        for serial in set(before) - set(v["serial"].tolist()):
            lane0 = before[serial][0]
            assert net.cell_link[net.lane_cell[lane0, net.lane_len[lane0] - 1]] >= 0, "left inside a junction"

        # crossing a stop line needs a green shown during this step, and a free exit on the way
        green_during = (sig.setup_left == 0) & (sig.green_time >= 1)
        for serial, lane, pos in zip(v["serial"].tolist(), v["lane"].tolist(), v["pos"].tolist()):
            if serial not in before:
                continue
            lane0, pos0, turn0 = before[serial]
            handed += lane != lane0          # at its line, or later from the junction's cells
            a = net.lane_appr[lane0, pos0]
            if a < 0:
                continue
            if lane != lane0:
                assert lane == net.mv_lane[a, turn0], "handed over to another lane than its movement's"
            elif pos < net.appr_stop[a]:
                continue
            crossings += 1
            i = net.appr_int[a]
            assert green_during[i] and net.stage_mv[i, sig.action[i], net.line_mv[a, turn0]], "crossed on red"
            movements[turn0] += 1
            assert occupied_before[net.mv_exit[a, turn0]] < 0, "entered a blocked box"
            if net.kind_stop[net.int_kind[i]]:   # an all-way stop: it stood at the line the step before
                assert pos0 == net.appr_stop[a] - 1 and (lane0, pos0) in standing, "crossed an all-way stop unstopped"
    sim.movements_seen = movements
    return sim, crossings, handed


def _every_controller():
    for name in registry.names():
        for detection in (("rvd", "vsn") if registry.get(name).uses_detection else ("rvd",)):
            yield name, detection


@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_invariants_with_turns_every_step_every_controller(controller, detection):
    scenario = Scenario(grid=(2, 2), q=540, slow_fraction=0.3, turn_left=0.2, turn_right=0.1, controller=controller,
                        detection=detection, duration_s=600, seed=5)
    sim, crossings, handed = _check_turn_run(scenario, 600)
    assert crossings > 150 and handed > 40   # the checks really saw traffic cross and turn
    assert sim.world.sig.switches.sum() > 0


@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_invariants_with_turns_every_step_on_uneven_blocks(controller, detection):
    """Turning traffic on a grid of uneven blocks (a compiled description, links of 6 to 30 cells)."""
    scenario = Scenario(grid=(2, 3), q=450, slow_fraction=0.3, turn_left=0.2, turn_right=0.1, controller=controller,
                        detection=detection, duration_s=600, seed=5)
    sim, crossings, handed = _check_turn_run(scenario, 600, Network.grid(2, 3, **UNEVEN))
    assert crossings > 150 and handed > 40
    assert sim.world.sig.switches.sum() > 0


UNSIGNALISED = ("t_junction", "priority_beside_right_before_left", "all_way_stop")


@pytest.mark.parametrize("fixture", ["mixed_lengths", "one_way_pair", "joined_signal", "left_hand", "skewed_cross",
                                     "t_beside_cross", "corridor_with_nodes", *UNSIGNALISED])
@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_invariants_with_turns_every_step_on_synthetic_networks(controller, detection, fixture):
    """Synthetic networks that are not grids (core.network.synthetic): ``mixed_lengths``, three
    four-arm signals in a corridor, links of 12 to 40 cells, cells listed round each junction
    (the scenario's turn shares); ``one_way_pair``, two one-way streets crossing a two-way one,
    three approaches per signal, some without a left or a right turn (the network's own shares);
    ``t_junction``, a priority T (no signal: the minor road gives way by the gap rule; its stem's
    lane ends inside the junction, every vehicle turns there, and the lane away from the stem
    starts inside it); ``joined_signal``, one signal over two junctions 3 cells apart (one
    intersection of eight approaches); ``left_hand``, a signalled cross under left-hand traffic
    (the near-side turn is the left one); ``priority_beside_right_before_left``, a priority
    cross 15 cells from a right-before-left one; ``all_way_stop``, where every vehicle stood at
    its line before it crossed; ``skewed_cross``, a signalled cross of diagonal roads whose
    straight lanes change compass heading through it; ``t_beside_cross``, a three-stage T beside
    a two-stage cross (junction rows of different widths, actions numbered);
    ``corridor_with_nodes``, a cross whose east road runs through two folded nodes. (``split_approach``,
    whose turn lanes are left-turn pockets: tests/core/test_pockets.py.)"""
    from core.network import synthetic

    own = fixture in ("one_way_pair", "t_junction", "t_beside_cross")
    scenario = Scenario(q=450, slow_fraction=0.3, turn_left=0.0 if own else 0.2, turn_right=0.0 if own else 0.1,
                        controller=controller, detection=detection, duration_s=600, seed=5,
                        # the joined junctions' inner link (3 cells) has no room for "room"'s look ahead
                        **({"keep_clear": "cell"} if fixture == "joined_signal" else {}),
                        # the T's three stages: the scenario's stage set has as many
                        **({"stages": "lead-lefts"} if fixture == "t_beside_cross" else {}))
    net = Network.from_description(synthetic.FIXTURES[fixture]())
    sim, crossings, handed = _check_turn_run(scenario, 600, net)
    # the checks saw traffic cross and turn (SOTL serves the fewest; one junction sees ~300 vehicles in 600 s)
    assert crossings > 100 and handed > 15
    if fixture in UNSIGNALISED:   # one stage, shown for good: no controller has anything to switch
        assert sim.world.sig.switches.sum() == 0 and sim.world.dec.n_decisions.sum() == 0
    else:
        assert sim.world.sig.switches.sum() > 0


def test_a_networks_own_turn_shares_are_realised_per_approach_within_the_binomial_interval():
    """On a network whose approaches differ (the one-way pair: 1/3 each on the one-way streets'
    approaches, 1/2 and 1/2 where a turn is missing), each approach's vehicles take each of its
    movements as often as its share says, and never a movement it lacks."""
    from core.network import synthetic

    net = Network.from_description(synthetic.FIXTURES["one_way_pair"]())
    shares = net.own_turn_shares()
    assert shares is not None and (shares == 0).any()
    sim = Simulation(Scenario(q=600, controller="fixed", duration_s=3600, seed=11), network=net)
    a = sim.network.arrays
    counts = np.zeros_like(shares)
    seen = {}
    for _ in range(3600):
        v = sim.vehicles()
        for serial, lane, pos, turn in zip(v["serial"].tolist(), v["lane"].tolist(), v["pos"].tolist(),
                                           v["turn"].tolist()):
            appr = a.lane_appr[lane, pos]
            if appr >= 0 and (serial, appr) not in seen:
                seen[(serial, appr)] = turn
                counts[appr, turn] += 1
        sim.step(1)
    n = counts.sum(1, keepdims=True)
    assert n.min() > 60     # the busiest approaches saw hundreds; the shares' test is per approach
    assert not counts[shares == 0].any(), "a vehicle drew a movement its approach lacks"
    sd = np.sqrt(n * shares * (1 - shares))
    assert (np.abs(counts - n * shares) <= 4 * sd + 1e-9).all(), (counts, n * shares)


@pytest.mark.parametrize("stages", ["protected-lefts", "lead-lefts"])
@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_invariants_with_turns_every_step_every_stage_set(controller, detection, stages):
    # q = 180: four single-lane stages saturate at much less than two-phase's demand (docs/model.md)
    scenario = Scenario(grid=(2, 2), q=180, slow_fraction=0.3, turn_left=0.2, turn_right=0.1, controller=controller,
                        detection=detection, stages=stages, duration_s=900, seed=5)
    sim, crossings, handed = _check_turn_run(scenario, 900)
    assert crossings > 100 and handed > 10
    assert all(n > 10 for n in sim.movements_seen)   # straight, left and right movements all crossed
    assert (sim.world.sig.switches > 0).all()
    if controller == "fixed":
        assert (sim.world.sig.red_time < 900).all()   # every stage of every intersection showed green


def test_stage_sets_are_movement_sets():
    from core.config import STAGES
    from core.network import STAGE_SETS

    assert tuple(STAGE_SETS) == STAGES
    two = Network.grid(2, 2).arrays
    # two-phase: the stage of an approach's axis shows all its movements, the other none
    for a in range(16):
        i, d = divmod(a, 4)
        for act in range(2):
            assert (two.stage_mv[i, act, 3 * d:3 * d + 3] == (two.appr_axis[a] == act)).all()
    prot = Network.grid(2, 2, stages="protected-lefts")
    assert prot.action_names == ("NS", "NS-left", "WE", "WE-left") and prot.max_actions == 4
    lead = Network.grid(2, 2, stages="lead-lefts")
    assert lead.action_names == ("NS-left", "NS", "WE") and lead.max_actions == 3
    # a protected left stage shows no two movements that cross each other's path... except the
    # opposing lefts, which meet in the 2 × 2 box and so still yield by the gap rule
    p = prot.arrays
    for act in range(4):
        green = np.flatnonzero(p.stage_mv[0, act])
        clashes = {(int(x), int(y)) for x in green for y in green if p.kind_conflict[0, x, y]}
        if act in (0, 2):
            assert not clashes
        else:
            assert all(x % 3 == LEFT and y % 3 == LEFT for x, y in clashes)


def test_every_controller_controls_every_stage_set_and_fixed_checks_its_cycle():
    from core.network import STAGE_SETS

    for name in registry.names():
        assert registry.get(name).stage_sets == tuple(STAGE_SETS)
        Scenario(controller=name, stages="lead-lefts")
    with pytest.raises(ConfigError) as err:
        Scenario(controller="fixed", stages="protected-lefts", controller_params={"cycle_s": 30})
    assert err.value.field == "controller_params.cycle_s"   # 4 stages × (τ + min green) = 40 s


@pytest.mark.slow
@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_no_gridlock_with_turns(controller, detection):
    """Turns make cycles of links possible (a grid of straight routes has none), so spillback
    can lock a block once the grid is oversaturated (at q = 360 every controller locks it
    within 3 h: docs/model.md, "Turning movements"); the stop-line rules (don't block the
    box, the gap rule yielding only to a vehicle that may go) must not lock it by themselves.
    At q = 180 (undersaturated with two-phase permissive turns) the grid flows for 3 h."""
    sim = Simulation(Scenario(q=180, turn_left=0.2, turn_right=0.1, controller=controller, detection=detection,
                              duration_s=10800, seed=2))
    sim.step(10200)
    done = int(sim.world.met.completed.sum())
    result = sim.run().to_dict()
    assert result["gridlock_s"] is None
    assert result["vehicles_completed"] > 0.9 * result["vehicles_generated"]
    assert result["vehicles_completed"] - done > 0.8 * 600 * 16 * 180 / 3600   # flowing in the last 10 minutes


# -- the gap rule, worked ---------------------------------------------------------------------
def _yield_example(gap_cells, oncoming_at, network=None):
    """One intersection, NS green: a left turner from the north at its stop line, an oncoming
    straight vehicle from the south ``oncoming_at`` cells before its line. Returns the seconds
    at which each first stood in the box."""
    sim = Simulation(Scenario(grid=(1, 1), q=0, turn_left=0.0, turn_gap_cells=gap_cells, controller="fixed",
                              controller_params={"cycle_s": 600}, duration_s=60), network=network)
    net = sim.network.arrays
    south_in, north_in = 0, 1                      # southbound lane (from the north), northbound lane
    a_s, a_n = net.int_appr[0, 0], net.int_appr[0, 1]
    sim.place_vehicle(south_in, int(net.appr_stop[a_s]) - 1, vel=0, turn="left")
    sim.place_vehicle(north_in, int(net.appr_stop[a_n]) - oncoming_at, vel=2)
    turner_id, oncoming_id = sim.vehicles()["serial"].tolist()   # lanes 0 then 1
    box = set(net.int_box[0].tolist())
    entered = {}
    for t in range(40):
        sim.step(1)
        v = sim.vehicles()
        for serial, cell in zip(v["serial"].tolist(), v["cell"].tolist()):
            if cell in box:
                entered.setdefault(serial, t)
    return entered.get(turner_id), entered.get(oncoming_id)


def test_placed_vehicles_keep_the_turn_asked_for():
    sim = Simulation(Scenario(grid=(1, 1), q=0, turn_left=0.5, turn_right=0.5, duration_s=60))
    stop = int(sim.network.arrays.appr_stop[0])
    for k, turn in enumerate(("right", "left", "straight")):
        sim.place_vehicle(0, stop - 1 - 3 * k, turn=turn)
    assert sim.vehicles()["turn"].tolist() == [RIGHT, LEFT, STRAIGHT]
    with pytest.raises(ValueError, match="turn"):
        sim.place_vehicle(1, 0, turn="u-turn")


def test_a_left_turn_yields_to_an_oncoming_vehicle_within_the_gap():
    turner, oncoming = _yield_example(gap_cells=8, oncoming_at=6)
    assert oncoming is not None and turner is not None
    assert oncoming < turner            # the oncoming vehicle goes first, then the turner


def test_a_left_turn_with_the_right_of_way_goes_ahead_of_the_oncoming_vehicle():
    """The junction's own rank in the gap rule (core.network.compiler: each junction's yields
    compile to its kind_rank): with every yield of the box turned round, the oncoming straight
    vehicle within the gap gives way to the left turner."""
    from dataclasses import replace

    from core.network.builders import grid

    d = grid(1, 1, 40)
    j = d.junctions[0]
    d = replace(d, junctions=(replace(j, yields=tuple(replace(y, connection=y.to, to=y.connection)
                                                      for y in j.yields)),))
    turner, oncoming = _yield_example(gap_cells=8, oncoming_at=6, network=replace(Network.from_description(d),
                                                                                  rows=1, cols=1))
    assert turner is not None and oncoming is not None and turner < oncoming


def test_a_left_turn_goes_ahead_of_an_oncoming_vehicle_beyond_the_gap():
    turner, oncoming = _yield_example(gap_cells=2, oncoming_at=12)
    assert turner is not None and oncoming is not None
    assert turner < oncoming


def _t_junction_example(gap_cells: int, major_at: int):
    """On the priority T (core.network.synthetic.t_junction), a minor vehicle turning left out of
    the stem stands at its stop line and a major vehicle on the lane its turn crosses first comes
    ``major_at`` cells before its own line at full speed: the seconds at which each enters the
    junction (or None)."""
    from core.network import synthetic

    net = Network.from_description(synthetic.FIXTURES["t_junction"]())
    a = net.arrays
    shares = net.own_turn_shares()
    stem = int(np.flatnonzero(shares[:, 0] == 0)[0])          # the approach without a straight way on
    mu = int(a.line_mv[stem, LEFT])
    kind = int(a.int_kind[0])
    major = next(int(b) for b in range(len(a.appr_int)) if b != stem
                 and a.kind_conflict[kind, mu, a.line_mv[b, 0]] and a.kind_rank[kind, a.line_mv[b, 0]]
                 < a.kind_rank[kind, mu])                       # a straight foe the left turn gives way to
    sim = Simulation(Scenario(q=0, p_fast=0.0, p_slow=0.0, turn_gap_cells=gap_cells, duration_s=60), network=net)
    lane_m, lane_s = int(a.appr_lane[stem]), int(a.appr_lane[major])
    sim.place_vehicle(lane_m, int(a.appr_stop[stem]) - 1, vel=0, turn="left")
    sim.place_vehicle(lane_s, int(a.appr_stop[major]) - major_at, vel=5, turn="straight")
    v0 = sim.vehicles()
    serial_of = dict(zip(v0["lane"].tolist(), v0["serial"].tolist()))
    entered = {}
    for t in range(40):
        sim.step(1)
        v = sim.vehicles()
        where = {s: (ln, p) for s, ln, p in zip(v["serial"].tolist(), v["lane"].tolist(), v["pos"].tolist())}
        for who, appr, lane in (("minor", stem, lane_m), ("major", major, lane_s)):
            s0 = serial_of[lane]
            if who not in entered and (s0 not in where or where[s0][0] != lane or where[s0][1] >= a.appr_stop[appr]):
                entered[who] = t
    return entered.get("minor"), entered.get("major")


def test_on_a_priority_t_the_minor_road_gives_way_within_the_gap_and_goes_beyond_it():
    """A priority junction has no signal: its one stage shows every connection and its yields are
    the right of way (docs/model.md, "Junctions without a signal"). The stem's left turn waits
    for a major vehicle within the gap, and goes first when the major one is beyond it."""
    minor, major = _t_junction_example(gap_cells=8, major_at=6)
    assert minor is not None and major is not None and major < minor
    minor, major = _t_junction_example(gap_cells=2, major_at=20)
    assert minor is not None and major is not None and minor < major
