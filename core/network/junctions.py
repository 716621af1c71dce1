"""Each junction as today's kernels read it (:mod:`core.network.compiler`): where its cells lie in
the paper's 2 × 2 box (:func:`box_cells`) and its own right of way (:func:`right_of_way`: the
foes and the rank the CA's gap rule reads, ``kind_conflict`` and ``kind_rank``). A new junction
shape or kind starts here."""

from __future__ import annotations

import numpy as np

from core.network.compass import four_leg_priority, movement_paths
from core.network.description import Description
from core.network.validate import unsupported

BOX = len(movement_paths()[0])  # cells a straight movement crosses in the box: the box's side


def box_cells(d: Description, j_index: dict, lanes: dict, appr_of: dict, paths: list) -> dict:
    """Each junction cell's place in the paper's 2 × 2 box (0 NW, 1 NE, 2 SW, 3 SE), read from the
    straight connections: the straight path of the approach heading ``d`` crosses the box cells
    ``movement_paths()[3 d]``, so a junction may list its cells in any order."""
    place = {}
    for k, c in enumerate(d.connections):
        if c.direction != "straight" or lanes[c.from_lane][1] != 0:
            continue
        want = paths[3 * (appr_of[lanes[c.from_lane][0].id] % 4)]
        if len(c.path) != len(want):
            unsupported(f"connections[{k}] {c.id!r}.path", f"a straight movement crosses {len(want)} cells of the "
                                                       f"paper's box (got {len(c.path)})")
        for cell, box in zip(c.path, want):
            if place.setdefault(cell, box) != box:
                unsupported(f"connections[{k}] {c.id!r}.path", f"cell {cell!r} lies on two straight paths at places "
                                                           "the paper's box does not have")
    out = {}
    for k, j in enumerate(d.junctions):
        boxes = sorted(place.get(c.id, -1) for c in j.cells)
        if boxes != list(range(BOX * BOX)):
            unsupported(f"junctions[{k}] {j.id!r}.cells", "its straight paths do not cross its cells as the paper's "
                                                       "2 × 2 box (each cell on one north–south and one west–east path)")
        for c in j.cells:
            out[c.id] = (j_index[j.id], place[c.id])
    return out


def right_of_way(j, where: str, mine: dict, mv_of: dict, paths: list) -> tuple:
    """A junction's right of way as the kernels read it: ``conflict[μ, ν]`` (foes: their paths
    share a cell, from different approaches) and ``rank[μ]``, an order in which every foe that
    gives way (``yields``) comes after the one it gives way to. Between two foes exactly one
    gives way (the gap rule orders every pair); the order is the paper's box's (straight, then
    right, then left gives way) wherever the yields leave it free, so the paper's grid keeps its
    ranks."""
    default = four_leg_priority()[1]
    n = len(default)
    conflict = np.zeros((n, n), np.bool_)
    for x, mu in mine.items():
        for y, nu in mine.items():
            conflict[mu, nu] = mv_of[x][0] != mv_of[y][0] and bool(set(paths[mu]) & set(paths[nu]))
    after = {mu: set() for mu in range(n)}        # μ → the movements that give way to it
    ways = set()
    for y in j.yields:
        after[mine[y.to]].add(mine[y.connection])
        ways.add((mine[y.connection], mine[y.to]))
    for mu in range(n):
        for nu in range(mu + 1, n):
            if conflict[mu, nu] and (mu, nu) not in ways and (nu, mu) not in ways:
                names = {m: c for c, m in mine.items()}
                unsupported(f"{where}.yields", f"foes {names[mu]!r} and {names[nu]!r}: neither gives way to the other "
                                           "(the kernels need one rule between every two foes)")
    indegree = {mu: 0 for mu in range(n)}
    for mu in after:
        for nu in after[mu]:
            indegree[nu] += 1
    order = []
    ready = sorted((mu for mu in range(n) if indegree[mu] == 0), key=lambda m: default[m])
    while ready:                                  # Kahn's order, ties by the paper's ranks
        mu = ready.pop(0)
        order.append(mu)
        for nu in after[mu]:
            indegree[nu] -= 1
            if indegree[nu] == 0:
                ready.append(nu)
        ready.sort(key=lambda m: default[m])
    rank = np.zeros(n, np.int32)
    rank[order] = np.arange(n)
    return conflict, rank
