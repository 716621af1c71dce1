"""CA lanes cut from a network description (:mod:`core.network.compiler`): each a chain of edge
lanes joined by straight connections, from a source (or from inside a junction) to a sink (or to
inside a junction). Where a new way of laying lanes over a description goes."""

from __future__ import annotations

from dataclasses import dataclass

from core.network.description import Description
from core.network.validate import unsupported


@dataclass
class Chain:
    """A CA lane while it is compiled: the junction cells it starts with (``lead``: a lane that
    starts inside a junction), then per edge ``(edge, its straight connection or None, the
    junction cells after it)``; ``entry``: its network entry (-1: none)."""

    where: str
    entry: int
    lead: tuple
    segs: list


def nested(paths: list, where: str, what: str, suffix: bool = False) -> tuple:
    """The longest of ``paths`` (junction cell ids), each of which must be a prefix of it (a
    suffix, with ``suffix``): the cells a lane that ends (starts) inside a junction crosses there."""
    longest = max(paths, key=len)
    for p in paths:
        if tuple(longest[len(longest) - len(p):] if suffix else longest[:len(p)]) != tuple(p):
            unsupported(where, f"{what} whose paths are not nested (each a {'suffix' if suffix else 'prefix'} of the "
                           "longest): the kernels run a lane on one path through the junction")
    return tuple(longest)


def lane_chains(d: Description, lanes: dict, e_name: dict) -> list:
    """The CA lanes (module docstring): from each source along the straight connections; a lane
    with no straight connection at a junction ends inside it, on the cells its turns cross (a
    T's stem: every vehicle turns there); an edge that only turns reach starts a lane inside
    its junction, on the cells the turns into it cross. Entries first (lane ``l`` = entry
    ``l``), then the lanes that start inside a junction."""
    out_of, into = {}, {}
    for k, c in enumerate(d.connections):
        if c.direction in out_of.get(c.from_lane, {}):
            unsupported(f"connections[{k}] {c.id!r}", f"a second {c.direction} movement from lane {c.from_lane!r}: one "
                                                  "per direction and lane for now")
        out_of.setdefault(c.from_lane, {})[c.direction] = c
        into.setdefault(c.to_lane, []).append(c)
    sinks = {s.lane for s in d.sinks if s.position is None}
    seen = {}

    def follow(edge, owner):
        segs = []
        while True:
            if edge.id in seen:
                unsupported(e_name[edge.id], f"on two lanes' straight paths ({seen[edge.id]} and {owner}) or on a loop: "
                                         "the kernels run lanes from the border to the border")
            seen[edge.id] = owner
            if len(edge.lanes) > 2 or (len(edge.lanes) == 2 and (edge.lanes[1].start == 0 or edge.target is None)):
                unsupported(f"{e_name[edge.id]}.lanes", "one lane, or one lane and a left-turn pocket before a junction, "
                                                    "for now (multi-lane edges come next)")
            if edge.target is None:
                if f"{edge.id}_0" not in sinks:
                    unsupported(e_name[edge.id], "leaves the network without a sink at the end of its lane 0")
                segs.append((edge, None, ()))
                return segs
            turns = out_of.get(f"{edge.id}_0", {})
            straight = turns.get("straight")
            if straight is None:
                if not turns:
                    unsupported(e_name[edge.id], f"lane 0 has no connection at junction {edge.target!r}")
                segs.append((edge, None, nested([c.path for c in turns.values()], e_name[edge.id],
                                                 f"lane 0 ends at junction {edge.target!r} with turns")))
                return segs
            segs.append((edge, straight, tuple(straight.path)))
            edge = lanes[straight.to_lane][0]

    chains = []
    for k, src in enumerate(d.sources):
        edge, n = lanes[src.lane]
        if n != 0 or src.position != 0 or edge.source is not None:
            unsupported(f"sources[{k}]", "a source enters at cell 0 of lane 0 of an edge from the border")
        chains.append(Chain(f"sources[{k}]", k, (), follow(edge, f"sources[{k}]")))
    for e in d.edges:                             # the lanes that start inside a junction (their chains run on,
        turns_in = into.get(f"{e.id}_0", [])      # through later edges: all of them first, then what none reached)
        if e.id not in seen and e.source is not None and turns_in and all(c.direction != "straight"
                                                                         for c in turns_in):
            lead = nested([c.path for c in turns_in], e_name[e.id], "reached by turns", suffix=True)
            chains.append(Chain(e_name[e.id], -1, lead, follow(e, e_name[e.id])))
    for e in d.edges:
        if e.id not in seen:
            unsupported(e_name[e.id], "on no lane from a source: every edge lies on a source's straight path or "
                                  "leaves a junction that only turns reach")
    return chains
