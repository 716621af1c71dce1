"""The compass of the paper's grid: its four travel directions and the 2 × 2 box of its four-leg
junction (which box cells each direction and movement crosses, the direction after each turn).
Only the grid's builders read it (:mod:`core.network`, :mod:`core.network.stages`,
:mod:`core.network.pockets`); no kernel and no view should (issue 29)."""

from __future__ import annotations

import numpy as np

from core.network.arrays import LEFT, STRAIGHT

SOUTHBOUND, NORTHBOUND, EASTBOUND, WESTBOUND = 0, 1, 2, 3   # travel directions
AXIS_OF_DIRECTION = (0, 0, 1, 1)        # 0 = north–south (action NS), 1 = west–east (action WE)
# Box cells (index 2*row + col inside the box) crossed by each direction, in driving order.
BOX_PATH = ((0, 2), (3, 1), (2, 3), (1, 0))
# Direction after a turn (right-hand traffic): TURNED[d][τ].
TURNED = ((SOUTHBOUND, EASTBOUND, WESTBOUND), (NORTHBOUND, WESTBOUND, EASTBOUND),
          (EASTBOUND, NORTHBOUND, SOUTHBOUND), (WESTBOUND, SOUTHBOUND, NORTHBOUND))
# Index in its own lane's box path of a turn's merge cell, and that cell's index in the new lane's.
MERGE_AT = (-1, 1, 0)
JOIN_AT = (-1, 0, 1)


def movement_paths() -> list:
    """The box cells (0 NW, 1 NE, 2 SW, 3 SE) each movement μ = 3 d + τ crosses, in order."""
    paths = []
    for d in range(4):
        for turn in range(3):
            own = BOX_PATH[d]
            if turn == STRAIGHT:
                paths.append(tuple(own))
            elif turn == LEFT:
                paths.append((own[0], own[1], BOX_PATH[TURNED[d][LEFT]][1]))
            else:
                paths.append((own[0],))
    return paths


def four_leg_priority() -> tuple:
    """The four-leg box's movement × movement tables: ``conflict[μ, ν]``, True if the
    movements come from different approaches and their box paths share a cell, and
    ``rank[μ]``, their priority at a conflict (0 highest): straight, then right, then left
    gives way, ties by direction; ``yield[μ, ν]`` (μ gives way to its foe ν: ν ranks higher);
    no stop sign."""
    paths = [set(p) for p in movement_paths()]
    n = len(paths)
    conflict = np.zeros((n, n), np.bool_)
    for mu in range(n):
        for nu in range(n):
            conflict[mu, nu] = mu // 3 != nu // 3 and bool(paths[mu] & paths[nu])
    rank_of_turn = (0, 2, 1)  # straight, then right, then left yields
    order = sorted(range(n), key=lambda mu: (rank_of_turn[mu % 3], mu // 3))
    rank = np.zeros(n, np.int32)
    rank[order] = np.arange(n)
    return conflict, rank, conflict & (rank[None, :] < rank[:, None]), np.bool_(False)


def movement_ids(arrays) -> dict:
    """The movement numbering as the tables the kernels read: movement μ = 3 k + τ of the
    approach in column k of its junction's ``int_appr`` row (on the grid k = d, so μ = 3 d + τ),
    per stop line and turn (``line_mv``), per lane the movement that keeps it through the
    junction of its first stop line (``lane_mv``; the same at every junction on the grid), per movement its turn
    (``mv_turn``)."""
    int_appr = np.asarray(arrays.int_appr)
    col = np.zeros(len(arrays.appr_int), np.int64)
    for i in range(int_appr.shape[0]):
        for k, a in enumerate(int_appr[i]):
            if a >= 0:
                col[a] = k
    line_col = col[np.asarray(arrays.line_appr, np.int64)]
    lane_col = np.zeros(len(arrays.lane_len), np.int64)
    lane_stop = np.asarray(arrays.lane_stop)
    for lane in range(lane_stop.shape[0]):          # the lane's first stop line (a pocket's: its own line)
        lines = lane_stop[lane][lane_stop[lane] >= 0]
        if len(lines):
            lane_col[lane] = col[int(arrays.line_appr[lines[0]])]
    return {"line_mv": (3 * line_col[:, None] + np.arange(3)[None, :]).astype(np.int8),
            "lane_mv": (3 * lane_col).astype(np.int8),
            "mv_turn": (np.arange(3 * max(int_appr.shape[1], 4)) % 3).astype(np.int8)}
