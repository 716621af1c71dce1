"""The compiler (core/network/compiler.py, issue 29): the paper's grid is an exact special case
of a compiled description, and a description beyond today's kernels is refused with the element
and the limit named.

``tests/data/grid_arrays.json`` holds a digest of every array the kernels read, of the cells'
drawing positions and of the network's sizes, as the grid's own builder made them before the grid
was built through a description (commit f038152, ``Network.grid`` of ``core/network/__init__.py``),
for grids 1 × 1, 2 × 3 and 4 × 4, every stage set, pockets 0 and 8 cells, and a 2 × 3 grid of
12-cell links with 4-cell pockets. The compiled grid must match it field for field; a field added
since is listed with the digest of the old field it equals on the grid (``appr_origin``: the
agents' view starts at ``appr_first`` where every link is as long; ``line_mv``, ``lane_mv``,
``mv_turn``: the movement numbering the kernels computed as 3 d + τ before they read it as tables),
or checked against the constant the kernels had (``appr_box``: the box's two cells per lane).
"""

from __future__ import annotations

import copy
import hashlib
import json
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

from core.config import ConfigError, Scenario
from core.network import NetArrays, Network
from core.network import synthetic
from core.network.builders import grid
from core.network.compiler import UnsupportedNetwork, compile_description
from core.network.junctions import RULE_KINDS
from core.network.validate import DescriptionError, load
from core.simulation import Simulation

REFERENCE = json.loads((Path(__file__).resolve().parents[1] / "data" / "grid_arrays.json").read_text())


# fields of before that are junction-local now: the grid's one table is each junction's (kind 0)
JUNCTION_LOCAL = {"mv_conflict": "kind_conflict", "mv_rank": "kind_rank"}


def _digest(a) -> str:
    a = np.ascontiguousarray(a)
    return hashlib.sha256(f"{a.dtype.str}{a.shape}".encode() + a.tobytes()).hexdigest()[:20]


def _case(key: str) -> tuple:
    size, link, stages, pockets = key.split()
    rows, cols = (int(v) for v in size.split("x"))
    return rows, cols, int(link), stages, int(pockets)


@pytest.mark.parametrize("key", sorted(REFERENCE))
def test_the_compiled_grid_is_the_grid_the_old_builder_made_array_for_array(key):
    rows, cols, link, stages, pockets = _case(key)
    ref = REFERENCE[key]
    now = set(NetArrays._fields)
    assert set(ref) - set(JUNCTION_LOCAL) == (now - {"int_kind", "kind_conflict", "kind_rank", "kind_yield",
                                                      "kind_stop", "appr_box"}) | {"cell_xy", "meta"}
    for shares in ((0.0, 0.0), (0.2, 0.1)):
        net = Network.from_description(grid(rows, cols, link, stages, pockets, turn_left=shares[0],
                                            turn_right=shares[1]))
        differ = [f for f in now & set(ref) if _digest(getattr(net.arrays, f)) != ref[f]]
        assert not differ, differ
        # the one global table of before is every junction's own now: one kind, the grid's
        a = net.arrays
        assert a.int_kind.tolist() == [0] * (rows * cols) and len(a.kind_conflict) == len(a.kind_rank) == 1
        assert a.appr_box.tolist() == [2] * (4 * rows * cols)   # the box's side: the constant the kernels had
        for old, new in JUNCTION_LOCAL.items():
            assert _digest(getattr(a, new)[0]) == ref[old], old
        # who gives way to whom: every foe of higher rank (the one rule the gap rule had), no stop signs
        rank = a.kind_rank[0]
        assert np.array_equal(a.kind_yield[0], a.kind_conflict[0] & (rank[None, :] < rank[:, None]))
        assert a.kind_stop.tolist() == [False]
        assert _digest(net.cell_xy) == ref["cell_xy"]
        net = replace(net, rows=rows, cols=cols)
        assert [net.rows, net.cols, net.link_cells, list(net.action_names), net.stages, net.n_entries,
                net.pocket_cells] == ref["meta"]
        assert (net.plan["turn_left"], net.plan["turn_right"]) == shares


def test_network_grid_and_for_scenario_carry_the_scenarios_plan():
    sc = Scenario(grid=(2, 3), q=420, turn_left=0.1, turn_right=0.15, setup_time_s=4, min_green_s=7,
                  stages="protected-lefts", controller="maxpressure")
    net = Network.for_scenario(sc)
    plan = net.plan
    assert (plan["q"], plan["turn_left"], plan["turn_right"], plan["setup_time_s"], plan["min_green_s"]) == \
        (420.0, 0.1, 0.15, 4, 7)
    assert net.stages == "protected-lefts" and (net.rows, net.cols) == (2, 3)
    # fixed time's equal split (60 s over four stages), no offsets by default
    assert plan["programs"][0] == {"order": ["NS", "NS-left", "WE", "WE-left"], "green_s": [15, 15, 15, 15],
                                   "offset_s": 0}


def test_custom_stages_compile_as_custom():
    d = grid(1, 1, 10)
    signal = d.signals[0]
    stages = (replace(signal.stages[0], name="north-south"), replace(signal.stages[1], name="west-east"))
    transitions = tuple(replace(t, source={"NS": "north-south", "WE": "west-east"}[t.source],
                                target={"NS": "north-south", "WE": "west-east"}[t.target]) for t in signal.transitions)
    d = replace(d, signals=(replace(signal, stages=stages, transitions=transitions, program=None),))
    net = Network.from_description(d)
    assert net.action_names == ("north-south", "west-east") and net.stages == "custom"
    assert np.array_equal(net.arrays.stage_mv, Network.grid(1, 1, 10).arrays.stage_mv)


def _edit(d, path: list, value):
    data = copy.deepcopy(d.to_dict())
    node = data
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return load(data)


REFUSALS = {
    "pocket at a right-before-left junction": (["junctions", 1, "kind"], "right_before_left", None, None),
    "uneven timing": (["signals", 0, "transitions", 0, "time_s"], 3, "network.signals", "transition times"),
    "left-hand with pockets": (["drive"], "left", "network.drive", "left-turn pockets under right-hand traffic only"),
    # what the kernels would not do is refused, never silently ignored
    "a speed limit": (["edges", 0, "speed"], 1, "network.edges[0] 'S0-0'.speed", "speed limits per edge"),
    "a maximum green": (["signals", 0, "stages", 0, "max_green_s"], 60,
                        "network.signals[0] 'S0'.stages[0].max_green_s", "maximum greens"),
    "a sink before the end": (["sinks", 0, "position"], 3, "network.sinks[0].position", "a sink before the end"),
}


@pytest.mark.parametrize("case", sorted(REFUSALS))
def test_a_description_beyond_the_kernels_is_refused_naming_the_element_and_the_limit(case):
    path, value, where, limit = REFUSALS[case]
    d = grid(2, 2, 10, pocket_cells=4 if "pocket" in case else 0)
    if case == "pocket at a right-before-left junction":   # valid only without the signal that controlled it
        bad = _unsignalised(d, 1, "right_before_left")
        where, limit = "network.junctions[1] 'J1'", "a left-turn pocket at a right_before_left junction"
    else:
        bad = _edit(d, path, value)
    with pytest.raises(UnsupportedNetwork) as err:
        Network.from_description(bad)
    assert err.value.field == where and limit in err.value.message, str(err.value)


def test_sources_of_their_own_rates_share_the_scenarios_demand_in_proportion():
    """The description's rates are the pattern, the scenario's q the level (mean per entry): a
    source at a fifth of the others' rate gets a fifth of their arrivals, and the mean stays q."""
    d = grid(2, 2, 10)
    n = len(d.sources)
    data = copy.deepcopy(d.to_dict())
    for k, s in enumerate(data["sources"]):
        s["rate_veh_h"] = 100.0 if k == 2 else 500.0
    net = Network.from_description(load(data))
    w = net.entry_weights()
    assert w is not None and np.isclose(w.mean(), 1.0) and np.isclose(w[2] * 5, w[0])
    assert Network.from_description(d).entry_weights() is None            # one rate: the grid's demand as before
    sim = Simulation(Scenario(grid=(2, 2), link_cells=10, q=600, controller="fixed", duration_s=3600, seed=4),
                     network=net)
    assert np.allclose(sim.world.env.demand_prob * 3600, 600 * w)
    sim.run()
    a = net.arrays
    tr = sim.world.tr                             # arrivals: in through the entry link, or still queued there
    entered = np.array([tr.link_in[np.flatnonzero(a.link_entry == e)[0]] + tr.q_count[e] for e in range(n)])
    others = np.delete(entered, 2)
    mean_other = 600 * w[0]                       # veh in the hour at each other entry
    assert abs(others.mean() - mean_other) < 4 * np.sqrt(mean_other / len(others))
    assert abs(entered[2] - 600 * w[2]) < 4 * np.sqrt(600 * w[2])
    with pytest.raises(ConfigError) as err:       # the busiest source past one arrival a second
        Simulation(Scenario(grid=(2, 2), link_cells=10, q=3400, duration_s=60), network=net)
    assert err.value.field == "q"


def test_nodes_that_only_join_roads_are_folded_into_one_road():
    """The corridor's east road passes a priority node and a right-before-left one at a bend,
    each with one road in and one out per direction: both fold away, the road runs from the
    cross to the border through their cells (20 + 1 + 15 + 1 + 25 cells out, the same back), and
    the agents see the whole way back to the border. A node with a choice (a T) stays."""
    from core.network.fold import fold

    d = synthetic.FIXTURES["corridor_with_nodes"]()
    folded, ids = fold(d)
    assert ids == ("N1", "N2") and [j.id for j in folded.junctions] == ["X"]
    assert sorted(e.cells for e in folded.edges) == [25] * 6 + [62, 62]
    long = [e for e in folded.edges if e.cells > 25]
    assert sorted(e.cells for e in long) == [62, 62] and {(e.source, e.target) for e in long} == {("X", None),
                                                                                                  (None, "X")}
    net = Network.from_description(d)
    assert net.plan["folded"] == ["N1", "N2"] and net.n_intersections == 1 and net.link_cells == 62
    assert sorted(net.arrays.lane_len.tolist()) == [52, 52, 89, 89]
    assert fold(synthetic.FIXTURES["t_junction"]())[1] == ()                # a T's stem has a choice
    assert fold(grid(2, 2, 10))[1] == ()                                    # signals never fold


def _unsignalised(d, k: int, kind: str):
    """``d`` with junction ``k`` of ``kind`` and no signal."""
    data = copy.deepcopy(d.to_dict())
    data["junctions"][k]["kind"] = kind
    if kind in RULE_KINDS:                        # its rule gives the yields
        data["junctions"][k]["yields"] = []
    data["signals"] = [s for s in data["signals"] if s["junctions"] != [data["junctions"][k]["id"]]]
    return load(data)


@pytest.mark.parametrize("kind", ["priority", "unregulated"])
def test_a_junction_without_a_signal_has_one_stage_showing_every_movement(kind):
    """A priority (or unregulated) junction beside signals: one action that shows each of its
    movements and that no controller switches (it never decides); its yields rank its foes."""
    d = _unsignalised(grid(1, 2, 10), 1, kind)
    net = Network.from_description(d)
    a = net.arrays
    assert a.int_n_actions.tolist() == [2, 1] and net.stages == "custom"
    assert a.stage_mv[1, 0, :12].all() and not a.stage_mv[1, 1:].any()
    assert np.array_equal(a.stage_mv[0], Network.grid(1, 2, 10).arrays.stage_mv[0])
    sim = Simulation(Scenario(grid=(1, 2), link_cells=10, q=600, duration_s=600, controller="soc2m"), network=net)
    sim.step(600)
    assert sim.world.dec.n_decisions[1] == 0 and sim.world.sig.switches[1] == 0 and sim.world.sig.action[1] == 0
    assert sim.world.dec.n_decisions[0] > 0 and sim.world.met.completed.sum() > 100


def _swapped(d, k: int):
    """``d`` with every yield at junction ``k`` turned round (its minor movements major)."""
    j = d.junctions[k]
    swapped = replace(j, yields=tuple(replace(y, connection=y.to, to=y.connection) for y in j.yields))
    return replace(d, junctions=d.junctions[:k] + (swapped,) + d.junctions[k + 1:])


def test_each_junction_has_its_own_right_of_way_and_foes_need_a_rule():
    d = grid(1, 2, 10)
    net = Network.from_description(_swapped(d, 1))
    a, grid_net = net.arrays, Network.from_description(d).arrays
    assert a.int_kind.tolist() == [0, 1] and len(a.kind_rank) == 2
    assert np.array_equal(a.kind_conflict[1], a.kind_conflict[0])            # the same foes
    assert np.array_equal(a.kind_rank[0], grid_net.kind_rank[0])
    c = a.kind_conflict[1]
    foes = [(mu, nu) for mu in range(12) for nu in range(12) if c[mu, nu]]
    assert all((a.kind_rank[1][mu] < a.kind_rank[1][nu]) == (a.kind_rank[0][mu] > a.kind_rank[0][nu])
               for mu, nu in foes)                                             # every foe pair the other way round
    j = d.junctions[0]
    without = replace(j, yields=j.yields[1:])
    with pytest.raises(UnsupportedNetwork, match=r"junctions\[0\] 'J0'.yields: foes .* neither gives way"):
        Network.from_description(replace(d, junctions=(without, d.junctions[1])))


def test_a_turn_whose_path_misses_its_lanes_is_refused_at_its_connection():
    """Junction cells and paths may be of any shape, but a turning vehicle is handed over from its
    lane to the new one at a cell on both: a path that leaves them is refused, naming it."""
    d = grid(1, 2, 10)
    k, c = next((k, c) for k, c in enumerate(d.connections) if c.direction == "right")
    other = next(x.id for x in d.junctions[0].cells if x.id not in c.path)
    bent = d.connections[:k] + (replace(c, path=(other,)),) + d.connections[k + 1:]
    with pytest.raises(UnsupportedNetwork, match=rf"connections\[{k}\] '{c.id}'.path: shares no cell"):
        Network.from_description(replace(d, connections=bent))


def test_a_description_that_breaks_a_rule_is_refused_as_a_bad_description_first():
    d = grid(1, 1, 10)
    c = d.connections[0]
    bad = replace(d, connections=(replace(c, to_lane="nowhere_0"),) + d.connections[1:])
    with pytest.raises(DescriptionError) as err:
        compile_description(bad)
    assert not isinstance(err.value, UnsupportedNetwork) and "to_lane: no lane 'nowhere_0'" in str(err.value)


# four-arm signals in a corridor (cells in ring order, links of 12 to 40 cells); three-approach signals of
# one-way streets crossing a two-way one (approaches without a left or a right turn); a priority T (a lane that
# ends inside the junction, one that starts in it); one signal over two joined junctions (one intersection of
# eight approaches); a signalled cross under left-hand traffic; a priority cross beside a right-before-left one;
# an all-way stop; a cross of two diagonal roads whose straight lanes change compass heading; a three-stage T
# beside a two-stage cross; a cross whose approaches open a turn lane (a left-turn pocket) 10 cells before it; a
# cross whose east road passes two nodes that only join edges (folded away)
RUN_TODAY = {"mixed_lengths", "one_way_pair", "t_junction", "joined_signal", "left_hand",
             "priority_beside_right_before_left", "all_way_stop", "skewed_cross", "t_beside_cross", "split_approach",
             "corridor_with_nodes"}


@pytest.mark.parametrize("name", sorted(synthetic.FIXTURES))
def test_every_synthetic_network_compiles_or_is_refused_for_a_named_limit(name):
    """The fixtures are what the general kernels of issue 29 will run; today the corridor of
    four-arm signals runs (its junctions' cells listed round the ring, not in the box's order:
    the compiler places them by their straight paths) and every other is refused, naming the
    element (never a crash, never a wrong network)."""
    d = synthetic.FIXTURES[name]()
    if name in RUN_TODAY:
        net = Network.from_description(d)
        kept = [j for j in d.junctions if j.id not in net.plan["folded"]]
        assert net.n_intersections == len(d.signals) + sum(j.kind != "signal" for j in kept)
        assert net.stages == "custom"
        assert sorted(sum(net.plan["intersections"], [])) == sorted(j.id for j in kept)
        # every junction cell drawn where the description puts it
        at = sorted(tuple(np.float32(v) for v in c.position) for j in kept for c in j.cells)
        box = net.arrays.int_box.ravel()
        assert sorted(tuple(p) for p in net.cell_xy[box[box >= 0]]) == at
        return
    with pytest.raises(UnsupportedNetwork) as err:
        Network.from_description(d)
    assert err.value.field.startswith("network.") and err.value.message


def test_a_grid_of_uneven_blocks_compiles_with_every_approach_viewed_over_the_longest_link():
    we, ns = (10, 25, 8, 30), (12, 20, 6)
    net = Network.grid(2, 3, we_links=we, ns_links=ns, pocket_cells=4)
    a = net.arrays
    assert (net.rows, net.cols, net.link_cells, net.pocket_cells) == (2, 3, 30, 4)
    # every link as long as its edge: southbound links are ns, eastbound we, the others reversed
    cells = np.bincount(a.cell_link[a.cell_link >= 0])
    south = [int(cells[link]) for link in np.flatnonzero(a.link_lane == 0)]
    east = [int(cells[link]) for link in np.flatnonzero(a.link_lane == 2 * 3)]
    assert south == list(ns) and east == list(we)
    # an approach's incoming link runs from appr_first to its stop line; the agents' view from appr_origin
    own = np.array([cells[link] for link in a.appr_link_in])
    assert np.array_equal(a.appr_stop - a.appr_first, own)
    assert np.array_equal(a.appr_stop - a.appr_origin, np.full(len(own), 30))
    assert sorted(set(own.tolist())) == [6, 8, 10, 12, 20, 25, 30]
    # drawn without overlaps, the boxes where the streets cross
    assert len({tuple(p) for p in net.cell_xy.tolist()}) == net.n_cells
    x0 = [sum(we[:c + 1]) + 2 * c for c in range(3)]
    assert net.cell_xy[a.int_box[2, 0]].tolist() == [x0[2], ns[0]]
    with pytest.raises(ValueError, match="we_links: 4 link lengths"):
        Network.grid(2, 3, we_links=(10, 10, 10))
    with pytest.raises(ValueError, match="pocket_cells: must be between 0 and the shortest link − 1 = 5"):
        Network.grid(2, 3, we_links=we, ns_links=ns, pocket_cells=6)


def test_a_scenario_of_uneven_blocks_runs_the_network_it_names():
    from core.simulation import Simulation

    spec = {"kind": "grid", "we_links": [10, 25, 8, 30], "ns_links": [12, 20, 6]}
    s = Scenario(grid=(2, 3), network=spec, controller="maxpressure", turn_left=0.2, duration_s=300, seed=4)
    sim = Simulation(s)
    assert sim.network.link_cells == 30 and sorted(set(np.bincount(sim.network.arrays.cell_link[sim.network.arrays.cell_link >= 0]).tolist())) == \
        [6, 8, 10, 12, 20, 25, 30]
    given = Simulation(s.replace(network=None, link_cells=30), network=Network.grid(2, 3, **{
        k: v for k, v in spec.items() if k != "kind"}))
    assert sim.run().measures == given.run().measures


@pytest.mark.parametrize("key", sorted(REFERENCE)[:6])
def test_the_movement_tables_are_the_grids_numbering(key):
    """The tables that replaced the kernels' compass arithmetic (issue 29, review B.1) say what
    the arithmetic said: turn τ at line ℓ is movement 3 d + τ with d the line's direction, a
    lane's through movement is 3 d, and a movement's turn is μ mod 3."""
    rows, cols, link, stages, pockets = _case(key)
    a = Network.grid(rows, cols, link, stages=stages, pocket_cells=pockets).arrays
    for line in range(len(a.line_dir)):
        assert a.line_mv[line].tolist() == [3 * int(a.line_dir[line]) + t for t in range(3)]
    assert a.lane_mv.tolist() == [3 * int(d) for d in a.lane_dir]
    assert a.mv_turn.tolist() == [mu % 3 for mu in range(12)]


def test_a_grid_is_compiled_once_and_every_network_has_arrays_of_its_own():
    a = Network.grid(2, 2, 12, turn_left=0.1)
    a.arrays.lane_cell[0, 0] = -7
    a.plan["programs"][0]["offset_s"] = 99
    b = Network.grid(2, 2, 12, turn_left=0.1)
    assert b.arrays.lane_cell[0, 0] != -7 and b.plan["programs"][0]["offset_s"] == 0
    assert all(_digest(x) == _digest(y) for x, y in zip(b.arrays, Network.from_description(
        grid(2, 2, 12, turn_left=0.1)).arrays))


def test_folding_renames_what_named_the_outgoing_road_and_shifts_its_positions():
    """What named a folded node's outgoing road names the joined one: a connection leaving it at
    the next junction, a turn ratio on it, a sink on its lane with its cell shifted by the cells
    before it (the incoming road's and the node's path)."""
    from dataclasses import replace as dc_replace

    from core.network.description import Sink
    from core.network.fold import fold

    d = synthetic.FIXTURES["corridor_with_nodes"]()
    out = next(e for e in d.edges if e.source == "N2" and e.target is None)      # the road out past the bend
    sinks = tuple(dc_replace(s, position=10) if s.lane == f"{out.id}_0" else s for s in d.sinks)
    folded, _ = fold(dc_replace(d, sinks=sinks))
    first = next(e for e in d.edges if e.source == "X" and e.target == "N1")
    joined = next(e for e in folded.edges if e.id == first.id)
    assert joined.source == "X" and joined.target is None and joined.cells == 20 + 1 + 15 + 1 + 25
    assert Sink(f"{first.id}_0", 20 + 1 + 15 + 1 + 10) in folded.sinks
    assert not any(s.lane == f"{out.id}_0" for s in folded.sinks)
    lanes = {lane for e in folded.edges for lane in e.lane_ids()}
    assert all(c.from_lane in lanes and c.to_lane in lanes for c in folded.connections)
    assert {r.edge for r in folded.routing.turn_ratios} <= {e.id for e in folded.edges}
    assert load(folded.to_dict()) == folded                                     # a valid description


def test_a_run_of_many_nodes_folds_into_one_road():
    """Forty priority nodes in a row, each joining two 10-cell roads: one road of 41 × 10 + 40
    cells each way (every node's path cell kept), and the cross at its end sees all of it."""
    from core.network.fold import fold
    from core.network.synthetic import network

    n = 40
    junctions = {"X": ("signal", (0, 0)), **{f"N{k}": ("priority", (10 * (k + 1), 0)) for k in range(n)}}
    roads = [((-25, 0), "X", 25, 1, False), ((0, -25), "X", 25, 1, False), ((0, 25), "X", 25, 1, False)]
    ends = ["X"] + [f"N{k}" for k in range(n)] + [(10 * (n + 1), 0)]
    roads += [(a, b, 10, 1, False) for a, b in zip(ends, ends[1:])]
    folded, ids = fold(network("a long road", junctions, roads))
    assert ids == tuple(f"N{k}" for k in range(n)) and [j.id for j in folded.junctions] == ["X"]
    assert sorted(e.cells for e in folded.edges)[-2:] == [(n + 1) * 10 + n] * 2
    assert Network.from_description(folded).link_cells == (n + 1) * 10 + n
