"""The compiler: a network description (:mod:`core.network.description`) → the arrays the
kernels read (:class:`core.network.arrays.NetArrays`), the cells' drawing positions and the
network's plan (demand, turn shares, signal timing). :meth:`core.network.Network.from_description`
wraps it; the paper's grid is built through it (:meth:`core.network.Network.grid` compiles
:func:`core.network.builders.grid`).

How the description maps onto the arrays (after :func:`core.network.fold.fold` has joined the
edges through every node that only joins roads; ``plan["folded"]`` names those nodes):

* a **CA lane** is a chain of edge lanes joined by straight connections: it starts at a source
  (CA lane ``l`` = network entry ``l``, in the order of ``sources``) and runs edge cells, the
  straight connection's junction cells, the next edge's cells, … to a sink. A lane with no
  straight connection at a junction ends inside it, on its turns' cells (a T's stem); an edge
  that only turns reach starts a lane inside its junction (after the entries' lanes). Global
  cells: every chain's edge cells, chain by chain, then every junction's cells, junction by
  junction, in the order the description lists them (``int_box``, -1 padded);
* a **link** is an edge lane on a chain (link ids chain by chain), an **approach** an edge that
  reaches a junction, numbered junction by junction (the order of ``junctions``), each
  junction's by the compass heading of the edge (0 south, 1 north, 2 east, 3 west; its shape's
  first to last point), then the angle it comes from (``int_appr``: on the grid ``4 i + d``);
  its stop line lies before the chain's first cell of the junction;
* a connection is the junction-local movement ``μ = 3 k + τ`` (``k`` its approach's column in
  ``int_appr``, ``τ`` from its ``direction``), its merge cell the first cell of its path on its
  ``to_lane``'s chain; each junction's foes and ranks come from its paths and yields
  (:mod:`core.network.junctions`);
* a **left-turn pocket** is an approach edge's lane 1 (``start`` > 0), the lane its left turn
  leaves from (:mod:`core.network.pockets`);
* a signal's stages are the actions of its junction (``stage_mv``: the connections green or
  permissive in each), :func:`core.network.stages.stage_tables_from_mv` derives the rest; a
  junction without a signal has one action showing every connection (it never decides);
* the plan's turn shares are per approach (``appr_shares``; :meth:`core.network.Network.own_turn_shares`).

What today's kernels run, and so what :func:`compile_description` accepts (the rest of issue
29 lifts these one by one: more junction kinds, multi-lane edges): left-turn pockets under
right-hand traffic only; every junction kind (``RUN_KINDS``)
of any number of cells and approaches (a signal over joined junctions is one intersection of the
kernels: :func:`_intersections`), whose yields order every two foes; one movement per direction
and lane; lanes whose turns' paths at a junction where they end or start are nested; one left-turn pocket of one length on every approach or
none; one transition time, one minimum green; no routes. A description beyond them is refused with an
:class:`UnsupportedNetwork` that names the element and the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.network.arrays import LEFT, NO_MERGE, STRAIGHT, TURN_NAMES, NetArrays, identity_lines, stop_distances
from core.network.compass import AXIS_OF_DIRECTION, four_leg_priority, movement_ids
from core.network.description import Description
from core.network.fold import fold
from core.network.pockets import add_pockets
from core.network.stages import line_stage_tables, stage_tables_from_mv
from core.network.chains import lane_chains
from core.network.junctions import RULE_KINDS, right_of_way, rule_yields
from core.network.plan import demand_plan, signal_plan
from core.network.validate import UnsupportedNetwork, check
from core.network.validate import unsupported as _refuse

TURN_OF = {name: t for t, name in enumerate(TURN_NAMES)}
# The junction kinds today's kernels run: a signal's stages; an unsignalised junction has one stage showing every
# connection, which no controller switches, and its yields are its right of way (the gap rule): the description's
# (priority, unregulated) or its kind's rule (right before left, all-way stop: core.network.junctions).
RUN_KINDS = ("signal", "priority", "unregulated") + RULE_KINDS


@dataclass(frozen=True)
class Compiled:
    """What the compiler makes of a description (:meth:`core.network.Network.from_description`)."""

    arrays: NetArrays
    cell_xy: np.ndarray      # [cell, 2] drawing positions (x east, y south, in cells)
    link_cells: int          # the longest incoming link: the length of the agents' view of every approach
    action_names: tuple
    stages: str              # the STAGE_SETS entry the signals' stages are, or "custom"
    plan: dict               # q, turn_left, turn_right, setup_time_s, min_green_s, program per junction


def _heading(points) -> int:
    """The compass direction (0 S, 1 N, 2 E, 3 W; y runs south) of the way from the first
    point to the last."""
    dx, dy = points[-1][0] - points[0][0], points[-1][1] - points[0][1]
    if abs(dy) >= abs(dx):
        return 0 if dy > 0 else 1
    return 2 if dx > 0 else 3


def _edge_heading(edge, where: str) -> int:
    shape = [tuple(p) for p in edge.shape]
    if len(shape) < 2 or shape[0] == shape[-1]:
        _refuse(f"{where}.shape", "needs two distinct points to tell the edge's heading")
    return _heading(shape)


def _arrival(edge) -> tuple:
    """The unit vector of the last stretch of ``edge``'s shape: the heading its vehicles reach
    its junction with (x east, y south)."""
    (x0, y0), (x1, y1) = edge.shape[-2], edge.shape[-1]
    n = float(np.hypot(x1 - x0, y1 - y0))
    return (x1 - x0) / n, (y1 - y0) / n


def _cells_along(edge, n: int) -> np.ndarray:
    """Drawing positions of the ``n`` cells of ``edge``, spread evenly along its shape."""
    shape = np.asarray(edge.shape, np.float64).reshape(-1, 2)
    if len(shape) == 0:
        return np.zeros((n, 2))
    if len(shape) == 1 or n == 1:
        return np.repeat(shape[:1], n, axis=0)
    cum = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(shape, axis=0), axis=1))])
    at = cum[-1] * np.arange(n) / (n - 1)
    return np.stack([np.interp(at, cum, shape[:, 0]), np.interp(at, cum, shape[:, 1])], axis=1)


def compile_description(d: Description) -> Compiled:
    """The kernels' arrays of ``d`` (module docstring); raises :class:`DescriptionError` for a
    description that breaks a rule, :class:`UnsupportedNetwork` for one beyond today's kernels."""
    check(d)
    d, folded = fold(d)                           # nodes that only join roads: one edge through them
    if d.drive != "right" and any(len(e.lanes) > 1 for e in d.edges):
        _refuse("drive", "left-turn pockets under right-hand traffic only, for now (a pocket carries the turn across "
                         "the oncoming traffic: under left-hand traffic the right turn)")
    if d.routing.routes:
        _refuse("routing.routes", "routes are not run yet: give turn ratios")
    _refuse_unread(d)
    groups = _intersections(d)                    # the kernels' intersections: a signal's junctions, or one junction
    g_of = {d.junctions[k].id: g for g, ks in enumerate(groups) for k in ks}
    e_name = {e.id: f"edges[{k}] {e.id!r}" for k, e in enumerate(d.edges)}
    edges = {e.id: e for e in d.edges}
    lanes = d.lanes()
    for k, j in enumerate(d.junctions):
        if j.kind not in RUN_KINDS:
            _refuse(f"junctions[{k}] {j.id!r}.kind", f"the kernels run {', '.join(RUN_KINDS)} junctions for now "
                                                     f"(got {j.kind!r})")
    link_cells = max((e.cells for e in d.edges if e.target is not None), default=0)   # the agents' view (detection)
    chains = lane_chains(d, lanes, e_name)

    # -- junction cells, approaches, movements -----------------------------------------------
    n_int = len(groups)
    n_plain = sum(e.cells for ch in chains for e, _, _ in ch.segs)
    jcell, n_cells = {}, n_plain                  # junction cell id → global cell id
    for j in d.junctions:
        for c in j.cells:
            jcell[c.id], n_cells = n_cells, n_cells + 1
    box = [[jcell[c.id] for k in ks for c in d.junctions[k].cells] for ks in groups]
    int_box = np.full((n_int, max((len(b) for b in box), default=1)), -1, np.int32)
    for i, b in enumerate(box):
        int_box[i, :len(b)] = b
    appr_edge, appr_of, int_appr = _approaches(d, g_of, e_name)
    n_appr = len(appr_edge)
    mv_of, taken = {}, set()                      # connection id → (approach, turn); the (approach, turn) pairs
    for k, c in enumerate(d.connections):
        edge, n = lanes[c.from_lane]
        a = appr_of[edge.id]
        turn = TURN_OF.get(c.direction)
        where = f"connections[{k}] {c.id!r}"
        if turn is None:
            _refuse(f"{where}.direction", f"the kernels run straight, left and right turns (got {c.direction!r})")
        if (a, turn) in taken:
            _refuse(where, f"a second {c.direction} movement from edge {edge.id!r}: one per approach for now")
        if n == 1 and turn != LEFT:
            _refuse(where, "a pocket (lane 1) carries the left turn only")
        mv_of[c.id] = (a, turn)
        taken.add((a, turn))
    col = {int(a): k for i in range(n_int) for k, a in enumerate(int_appr[i]) if a >= 0}
    mu_of = {c: 3 * col[a] + turn for c, (a, turn) in mv_of.items()}
    n_mv = 3 * max(int_appr.shape[1], 4)
    # -- cells, lanes, links ---------------------------------------------------------------
    n_lanes = len(chains)
    lane_lens = [len(ch.lead) + sum(e.cells + len(through) for e, _, through in ch.segs) for ch in chains]
    max_len = max(lane_lens, default=1)
    lane_cell = np.full((n_lanes, max_len), -1, np.int32)
    lane_stop = np.full((n_lanes, max_len), -1, np.int32)
    lane_appr = np.full((n_lanes, max_len), -1, np.int32)
    lane_apprs = np.full((n_lanes, max([sum(1 for e, _, _ in ch.segs if e.target is not None) for ch in chains],
                                       default=1)), -1, np.int32)
    cell_link = np.full(n_cells, -1, np.int32)
    cell_xy = np.zeros((n_cells, 2), np.float32)
    for j in d.junctions:
        for c in j.cells:
            cell_xy[jcell[c.id]] = c.position
    appr = np.zeros((n_appr, 7), np.int32)        # int, axis, lane, stop, link_in, link_out, box cells
    link_lane, link_entry, chain_dir = [], [], []
    lane_at = {}                                  # edge id → (CA lane, index of its first cell)
    box_at = {}                                   # (CA lane, global junction cell) → its index on the lane
    next_cell = 0
    for lane, chain in enumerate(chains):
        # a lane may bend (its straight connections join edges of any headings): its heading is
        # its first edge's, a name only (locks' reports); each approach keeps its own (appr_dir)
        chain_dir.append(_edge_heading(chain.segs[0][0], e_name[chain.segs[0][0].id]))
        k = 0
        for cell in chain.lead:
            lane_cell[lane, k] = jcell[cell]
            box_at[(lane, jcell[cell])] = k
            k += 1
        for seg, (edge, straight, through) in enumerate(chain.segs):
            link = len(link_lane)
            link_lane.append(lane)
            link_entry.append(chain.entry if seg == 0 else -1)
            lane_at[edge.id] = (lane, k)
            cell_xy[next_cell:next_cell + edge.cells] = _cells_along(edge, edge.cells)
            for _ in range(edge.cells):
                lane_cell[lane, k] = next_cell
                cell_link[next_cell] = link
                next_cell += 1
                k += 1
            if edge.target is not None:
                a = appr_of[edge.id]
                appr[a] = (g_of[edge.target], AXIS_OF_DIRECTION[_edge_heading(edge, e_name[edge.id])], lane, k,
                           link, link + 1 if straight is not None else -1, len(through))
                lane_stop[lane, k] = a
                lane_appr[lane, k - edge.cells:k] = a
                lane_apprs[lane, int((lane_apprs[lane] >= 0).sum())] = a
                for cell in through:
                    lane_cell[lane, k] = jcell[cell]
                    box_at[(lane, jcell[cell])] = k
                    k += 1
    mv_lane, mv_merge, mv_join, mv_exit, pockets = _movements(d, lanes, mv_of, appr, lane_at, box_at, lane_cell,
                                                              jcell, n_appr)
    kinds, int_kind = [], []                      # distinct (conflict, rank) tables; each intersection's
    cells_of = {c.id: {jcell[p] for p in c.path} for c in d.connections}
    at = {}                                       # junction id → its connections
    for c in d.connections:
        at.setdefault(c.junction, []).append(c.id)
    arrival = {a: _arrival(edges[appr_edge[a]]) for a in range(n_appr)} if any(
        j.kind in RULE_KINDS for j in d.junctions) else {}
    for ks in groups:
        mine = {c: mu_of[c] for k in ks for c in at.get(d.junctions[k].id, ())}
        where = " + ".join(f"junctions[{k}] {d.junctions[k].id!r}" for k in ks)
        kind = d.junctions[ks[0]].kind
        if kind in RULE_KINDS:
            if any(mv_of[c][0] in pockets for c in mine):
                _refuse(where, f"a left-turn pocket at a {kind} junction: pockets at signals and priority junctions "
                               "only, for now")
            pairs = rule_yields(d.drive, mine, mv_of, cells_of, arrival)
        else:
            pairs = [(y.connection, y.to) for k in ks for y in d.junctions[k].yields]
        tables = right_of_way(pairs, where, mine, mv_of, cells_of, n_mv, stop=kind == "all_way_stop")
        known = next((n for n, t in enumerate(kinds) if all(np.array_equal(x, y) for x, y in zip(t, tables))), None)
        if known is None:
            kinds.append(tables)
            known = len(kinds) - 1
        int_kind.append(known)

    if pockets and (len(pockets) != n_appr or len(set(pockets.values())) > 1):
        _refuse("edges", "a left-turn pocket of one length on every approach, or none, for now (got pockets on "
                         f"{len(pockets)} of {n_appr} approaches, {sorted(set(pockets.values()))} cells)")
    if not kinds:
        kinds.append(four_leg_priority())
    appr_cells = np.array([edges[appr_edge[a]].cells for a in range(n_appr)], np.int32)
    appr_dir = np.array([_edge_heading(edges[appr_edge[a]], "") for a in range(n_appr)], np.int8)
    action_names, stage_mv, n_actions, stages, plan = signal_plan(d, g_of, mu_of, int_appr, appr_dir, n_mv)
    plan["intersections"] = [[d.junctions[k].id for k in ks] for ks in groups]
    plan["folded"] = list(folded)
    plan["longest_path"] = max((len(c.path) for c in d.connections), default=0)   # junction cells of a movement
    arrays = NetArrays(
        lane_cell=lane_cell, lane_len=np.array(lane_lens, np.int32), lane_stop=lane_stop,
        lane_stop_ahead=stop_distances(lane_stop), lane_appr=lane_appr, lane_apprs=lane_apprs,
        lane_axis=np.array([AXIS_OF_DIRECTION[x] for x in chain_dir], np.int8), lane_wrap=np.zeros(n_lanes, np.bool_),
        cell_link=cell_link, link_lane=np.array(link_lane, np.int32), link_entry=np.array(link_entry, np.int32),
        appr_int=appr[:, 0].copy(), appr_axis=appr[:, 1].astype(np.int8), appr_lane=appr[:, 2].copy(),
        appr_stop=appr[:, 3].copy(), appr_box=appr[:, 6].copy(), appr_first=appr[:, 3] - appr_cells,
        appr_origin=appr[:, 3] - link_cells, appr_link_in=appr[:, 4].copy(), appr_link_out=appr[:, 5].copy(),
        int_box=int_box, int_appr=int_appr, **{**stage_tables_from_mv(int_appr, stage_mv), "int_n_actions": n_actions},
        lane_dir=np.array(chain_dir, np.int8), appr_dir=appr_dir,
        mv_lane=mv_lane, mv_merge=mv_merge, mv_join=mv_join, mv_exit=mv_exit,
        int_kind=np.array(int_kind, np.int32), kind_conflict=np.stack([t[0] for t in kinds]),
        kind_rank=np.stack([t[1] for t in kinds]), kind_yield=np.stack([t[2] for t in kinds]),
        kind_stop=np.array([t[3] for t in kinds], np.bool_),
        **identity_lines(int_appr, appr_dir),
    )
    if pockets:
        arrays, cell_xy = add_pockets(arrays, cell_xy, set(pockets.values()).pop())
    arrays = arrays._replace(**line_stage_tables(arrays))
    arrays = arrays._replace(**movement_ids(arrays))
    return Compiled(arrays, cell_xy, link_cells, action_names, stages, {**plan, **demand_plan(d, mv_of, n_appr)})


def _refuse_unread(d: Description) -> None:
    """What the description may say but today's kernels would not do, refused rather than
    ignored: a speed limit on an edge, a maximum green, a sink before the end of a lane."""
    for k, e in enumerate(d.edges):
        if e.speed is not None:
            _refuse(f"edges[{k}] {e.id!r}.speed", "speed limits per edge are not run yet (every vehicle class keeps "
                                                 "its v_max everywhere): leave it out")
    for k, s in enumerate(d.signals):
        for n, st in enumerate(s.stages):
            if st.max_green_s is not None:
                _refuse(f"signals[{k}] {s.id!r}.stages[{n}].max_green_s", "maximum greens are not run yet: leave "
                                                                         "it out")
    for k, s in enumerate(d.sinks):
        if s.position is not None:
            _refuse(f"sinks[{k}].position", "a sink before the end of its lane is not run yet: vehicles leave past "
                                            "the last cell of an exit lane")


def _intersections(d: Description) -> list:
    """The kernels' intersections, as lists of junction indices: the junctions of each signal
    together (one signal for joined junctions: one intersection whose cells, approaches and
    stages are theirs), every unsignalised junction alone; in the order of their first junction
    (on the grid, junction ``i`` is intersection ``i``)."""
    index = {j.id: k for k, j in enumerate(d.junctions)}
    groups = [sorted(index[j] for j in s.junctions) for s in d.signals]
    inside = {k for g in groups for k in g}
    groups += [[k] for k in range(len(d.junctions)) if k not in inside]
    return sorted(groups)


def _approaches(d: Description, g_of: dict, e_name: dict) -> tuple:
    """The approaches (edges that reach a junction), numbered junction by junction, each
    junction's by compass heading (then by the angle they come from): on the paper's grid
    approach ``4 i + d``. Returns approach → edge id, edge id → approach, and ``int_appr``
    (a junction's approaches by column, -1 padded)."""
    per = [[] for _ in set(g_of.values())]
    order = {j.id: k for k, j in enumerate(d.junctions)}
    for e in d.edges:
        if e.target is not None:
            (x0, y0), (x1, y1) = e.shape[0], e.shape[-1]
            per[g_of[e.target]].append((order[e.target], _edge_heading(e, e_name[e.id]),
                                        np.arctan2(y1 - y0, x1 - x0), e.id))
    width = max((len(p) for p in per), default=1)
    int_appr = np.full((len(per), max(width, 1)), -1, np.int32)
    appr_edge, appr_of = {}, {}
    for i, p in enumerate(per):
        for k, (_, _, _, eid) in enumerate(sorted(p)):
            a = len(appr_edge)
            appr_edge[a], appr_of[eid] = eid, a
            int_appr[i, k] = a
    return appr_edge, appr_of, int_appr


def _movements(d: Description, lanes: dict, mv_of: dict, appr: np.ndarray, lane_at: dict, box_at: dict,
               lane_cell: np.ndarray, jcell: dict, n_appr: int) -> tuple:
    """Per approach and turn: the lane after the junction (-1: no such movement), the merge cell
    (the first of its path on the new lane, as a lane index of the approach's lane; NO_MERGE
    straight), its index on the new lane, and the first cell after the junction (a movement
    the approach lacks keeps one of the approach's own, never read: nobody makes it); and the
    pocket lengths by approach."""
    mv_lane = np.full((n_appr, 3), -1, np.int32)
    mv_merge = np.full((n_appr, 3), NO_MERGE, np.int32)
    mv_join = np.full((n_appr, 3), -1, np.int32)
    mv_exit = np.zeros((n_appr, 3), np.int32)
    pockets = {}
    for k, c in enumerate(d.connections):
        a, turn = mv_of[c.id]
        to_edge = lanes[c.to_lane][0]
        lane2, first = lane_at[to_edge.id]
        mv_lane[a, turn] = lane2
        mv_exit[a, turn] = lane_cell[lane2, first]
        if lanes[c.from_lane][1] == 1:
            edge = lanes[c.from_lane][0]
            pockets[a] = edge.cells - edge.lanes[1].start
        if turn != STRAIGHT:   # the merge cell: the first of its path on the new lane (before the new edge)
            path = [jcell[p] for p in c.path]
            merge_cell = next((x for x in path if box_at.get((lane2, x), first) < first), None)
            if merge_cell is None or (appr[a, 2], merge_cell) not in box_at:
                _refuse(f"connections[{k}] {c.id!r}.path", "shares no cell with both its lanes' paths through the "
                                                           "junction: the kernels hand a turning vehicle over there")
            mv_merge[a, turn] = box_at[(appr[a, 2], merge_cell)]
            mv_join[a, turn] = box_at[(lane2, merge_cell)]
    for a in range(n_appr):
        have = np.flatnonzero(mv_lane[a] >= 0)
        mv_exit[a, mv_lane[a] < 0] = mv_exit[a, have[0]] if len(have) else 0
    return mv_lane, mv_merge, mv_join, mv_exit, pockets


def runnable(d: Description) -> dict:
    """Whether today's kernels run ``d`` (a checked description): ``{"runs": True, "lanes": …,
    "cells": …, "stages": …, "folded": [the nodes joined away]}``, or ``{"runs": False, "field": …, "limit": …}`` naming the element and the limit."""
    try:
        c = compile_description(d)
    except UnsupportedNetwork as err:
        return {"runs": False, "field": err.field, "limit": err.message}
    return {"runs": True, "lanes": int(c.arrays.lane_len.shape[0]), "cells": int(c.arrays.cell_link.shape[0]),
            "stages": c.stages, "folded": list(c.plan["folded"])}
