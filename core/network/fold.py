"""Nodes that only join roads, folded away before the compiler (:func:`fold`).

A real network's file has many junctions that are no junctions: a node where a road changes its
shape or its name, two edges meeting end to end. Compiled as they are, each would be an
intersection of the kernels (one never-switched stage, a junction cell) and would cut the
agents' view of an approach (an approach is the chain of links back to the upstream junction).
:func:`fold` joins every such node's edges into one: a junction is folded when no signal controls
it, it is no all-way stop (whose rule stops every vehicle), and every connection through it is a
pass-through (of any direction but a U-turn: a bend may be named a turn) from a single-lane edge
to a single-lane edge that no other connection enters or leaves, and no two of them share a
cell. The folded edge keeps the incoming edge's id,
runs from its start to the outgoing edge's end, and has the cells of both and of the
connection's path; what named the outgoing edge (connections on, sources, sinks, turn ratios,
routes) names the folded one, positions shifted by the cells before it.
"""

from __future__ import annotations

from dataclasses import replace

from core.network.description import Description, Edge, Lane, Routing, lane_id

FOLD_KINDS = ("priority", "unregulated", "right_before_left")   # a pass-through gives way to nobody there


def fold(d: Description) -> tuple:
    """``d`` with every node that only joins roads folded away (module docstring), and the ids
    of the folded junctions, in the order they were folded."""
    folded = []
    while True:
        j = next((j for j in d.junctions if _foldable(d, j)), None)
        if j is None:
            return d, tuple(folded)
        d = _fold_one(d, j.id)
        folded.append(j.id)


def _foldable(d: Description, j) -> bool:
    if j.kind not in FOLD_KINDS or any(j.id in s.junctions for s in d.signals):
        return False
    conns = [c for c in d.connections if c.junction == j.id]
    ins = [e for e in d.edges if e.target == j.id]
    outs = [e for e in d.edges if e.source == j.id]
    if not conns or not (len(conns) == len(ins) == len(outs)):
        return False
    if any(len(e.lanes) != 1 or e.lanes[0].start != 0 for e in ins + outs):
        return False
    if any(c.direction == "uturn" for c in conns):   # a bend may be named a turn: it is the only way on
        return False
    starts = {c.from_lane for c in conns}
    ends = {c.to_lane for c in conns}
    cells = [cell for c in conns for cell in c.path]
    return (len(starts) == len(ends) == len(conns) and len(set(cells)) == len(cells)
            and starts == {lane_id(e.id, 0) for e in ins} and ends == {lane_id(e.id, 0) for e in outs})


def _fold_one(d: Description, junction: str) -> Description:
    lane_of = {lane_id(e.id, 0): e for e in d.edges}
    through = [c for c in d.connections if c.junction == junction]
    renamed, shift, gone_edges = {}, {}, set()       # old lane → new lane, old lane → cells before it
    new_edges = {}
    for c in through:
        e, f = lane_of[c.from_lane], lane_of[c.to_lane]
        offset = e.cells + len(c.path)
        shape = tuple(e.shape) + tuple(p for k, p in enumerate(f.shape) if k or not e.shape or p != e.shape[-1])
        speed = e.speed if e.speed == f.speed else None if e.speed is None or f.speed is None else min(e.speed, f.speed)
        new_edges[e.id] = Edge(e.id, e.source, f.target, offset + f.cells, (Lane(),), speed, shape)
        renamed[c.to_lane] = c.from_lane
        shift[c.to_lane] = offset
        gone_edges.add(f.id)
    edge_id = {lane_of[old].id: lane_of[new].id for old, new in renamed.items()}
    out_edges = tuple(new_edges.get(e.id, e) for e in d.edges if e.id not in gone_edges)
    ids = {c.id for c in through}
    connections = tuple(replace(c, from_lane=renamed.get(c.from_lane, c.from_lane),
                                to_lane=renamed.get(c.to_lane, c.to_lane))
                        for c in d.connections if c.id not in ids)
    sources = tuple(replace(s, lane=renamed.get(s.lane, s.lane), position=s.position + shift.get(s.lane, 0))
                    for s in d.sources)
    sinks = tuple(replace(s, lane=renamed.get(s.lane, s.lane),
                          position=None if s.position is None else s.position + shift.get(s.lane, 0))
                  for s in d.sinks)
    ratios = tuple(replace(r, edge=edge_id.get(r.edge, r.edge)) for r in d.routing.turn_ratios
                   if not any(c in ids for c, _ in r.shares))
    routes = tuple(replace(r, edges=tuple(x for x in r.edges if x not in gone_edges)) for r in d.routing.routes)
    return replace(d, junctions=tuple(j for j in d.junctions if j.id != junction), edges=out_edges,
                   connections=connections, sources=sources, sinks=sinks,
                   routing=Routing(turn_ratios=ratios, routes=routes))
