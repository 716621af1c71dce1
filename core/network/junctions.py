"""Each junction's own right of way as the kernels read it (:mod:`core.network.compiler`;
:func:`right_of_way`: the foes and the rank the CA's gap rule reads, ``kind_conflict`` and
``kind_rank``), from its connections' paths of cells (any number, any shape) and its yields. A
new junction kind starts here."""

from __future__ import annotations

import numpy as np

from core.network.validate import unsupported


def right_of_way(yields: tuple, where: str, mine: dict, mv_of: dict, cells_of: dict, n_mv: int) -> tuple:
    """An intersection's right of way as the kernels read it (a junction, or a signal's joined
    junctions), over its movements ``mine``
    (connection id → movement μ = 3 k + τ, junction-local; ``n_mv`` the tables' width):
    ``conflict[μ, ν]`` (foes: their paths, ``cells_of``, share a cell, from different
    approaches) and ``rank[μ]``, an order in which every foe that gives way (``yields``) comes
    after the one it gives way to. Between two foes exactly one gives way (the gap rule orders
    every pair); the order is the paper's box's (straight, then right, then left gives way;
    then by approach) wherever the yields leave it free, so the paper's grid keeps its ranks."""
    default = _default_rank(n_mv)
    n = n_mv
    conflict = np.zeros((n, n), np.bool_)
    for x, mu in mine.items():
        for y, nu in mine.items():
            conflict[mu, nu] = mv_of[x][0] != mv_of[y][0] and bool(cells_of[x] & cells_of[y])
    after = {mu: set() for mu in range(n)}        # μ → the movements that give way to it
    ways = set()
    for y in yields:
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


def _default_rank(n_mv: int) -> np.ndarray:
    """The paper's box's priority among foes over ``n_mv`` movements μ = 3 k + τ: straight, then
    right, then left gives way, ties by approach column (:func:`core.network.compass.four_leg_priority`
    on the grid)."""
    rank_of_turn = (0, 2, 1)
    order = sorted(range(n_mv), key=lambda mu: (rank_of_turn[mu % 3], mu // 3))
    rank = np.zeros(n_mv, np.int32)
    rank[order] = np.arange(n_mv)
    return rank
