"""The rules of junctions without a signal whose right of way is the kind's, not data
(docs/model.md, "Right before left", "All-way stop"; core.network.junctions.rule_yields): who
comes from the right goes first, a cycle of four occupied arms never locks, and at an all-way
stop every vehicle stands at its line first and the first to stop goes first."""

from __future__ import annotations

from dataclasses import replace

import numpy as np
import pytest

from core.config import Scenario
from core.network import Network
from core.network.arrays import STRAIGHT
from core.network.description import Yield
from core.network.synthetic import network
from core.network.validate import DescriptionError, load
from core.simulation import Simulation

S, N, E, W = 0, 1, 2, 3          # travel directions (appr_dir): heading south, north, east, west
ARMS = ((0, -25), (25, 0), (0, 25), (-25, 0))


def cross(kind: str, drive: str = "right") -> Network:
    return Network.from_description(network(kind, {"X": (kind, (0, 0))}, [(p, "X", 25, 1, False) for p in ARMS],
                                            drive=drive))


def heading(net: Network, d: int) -> int:
    """The approach whose vehicles travel in direction ``d``."""
    return int(np.flatnonzero(net.arrays.appr_dir == d)[0])


def entries(net: Network, placed: list, steps: int = 20, gap_cells: int = 8) -> dict:
    """Place vehicles ``(name, approach, cells before the line, velocity, turn)`` (no braking
    noise, no arrivals) and return the second at which each entered the junction (None: never)."""
    a = net.arrays
    sim = Simulation(Scenario(q=0, p_fast=0.0, p_slow=0.0, turn_gap_cells=gap_cells, duration_s=steps + 5),
                     network=net)
    for _, appr, before, vel, turn in sorted(placed, key=lambda p: p[2]):
        sim.place_vehicle(int(a.appr_lane[appr]), int(a.appr_stop[appr]) - before, vel=vel, turn=turn)
    v0 = sim.vehicles()
    serial = {}
    for name, appr, before, _, _ in placed:
        pos = int(a.appr_stop[appr]) - before
        serial[name] = next(s for s, ln, p in zip(v0["serial"].tolist(), v0["lane"].tolist(), v0["pos"].tolist())
                            if ln == a.appr_lane[appr] and p == pos)
    entered = {}
    for t in range(1, steps + 1):
        sim.step(1)
        v = sim.vehicles()
        where = {s: (ln, p) for s, ln, p in zip(v["serial"].tolist(), v["lane"].tolist(), v["pos"].tolist())}
        for name, appr, _, _, _ in placed:
            s = serial[name]
            if name not in entered and (s not in where or where[s][0] != a.appr_lane[appr]
                                        or where[s][1] >= a.appr_stop[appr]):
                entered[name] = t
    return {name: entered.get(name) for name, *_ in placed}


def test_right_before_left_the_vehicle_from_the_right_goes_first():
    """Northbound and westbound vehicles both stand at their lines: the westbound one comes
    from the northbound one's right, so it goes first; with the eastbound one (from its left)
    instead, the northbound one goes first."""
    net = cross("right_before_left")
    got = entries(net, [("north", heading(net, N), 1, 0, "straight"), ("west", heading(net, W), 1, 0, "straight")])
    assert got["west"] is not None and got["north"] is not None and got["west"] < got["north"]
    got = entries(net, [("north", heading(net, N), 1, 0, "straight"), ("east", heading(net, E), 1, 0, "straight")])
    assert got["north"] is not None and got["east"] is not None and got["north"] < got["east"]


def test_right_before_left_a_turn_across_oncoming_traffic_gives_way():
    """Head-on approaches: neither is the other's right; the left turn gives way to the
    oncoming straight vehicle."""
    net = cross("right_before_left")
    got = entries(net, [("turner", heading(net, N), 1, 0, "left"), ("oncoming", heading(net, S), 1, 0, "straight")])
    assert got["oncoming"] is not None and got["turner"] is not None and got["oncoming"] < got["turner"]


def test_right_before_left_under_left_hand_traffic_gives_way_to_the_left():
    net = cross("right_before_left", drive="left")
    got = entries(net, [("north", heading(net, N), 1, 0, "straight"), ("east", heading(net, E), 1, 0, "straight")])
    assert got["east"] is not None and got["north"] is not None and got["east"] < got["north"]


def test_right_before_left_with_every_arm_taken_never_locks():
    """The cycle: four straight vehicles stand at the four lines, each with a vehicle on its
    right. The gap rule's fixed order lets the last lines in it go (the eastbound and the
    westbound one, columns 2 and 3, who are not foes), then the other two: all four cross."""
    net = cross("right_before_left")
    placed = [(str(d), heading(net, d), 1, 0, "straight") for d in (S, N, E, W)]
    got = entries(net, placed)
    assert all(t is not None for t in got.values()), got
    assert got[str(E)] == got[str(W)] < min(got[str(S)], got[str(N)])


def test_right_before_left_yields_cover_every_pair_of_foes_and_the_order_breaks_the_cycle():
    net = cross("right_before_left")
    a = net.arrays
    kind = int(a.int_kind[0])
    conflict, yld, rank = a.kind_conflict[kind], a.kind_yield[kind], a.kind_rank[kind]
    assert np.array_equal(conflict, yld | yld.T) and not (yld & yld.T).any()   # one gives way, between every two foes
    straight = [int(a.line_mv[heading(net, d), STRAIGHT]) for d in (S, N, E, W)]
    # the straights give way round a cycle (each to the one on its right) ...
    assert yld[straight[0], straight[2]] and yld[straight[2], straight[1]] and yld[straight[1], straight[3]] \
        and yld[straight[3], straight[0]]
    # ... which the order breaks at a fixed place: rights first, straights, then lefts
    assert sorted(rank[straight]) == [4, 5, 6, 7]
    assert not a.kind_stop[kind]


def test_an_all_way_stop_the_first_to_stop_goes_first_even_from_the_left():
    """The northbound vehicle stands at its line; the westbound one (from its right, who would
    go first at a right-before-left junction) arrives later: the northbound one goes first. Both
    stood at the line before they crossed."""
    net = cross("all_way_stop")
    assert net.arrays.kind_stop[net.arrays.int_kind[0]]
    got = entries(net, [("north", heading(net, N), 1, 0, "straight"), ("west", heading(net, W), 6, 2, "straight")])
    assert got["north"] is not None and got["west"] is not None and got["north"] < got["west"]
    # stopped together: right before left
    got = entries(net, [("north", heading(net, N), 1, 0, "straight"), ("west", heading(net, W), 1, 0, "straight")])
    assert got["west"] < got["north"]


def test_an_all_way_stop_stops_a_vehicle_that_comes_at_speed():
    """Alone at an all-way stop, a vehicle at full speed still stands at the line one second
    before it crosses; at a priority junction it would drive through."""
    net = cross("all_way_stop")
    got = entries(net, [("alone", heading(net, N), 4, 2, "straight")])
    # t = 1: 2 cells on; t = 2: the last cell, at v = 1; t = 3: stands there (v = 0); t = 4: crosses
    assert got["alone"] == 4
    free = entries(cross("right_before_left"), [("alone", heading(net, N), 4, 2, "straight")])
    assert free["alone"] < got["alone"]


@pytest.mark.parametrize("kind", ["right_before_left", "all_way_stop"])
def test_a_rule_junction_with_yields_is_refused_naming_the_field(kind):
    d = network(kind, {"X": (kind, (0, 0))}, [(p, "X", 25, 1, False) for p in ARMS])
    foes = next((x, y) for x in d.connections for y in d.connections
                if x.from_lane != y.from_lane and set(x.path) & set(y.path))
    j = replace(d.junctions[0], yields=(Yield(foes[0].id, foes[1].id),))
    with pytest.raises(DescriptionError) as err:
        load(replace(d, junctions=(j,)).to_dict())
    assert err.value.field == "network.junctions[0] 'X'.yields" and "by its rule" in err.value.message


def test_crossing_straights_keep_the_gap_rule_without_turns():
    """Without turning traffic the gap rule (which runs with the turning machinery) still runs
    where foes are shown green together, a junction without a signal: crossing straights give
    way there (the eastbound vehicle to the northbound one on its right); on the paper's grid,
    whose stages never show crossing straights together, it stays off."""
    from core.simulation import _turns_on

    net = cross("right_before_left")
    assert _turns_on(np.zeros((len(net.arrays.appr_int), 3)), net)
    assert not _turns_on(np.zeros((16 * 4, 3)), Network.grid(4, 4))
    got = entries(net, [("north", heading(net, N), 1, 0, "straight"), ("east", heading(net, E), 1, 0, "straight")])
    assert got["north"] < got["east"]
