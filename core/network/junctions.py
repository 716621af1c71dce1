"""Each junction's own right of way as the kernels read it (:mod:`core.network.compiler`;
:func:`right_of_way`: the foes, the yields and the order the CA's gap rule reads,
``kind_conflict``, ``kind_yield``, ``kind_rank``, ``kind_stop``), from its connections' paths of
cells (any number, any shape) and its yields: given in the description (signal, priority,
unregulated), or by the kind's rule (:func:`rule_yields`: right before left, all-way stop). A new
junction kind starts here."""

from __future__ import annotations

import numpy as np

from core.network.arrays import LEFT, RIGHT
from core.network.validate import unsupported

# Junction kinds whose yields are a rule of the kind, not data: who comes from the right goes first
# (at an all-way stop, among vehicles that stopped at the same second: docs/model.md).
RULE_KINDS = ("right_before_left", "all_way_stop")
OPPOSITE_DEG = 30.0   # two approaches within this of head-on are opposite: neither is the other's right


def right_of_way(pairs, where: str, mine: dict, mv_of: dict, cells_of: dict, n_mv: int, stop: bool = False) -> tuple:
    """An intersection's right of way as the kernels read it (a junction, or a signal's joined
    junctions), over its movements ``mine``
    (connection id → movement μ = 3 k + τ, junction-local; ``n_mv`` the tables' width):
    ``conflict[μ, ν]`` (foes: their paths, ``cells_of``, share a cell, from different
    approaches), ``yld[μ, ν]`` (μ gives way to its foe ν: the ``pairs`` (connection, to)),
    ``rank[μ]``, the order the gap rule takes the movements in, and ``stop`` (all-way stop).
    Between two foes exactly one gives way (the gap rule orders every pair). The order puts
    every movement after the ones it gives way to; where the yields leave it free, and to break
    a cycle of them (right before left with every arm taken), it is the paper's box's (straight,
    then right, then left; then by approach), so the paper's grid keeps its ranks."""
    default = _default_rank(n_mv)
    n = n_mv
    conflict = np.zeros((n, n), np.bool_)
    for x, mu in mine.items():
        for y, nu in mine.items():
            conflict[mu, nu] = mv_of[x][0] != mv_of[y][0] and bool(cells_of[x] & cells_of[y])
    yld = np.zeros((n, n), np.bool_)
    for x, y in pairs:
        yld[mine[x], mine[y]] = True
    for mu in range(n):
        for nu in range(mu + 1, n):
            if conflict[mu, nu] and not yld[mu, nu] and not yld[nu, mu]:
                names = {m: c for c, m in mine.items()}
                unsupported(f"{where}.yields", f"foes {names[mu]!r} and {names[nu]!r}: neither gives way to the other "
                                           "(the kernels need one rule between every two foes)")
    left = set(range(n))
    order = []
    while left:                                   # Kahn's order, ties (and cycles) by the paper's ranks
        ready = [mu for mu in left if not any(yld[mu, nu] for nu in left)] or list(left)
        mu = min(ready, key=lambda m: default[m])
        order.append(mu)
        left.remove(mu)
    rank = np.zeros(n, np.int32)
    rank[order] = np.arange(n)
    return conflict, rank, yld, np.bool_(stop)


def rule_yields(drive: str, mine: dict, mv_of: dict, cells_of: dict, heading: dict) -> list:
    """The yields of a right-before-left junction (and of an all-way stop's vehicles that
    stopped together), as (connection, to) pairs for every two foes: a connection gives way to
    a foe coming from its right (its left under left-hand traffic), judged by the approaches'
    headings (``heading``: approach → unit vector of its last stretch, x east, y south); between
    approaches that meet head-on (within :data:`OPPOSITE_DEG`) the turn across the other's way
    (the far-side turn) gives way, and otherwise the paper's order decides."""
    far = LEFT if drive == "right" else RIGHT
    default = _default_rank(max(mine.values(), default=0) + 3)
    names = sorted(mine, key=lambda c: mine[c])
    pairs = []
    for i, x in enumerate(names):
        for y in names[i + 1:]:
            (a, tx), (b, ty) = mv_of[x], mv_of[y]
            if a == b or not cells_of[x] & cells_of[y]:
                continue
            side = _side(heading[a], heading[b]) * (1 if drive == "right" else -1)
            if side == 0:
                if (tx == far) != (ty == far):
                    side = 1 if tx == far else -1
                else:
                    side = 1 if default[mine[x]] > default[mine[y]] else -1
            pairs.append((x, y) if side > 0 else (y, x))
    return pairs


def _side(ha, hb) -> int:
    """+1 if vehicles of heading ``hb`` come from the right of one of heading ``ha`` (y south),
    -1 from its left, 0 head-on or alongside."""
    cross = hb[0] * ha[1] - hb[1] * ha[0]
    dot = ha[0] * hb[0] + ha[1] * hb[1]
    if dot < -np.cos(np.radians(OPPOSITE_DEG)) or abs(cross) < 1e-9:
        return 0
    return 1 if cross > 0 else -1


def _default_rank(n_mv: int) -> np.ndarray:
    """The paper's box's priority among foes over ``n_mv`` movements μ = 3 k + τ: straight, then
    right, then left gives way, ties by approach column (:func:`core.network.compass.four_leg_priority`
    on the grid)."""
    rank_of_turn = (0, 2, 1)
    order = sorted(range(n_mv), key=lambda mu: (rank_of_turn[mu % 3], mu // 3))
    rank = np.zeros(n_mv, np.int32)
    rank[order] = np.arange(n_mv)
    return rank
