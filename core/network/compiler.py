"""The compiler: a network description (:mod:`core.network.description`) → the arrays the
kernels read (:class:`core.network.arrays.NetArrays`), the cells' drawing positions and the
network's plan (demand, turn shares, signal timing). :meth:`core.network.Network.from_description`
wraps it; the paper's grid is built through it (:meth:`core.network.Network.grid` compiles
:func:`core.network.builders.grid`).

How the description maps onto the arrays:

* a **CA lane** is a chain of edge lanes joined by straight connections: it starts at a source
  (CA lane ``l`` = network entry ``l``, in the order of ``sources``) and runs edge cells, the
  straight connection's junction cells, the next edge's cells, … to a sink. Its global cells:
  every chain's edge cells, chain by chain, then every junction's cells, junction by junction;
* a **link** is an edge lane on a chain (link ids chain by chain), an **approach** an edge that
  reaches a junction: approach ``4 i + d`` of junction ``i`` (the order of ``junctions``), ``d``
  the compass heading of the edge (0 south, 1 north, 2 east, 3 west; its shape's first to last
  point), its stop line before the chain's first cell of the junction;
* a connection is the movement ``μ = 3 d + τ`` (``τ`` from its ``direction``), its merge cell
  the first cell of its path on its ``to_lane``'s chain (:mod:`core.network.compass`);
* a **left-turn pocket** is an approach edge's lane 1 (``start`` > 0), the lane its left turn
  leaves from (:mod:`core.network.pockets`);
* a signal's stages are the actions of its junction (``stage_mv``: the connections green or
  permissive in each), :func:`core.network.stages.stage_tables_from_mv` derives the rest.

What today's kernels run, and so what :func:`compile_description` accepts (the rest of issue
29 lifts these one by one: junction-local tables, junction kinds, multi-lane edges):
right-hand traffic; signalised four-leg junctions, one signal each, whose cells and connection
paths are the paper's 2 × 2 box (``movement_paths``; the cells in any order, placed by the
straight paths: :mod:`core.network.junctions`) and whose yields order every two foes (each
junction's own right of way: ``int_kind``, ``kind_conflict``, ``kind_rank``); edges of any
length (the agents view every approach over the longest incoming link, ``appr_origin``); lanes
that continue straight through every junction they reach; one left-turn pocket of one length on
every approach or none; one transition time, one minimum green, the same stages at every
signal; turn ratios and source rates the same everywhere; no routes. A description beyond
them is refused with an :class:`UnsupportedNetwork` that names the element and the limit.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.network.arrays import LEFT, NO_MERGE, STRAIGHT, TURN_NAMES, NetArrays, identity_lines, stop_distances
from core.network.compass import AXIS_OF_DIRECTION, four_leg_priority, movement_ids, movement_paths
from core.network.description import Description
from core.network.pockets import add_pockets
from core.network.stages import STAGE_SETS, line_stage_tables, stage_tables, stage_tables_from_mv
from core.network.junctions import BOX, box_cells, right_of_way
from core.network.validate import UnsupportedNetwork, check
from core.network.validate import unsupported as _refuse

TURN_OF = {name: t for t, name in enumerate(TURN_NAMES)}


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
    if d.drive != "right":
        _refuse("drive", f"the kernels run right-hand traffic only (got {d.drive!r})")
    if d.routing.routes:
        _refuse("routing.routes", "routes are not run yet: give turn ratios")
    j_index = {j.id: i for i, j in enumerate(d.junctions)}
    e_name = {e.id: f"edges[{k}] {e.id!r}" for k, e in enumerate(d.edges)}
    edges = {e.id: e for e in d.edges}
    lanes = d.lanes()
    for k, j in enumerate(d.junctions):
        if j.kind != "signal":
            _refuse(f"junctions[{k}] {j.id!r}.kind", f"the kernels run signalised junctions only (got {j.kind!r})")
        if len(j.cells) != BOX * BOX:
            _refuse(f"junctions[{k}] {j.id!r}.cells", f"the kernels run the paper's {BOX} × {BOX} box: "
                                                      f"{BOX * BOX} cells (got {len(j.cells)})")
    link_cells = max((e.cells for e in d.edges if e.target is not None), default=0)   # the agents' view (detection)
    out_of = {}                                   # from_lane → {direction: connection}
    for c in d.connections:
        out_of.setdefault(c.from_lane, {})[c.direction] = c

    # -- chains: CA lanes from each source along the straight connections ------------------
    sinks = {s.lane for s in d.sinks if s.position is None}
    chains = []                                   # per CA lane: [(edge, straight connection or None)]
    seen_edges = {}
    for k, src in enumerate(d.sources):
        edge, n = lanes[src.lane]
        if n != 0 or src.position != 0 or edge.source is not None:
            _refuse(f"sources[{k}]", "a source enters at cell 0 of lane 0 of an edge from the border")
        chain = []
        while True:
            if edge.id in seen_edges:
                _refuse(e_name[edge.id], f"on two lanes' straight paths (sources {seen_edges[edge.id]} and {k}) "
                                              "or on a loop: the kernels run lanes from the border to the border")
            seen_edges[edge.id] = k
            if len(edge.lanes) > 2 or (len(edge.lanes) == 2 and (edge.lanes[1].start == 0 or edge.target is None)):
                _refuse(f"{e_name[edge.id]}.lanes", "one lane, or one lane and a left-turn pocket before a junction, "
                                                    "for now (multi-lane edges come next)")
            if edge.target is None:
                if f"{edge.id}_0" not in sinks:
                    _refuse(e_name[edge.id], "leaves the network without a sink at the end of its lane 0")
                chain.append((edge, None))
                break
            straight = out_of.get(f"{edge.id}_0", {}).get("straight")
            if straight is None:
                _refuse(e_name[edge.id], f"lane 0 has no straight connection at junction {edge.target!r}: "
                                              "the kernels run lanes that continue straight through every junction")
            chain.append((edge, straight))
            edge = lanes[straight.to_lane][0]
        chains.append(chain)
    for e in d.edges:
        if e.id not in seen_edges:
            _refuse(e_name[e.id], "on no lane from a source: every edge lies on a source's straight path")

    # -- approaches and the four-leg box ---------------------------------------------------
    n_int = len(d.junctions)
    paths = movement_paths()
    appr_edge = {}                                # approach id → edge id
    appr_of = {}                                  # edge id → approach id
    for e in d.edges:
        if e.target is None:
            continue
        i = j_index[e.target]
        a = 4 * i + _edge_heading(e, e_name[e.id])
        if a in appr_edge:
            _refuse(e_name[e.id], f"reaches junction {e.target!r} with the same heading as edge "
                                       f"{appr_edge[a]!r}: the kernels run four-leg junctions, one approach each way")
        appr_edge[a], appr_of[e.id] = e.id, a
    for k, j in enumerate(d.junctions):
        missing = [a for a in range(4 * k, 4 * k + 4) if a not in appr_edge]
        if missing:
            _refuse(f"junctions[{k}] {j.id!r}", f"{4 - len(missing)} approaches: the kernels run four-leg junctions, "
                                                 "one approach from each compass direction")
    cell_at = box_cells(d, j_index, lanes, appr_of, paths)     # cell id → (junction, its place in the box)
    mv_of = {}                                    # connection id → (approach, turn)
    by_junction = {j.id: [] for j in d.junctions}
    for k, c in enumerate(d.connections):
        edge, n = lanes[c.from_lane]
        a = appr_of[edge.id]
        turn = TURN_OF.get(c.direction)
        where = f"connections[{k}] {c.id!r}"
        if turn is None:
            _refuse(f"{where}.direction", f"the kernels run straight, left and right turns (got {c.direction!r})")
        if (a, turn) in by_junction[c.junction]:
            _refuse(where, f"a second {c.direction} movement from edge {edge.id!r}: one per approach for now")
        if tuple(cell_at[p][1] for p in c.path) != paths[3 * (a % 4) + turn]:
            _refuse(f"{where}.path", "crosses other cells than the paper's box has this movement cross")
        if n == 1 and turn != LEFT:
            _refuse(where, "a pocket (lane 1) carries the left turn only")
        mv_of[c.id] = (a, turn)
        by_junction[c.junction].append((a, turn))
    conn_at = {j.id: [] for j in d.junctions}
    for c in d.connections:
        conn_at[c.junction].append(c.id)
    kinds, int_kind = [], []                      # distinct (conflict, rank) tables; each junction's
    for k, j in enumerate(d.junctions):
        mine = {c: 3 * (mv_of[c][0] % 4) + mv_of[c][1] for c in conn_at[j.id]}
        if len(mine) != 12:
            _refuse(f"junctions[{k}] {j.id!r}", f"{len(mine)} connections: the kernels run every straight, left and "
                                                 "right movement of a four-leg junction (12)")
        tables = right_of_way(j, f"junctions[{k}] {j.id!r}", mine, mv_of, paths)
        known = next((n for n, t in enumerate(kinds) if all(np.array_equal(x, y) for x, y in zip(t, tables))), None)
        if known is None:
            kinds.append(tables)
            known = len(kinds) - 1
        int_kind.append(known)

    # -- cells, lanes, links ---------------------------------------------------------------
    n_lanes = len(chains)
    lane_lens = [sum(e.cells for e, _ in ch) + BOX * sum(1 for _, s in ch if s is not None) for ch in chains]
    n_plain = sum(e.cells for ch in chains for e, _ in ch)
    n_cells = n_plain + BOX * BOX * n_int
    max_len = max(lane_lens, default=1)
    lane_cell = np.full((n_lanes, max_len), -1, np.int32)
    lane_stop = np.full((n_lanes, max_len), -1, np.int32)
    lane_appr = np.full((n_lanes, max_len), -1, np.int32)
    lane_apprs = np.full((n_lanes, max([sum(1 for _, s in ch if s is not None) for ch in chains], default=1)),
                         -1, np.int32)
    cell_link = np.full(n_cells, -1, np.int32)
    cell_xy = np.zeros((n_cells, 2), np.float32)
    for j in d.junctions:
        for c in j.cells:
            cell_xy[n_plain + BOX * BOX * j_index[j.id] + cell_at[c.id][1]] = c.position
    n_appr = 4 * n_int
    appr = np.zeros((n_appr, 6), np.int32)        # int, axis, lane, stop, link_in, link_out
    link_lane, link_entry, chain_dir = [], [], []
    lane_at = {}                                  # edge id → (CA lane, index of its first cell)
    box_at = {}                                   # (CA lane, junction cell) → its index on the lane
    next_cell = 0
    for lane, chain in enumerate(chains):
        k = 0
        dirs = {_edge_heading(e, e_name[e.id]) for e, _ in chain}
        if len(dirs) > 1:
            _refuse(f"sources[{lane}]", "its lane turns: the kernels run lanes that keep one compass heading")
        chain_dir.append(dirs.pop())
        for seg, (edge, straight) in enumerate(chain):
            link = len(link_lane)
            link_lane.append(lane)
            link_entry.append(lane if seg == 0 else -1)
            lane_at[edge.id] = (lane, k)
            cell_xy[next_cell:next_cell + edge.cells] = _cells_along(edge, edge.cells)
            for _ in range(edge.cells):
                lane_cell[lane, k] = next_cell
                cell_link[next_cell] = link
                next_cell += 1
                k += 1
            if straight is not None:
                a = appr_of[edge.id]
                i = a // 4
                appr[a] = (i, AXIS_OF_DIRECTION[a % 4], lane, k, link, link + 1)
                lane_stop[lane, k] = a
                lane_appr[lane, k - edge.cells:k] = a
                lane_apprs[lane, seg] = a
                for cell in straight.path:
                    i2, n = cell_at[cell]
                    lane_cell[lane, k] = n_plain + BOX * BOX * i2 + n
                    box_at[(lane, int(lane_cell[lane, k]))] = k
                    k += 1

    # -- movements: where each turn merges, joins and leaves the box -------------------------
    mv_lane = np.zeros((n_appr, 3), np.int32)
    mv_merge = np.full((n_appr, 3), NO_MERGE, np.int32)
    mv_join = np.full((n_appr, 3), -1, np.int32)
    mv_exit = np.zeros((n_appr, 3), np.int32)
    pockets = {}
    for c in d.connections:
        a, turn = mv_of[c.id]
        to_edge = lanes[c.to_lane][0]
        lane2, first = lane_at[to_edge.id]
        mv_lane[a, turn] = lane2
        mv_exit[a, turn] = lane_cell[lane2, first]
        if lanes[c.from_lane][1] == 1:
            edge = lanes[c.from_lane][0]
            pockets[a] = edge.cells - edge.lanes[1].start
        if turn != STRAIGHT:   # the merge cell: the first of its path on the new lane (before the new edge)
            path = [n_plain + BOX * BOX * cell_at[p][0] + cell_at[p][1] for p in c.path]
            merge_cell = next((x for x in path if box_at.get((lane2, x), first) < first), None)
            if merge_cell is None or (appr[a, 2], merge_cell) not in box_at:
                _refuse(f"connections {c.id!r}.path", "shares no cell with both its lanes' straight paths")
            mv_merge[a, turn] = box_at[(appr[a, 2], merge_cell)]
            mv_join[a, turn] = box_at[(lane2, merge_cell)]
    pocket_cells = set(pockets.values())
    if pockets and (len(pockets) != n_appr or len(pocket_cells) > 1):
        _refuse("edges", "a left-turn pocket of one length on every approach, or none, for now (got pockets on "
                         f"{len(pockets)} of {n_appr} approaches, {sorted(pocket_cells)} cells)")
    if not kinds:
        kinds.append(four_leg_priority())
    appr_cells = np.array([edges[appr_edge[a]].cells for a in range(n_appr)], np.int32)
    int_appr = (4 * np.arange(n_int)[:, None] + np.arange(4)[None, :]).astype(np.int32)
    action_names, stage_mv, stages, plan = _signals(d, j_index, mv_of, int_appr)
    arrays = NetArrays(
        lane_cell=lane_cell, lane_len=np.array(lane_lens, np.int32), lane_stop=lane_stop,
        lane_stop_ahead=stop_distances(lane_stop), lane_appr=lane_appr, lane_apprs=lane_apprs,
        lane_axis=np.array([AXIS_OF_DIRECTION[x] for x in chain_dir], np.int8), lane_wrap=np.zeros(n_lanes, np.bool_),
        cell_link=cell_link, link_lane=np.array(link_lane, np.int32), link_entry=np.array(link_entry, np.int32),
        appr_int=appr[:, 0].copy(), appr_axis=appr[:, 1].astype(np.int8), appr_lane=appr[:, 2].copy(),
        appr_stop=appr[:, 3].copy(), appr_first=appr[:, 3] - appr_cells, appr_origin=appr[:, 3] - link_cells,
        appr_link_in=appr[:, 4].copy(),
        appr_link_out=appr[:, 5].copy(),
        int_box=(n_plain + BOX * BOX * np.arange(n_int)[:, None] + np.arange(BOX * BOX)[None, :]).astype(np.int32),
        int_appr=int_appr, **stage_tables_from_mv(int_appr, stage_mv),
        lane_dir=np.array(chain_dir, np.int8), appr_dir=(np.arange(n_appr) % 4).astype(np.int8),
        mv_lane=mv_lane, mv_merge=mv_merge, mv_join=mv_join, mv_exit=mv_exit,
        int_kind=np.array(int_kind, np.int32), kind_conflict=np.stack([t[0] for t in kinds]),
        kind_rank=np.stack([t[1] for t in kinds]),
        **identity_lines(int_appr),
    )
    if pockets:
        arrays, cell_xy = add_pockets(arrays, cell_xy, pocket_cells.pop())
    arrays = arrays._replace(**line_stage_tables(arrays))
    arrays = arrays._replace(**movement_ids(arrays))
    return Compiled(arrays, cell_xy, link_cells, action_names, stages, {**plan, **_demand(d, mv_of)})


def _same(values: dict, where: str, what: str):
    """The one value of ``values`` (element → value), or a refusal naming two that differ."""
    distinct = sorted(set(values.values()), key=repr)
    if len(distinct) > 1:
        first = next(k for k, v in values.items() if v == distinct[0])
        second = next(k for k, v in values.items() if v == distinct[1])
        _refuse(where, f"{what} the same everywhere for now ({first}: {distinct[0]!r}, {second}: {distinct[1]!r})")
    return distinct[0] if distinct else None


def _signals(d: Description, j_index: dict, mv_of: dict, int_appr: np.ndarray) -> tuple:
    """The actions (stages) of every junction, the STAGE_SETS entry they are, and the signals'
    timing: one transition time, one minimum green, each junction's fixed-time program."""
    n_int = len(d.junctions)
    names = _same({s.id: tuple(st.name for st in s.stages) for s in d.signals}, "signals", "stage names")
    stage_mv = np.zeros((n_int, len(names or ()), 12), np.bool_)
    programs = [None] * n_int
    for k, s in enumerate(d.signals):
        if len(s.junctions) != 1:
            _refuse(f"signals[{k}] {s.id!r}.junctions", "one junction per signal for now "
                                                        f"(got {len(s.junctions)})")
        i = j_index[s.junctions[0]]
        for act, st in enumerate(s.stages):
            for c in st.green + st.permissive:
                a, turn = mv_of[c]
                stage_mv[i, act, 3 * (a % 4) + turn] = True
        if any(t.kept_green for t in s.transitions):
            _refuse(f"signals[{k}] {s.id!r}.transitions", "links kept green through a transition come next")
        if len(s.transitions) != len(s.stages) * (len(s.stages) - 1):
            _refuse(f"signals[{k}] {s.id!r}.transitions", "a transition between every two stages, for now")
        if s.program is not None:
            programs[i] = {"order": list(s.program.order), "green_s": list(s.program.green_s),
                           "offset_s": s.program.offset_s}
    setup = _same({f"{s.id} {t.source} → {t.target}": t.time_s for s in d.signals for t in s.transitions}, "signals",
                  "transition times")
    min_green = _same({f"{s.id} {st.name}": st.min_green_s for s in d.signals for st in s.stages}, "signals",
                      "minimum greens")
    stages = "custom"
    for key, table in STAGE_SETS.items():
        if names == tuple(n for n, _, _ in table) and np.array_equal(stage_tables(int_appr, key)["stage_mv"], stage_mv):
            stages = key
    return names or (), stage_mv, stages, {"setup_time_s": setup, "min_green_s": min_green, "programs": programs}


def _demand(d: Description, mv_of: dict) -> dict:
    """One entry rate and one pair of turn shares, as the scenario's ``q``, ``turn_left`` and ``turn_right``."""
    q = _same({f"sources[{k}]": s.rate_veh_h for k, s in enumerate(d.sources)}, "sources", "rates")
    shares = {}
    for r in d.routing.turn_ratios:
        by_turn = [0.0, 0.0, 0.0]
        for c, share in r.shares:
            by_turn[mv_of[c][1]] += share
        shares[f"edge {r.edge!r}"] = (by_turn[LEFT], by_turn[2])
    approaches = {a for a, _ in mv_of.values()}
    if len(shares) not in (0, len(approaches)):
        _refuse("routing.turn_ratios", f"turn ratios on every approach or none, for now (got {len(shares)} of "
                                       f"{len(approaches)})")
    left, right = _same(shares, "routing.turn_ratios", "turn shares") or (0.0, 0.0)
    return {"q": q, "turn_left": left, "turn_right": right}


def runnable(d: Description) -> dict:
    """Whether today's kernels run ``d`` (a checked description): ``{"runs": True, "lanes": …,
    "cells": …}``, or ``{"runs": False, "field": …, "limit": …}`` naming the element and the limit."""
    try:
        c = compile_description(d)
    except UnsupportedNetwork as err:
        return {"runs": False, "field": err.field, "limit": err.message}
    return {"runs": True, "lanes": int(c.arrays.lane_len.shape[0]), "cells": int(c.arrays.cell_link.shape[0]),
            "stages": c.stages}
