"""Nodes that only join roads, folded away before the compiler (:func:`fold`).

A real network's file has many junctions that are no junctions: a node where a road changes its
shape or its name, two edges meeting end to end. Compiled as they are, each would be an
intersection of the kernels (one never-switched stage, a junction cell) and would cut the
agents' view of an approach (an approach is the chain of links back to the upstream junction).
:func:`fold` joins every such node's edges into one: a junction is folded when no signal controls
it, it is no all-way stop (whose rule stops every vehicle), and every connection through it is a
pass-through (of any direction but a U-turn: a bend may be named a turn) from a single-lane edge
to a single-lane edge that no other connection enters or leaves, and no two of them share a
cell. Whether a node folds depends on its own connections and edges only, so every such node is
found in one pass and each run of them along a road is joined at once (linear in the size of
the network). The joined edge keeps the first edge's id, runs from its start to the last edge's
end, and has the cells of every edge and of every path between them; what named a later edge
(connections on, sources, sinks, turn ratios, routes) names the joined one, positions shifted by
the cells before it. A ring of such nodes with no other junction on it is left as it is.
"""

from __future__ import annotations

from dataclasses import replace

from core.network.description import Description, Edge, Lane, Routing, lane_id

FOLD_KINDS = ("priority", "unregulated", "right_before_left")   # a pass-through gives way to nobody there


def fold(d: Description) -> tuple:
    """``d`` with every node that only joins roads folded away (module docstring), and the ids
    of the folded junctions, in the order of ``d.junctions``."""
    at, ins, outs = {}, {}, {}
    for c in d.connections:
        at.setdefault(c.junction, []).append(c)
    for e in d.edges:
        ins.setdefault(e.target, []).append(e)
        outs.setdefault(e.source, []).append(e)
    signalled = {j for s in d.signals for j in s.junctions}
    nodes = [j.id for j in d.junctions if j.kind in FOLD_KINDS and j.id not in signalled
             and _passes_through(at.get(j.id, []), ins.get(j.id, []), outs.get(j.id, []))]
    if not nodes:
        return d, ()
    edges = {e.id: e for e in d.edges}
    lane_of = {lane_id(e.id, 0): e.id for e in d.edges}
    after, before = {}, {}                        # edge → (the next edge, the path between), and back
    for j in nodes:
        for c in at[j]:
            after[lane_of[c.from_lane]] = (lane_of[c.to_lane], len(c.path))
            before[lane_of[c.to_lane]] = lane_of[c.from_lane]
    joined, renamed, shift, gone = {}, {}, {}, set()   # first edge → the joined one; a later lane → first, offset
    for first in (e for e in after if e not in before):
        run, cells, ahead = [edges[first]], edges[first].cells, first
        while ahead in after:
            nxt, path = after[ahead]
            renamed[lane_id(nxt, 0)], shift[lane_id(nxt, 0)] = lane_id(first, 0), cells + path
            cells += path + edges[nxt].cells
            run.append(edges[nxt])
            gone.add(nxt)
            ahead = nxt
        joined[first] = _joined(run, cells)
    # a node on a ring of nodes only has no run through it (every edge there has one before it): it stays
    folded = {j for j in nodes if all(lane_of[c.from_lane] in joined or lane_of[c.from_lane] in gone for c in at[j])}
    through = {c.id for j in folded for c in at[j]}
    edge_of = {lane_of[old]: lane_of[new] for old, new in renamed.items()}
    return replace(
        d, junctions=tuple(j for j in d.junctions if j.id not in folded),
        edges=tuple(joined.get(e.id, e) for e in d.edges if e.id not in gone),
        connections=tuple(replace(c, from_lane=renamed.get(c.from_lane, c.from_lane),
                                  to_lane=renamed.get(c.to_lane, c.to_lane))
                          for c in d.connections if c.id not in through),
        sources=tuple(replace(s, lane=renamed.get(s.lane, s.lane), position=s.position + shift.get(s.lane, 0))
                      for s in d.sources),
        sinks=tuple(replace(s, lane=renamed.get(s.lane, s.lane),
                            position=None if s.position is None else s.position + shift.get(s.lane, 0))
                    for s in d.sinks),
        routing=Routing(turn_ratios=tuple(replace(r, edge=edge_of.get(r.edge, r.edge))
                                          for r in d.routing.turn_ratios if not any(c in through for c, _ in r.shares)),
                        routes=tuple(replace(r, edges=tuple(x for x in r.edges if x not in gone))
                                     for r in d.routing.routes)),
    ), tuple(j.id for j in d.junctions if j.id in folded)


def _passes_through(conns: list, ins: list, outs: list) -> bool:
    """Whether a junction's connections are pass-throughs only (module docstring)."""
    if not conns or not (len(conns) == len(ins) == len(outs)):
        return False
    if any(len(e.lanes) != 1 or e.lanes[0].start != 0 for e in ins + outs):
        return False
    if any(c.direction == "uturn" for c in conns):   # a bend may be named a turn: it is the only way on
        return False
    cells = [cell for c in conns for cell in c.path]
    starts, ends = {c.from_lane for c in conns}, {c.to_lane for c in conns}
    return (len(starts) == len(ends) == len(conns) and len(set(cells)) == len(cells)
            and starts == {lane_id(e.id, 0) for e in ins} and ends == {lane_id(e.id, 0) for e in outs})


def _joined(run: list, cells: int) -> Edge:
    """One edge for the edges of ``run``, end to end (``cells`` in all, paths between included)."""
    first, last = run[0], run[-1]
    shape = list(first.shape)
    for e in run[1:]:
        shape += [p for k, p in enumerate(e.shape) if k or not shape or tuple(p) != tuple(shape[-1])]
    speeds = {e.speed for e in run}
    speed = speeds.pop() if len(speeds) == 1 else (None if None in speeds else min(speeds))
    return Edge(first.id, first.source, last.target, cells, (Lane(),), speed, tuple(shape))
