"""Drawing data of a network, computed once from its arrays (issue 29, item 6): what the views
draw, so that no view computes geometry from travel directions of its own.

* :func:`stop_cells` — per approach, the cell just before its stop line;
* :func:`junction_cells`, :func:`junction_centres` — per intersection, its cells and their centre;
* :func:`glyph_room` — per intersection, the free block north-east of it (where its glyph goes);
* :func:`signal_heads` — one head per movement some stage of its intersection shows green:
  where it stands (beside its approach's stop line, on the side of the road away from the
  oncoming traffic, from the road outwards left turn, straight, right turn) and which way its
  arrow points (the travel at the stop line, then after the movement).

Every vector is derived from cell positions (``Network.cell_xy``: x east, y south, in cells), so
the same functions serve any network whose cells have positions.
"""

from __future__ import annotations

import numpy as np

from core.network.arrays import LEFT, RIGHT, STRAIGHT

HEAD_ORDER = (LEFT, STRAIGHT, RIGHT)     # the heads of an approach, from the road outwards


def _unit(v: np.ndarray) -> np.ndarray:
    n = np.linalg.norm(v, axis=-1, keepdims=True)
    return np.divide(v, n, out=np.zeros_like(v), where=n > 0)


def stop_cells(net) -> np.ndarray:
    """[approach] the global id of the cell just before its stop line."""
    a = net.arrays
    return a.lane_cell[a.appr_lane, a.appr_stop - 1].astype(np.int64)


def junction_cells(net) -> list:
    """[intersection] the global ids of its cells (the grid's box: four)."""
    return [[int(c) for c in row if c >= 0] for row in np.asarray(net.arrays.int_box)]


def junction_centres(net) -> np.ndarray:
    """[intersection, 2] the centre of its cells (cell centres: + 0.5)."""
    cells = junction_cells(net)
    if not cells:
        return np.zeros((0, 2))
    return np.array([net.cell_xy[c].astype(np.float64).mean(axis=0) for c in cells]).reshape(-1, 2) + 0.5


def _lane_heading(net, lane: int, k: int) -> np.ndarray:
    """The unit vector of travel on ``lane`` from its cell ``k`` to the next."""
    cells = net.arrays.lane_cell[lane]
    return _unit(net.cell_xy[cells[k + 1]].astype(np.float64) - net.cell_xy[cells[k]])


def signal_heads(net) -> dict:
    """The signal heads, in approach order and, per approach, from the road outwards:
    ``intersection``, ``approach``, ``movement`` (μ, as ``stage_mv`` numbers them), ``turn``
    (τ), ``rank`` (0 nearest the road), ``cell`` (the stop line's cell, :func:`stop_cells`),
    and unit vectors [head, 2]: ``outward`` (from the road to the heads: the right of travel),
    ``travel`` (at the stop line) and ``exit`` (after the movement)."""
    a = net.arrays
    stage_mv = np.asarray(a.stage_mv, bool)
    cells = stop_cells(net)
    rows, vectors = [], []
    for appr, cell in enumerate(cells):
        i = int(a.appr_int[appr])
        travel = _lane_heading(net, int(a.appr_lane[appr]), int(a.appr_stop[appr]) - 2)
        outward = np.array([-travel[1], travel[0]])           # the right of travel (x east, y south)
        for rank, turn in enumerate(HEAD_ORDER):
            mu = int(a.line_mv[appr, turn])
            if stage_mv[i, :, mu].any():
                exit_ = _lane_heading(net, int(a.mv_lane[appr, turn]), 0)
                rows.append((i, appr, mu, turn, rank, int(cell)))
                vectors.append(np.concatenate([outward, travel, exit_]))
    table = np.array(rows, np.int64).reshape(-1, 6)
    vec = np.array(vectors, np.float64).reshape(-1, 6)
    return {"intersection": table[:, 0], "approach": table[:, 1], "movement": table[:, 2], "turn": table[:, 3],
            "rank": table[:, 4], "cell": table[:, 5], "outward": vec[:, 0:2], "travel": vec[:, 2:4],
            "exit": vec[:, 4:6]}


def glyph_room(net) -> np.ndarray:
    """[intersection, 2] the free block north-east of its cells, in cells: the lengths of the
    links leaving it eastwards and northwards (straight on; the nearest headings), where a view
    draws the intersection's glyph. ``Network.link_cells`` where no link leaves that way."""
    a = net.arrays
    n_int = int(a.int_box.shape[0])
    room = np.full((n_int, 2), float(net.link_cells))
    if n_int == 0:
        return room
    link_len = np.bincount(a.cell_link[a.cell_link >= 0], minlength=len(a.link_lane))
    best = np.full((n_int, 2), -np.inf)
    for appr in range(len(a.appr_int)):
        i, first = int(a.appr_int[appr]), int(a.mv_exit[appr, STRAIGHT])
        n = int(link_len[a.cell_link[first]])
        heading = _unit(net.cell_xy[first + n - 1].astype(np.float64) - net.cell_xy[first]) if n > 1 else None
        if heading is None:
            continue
        for k, want in enumerate(((1.0, 0.0), (0.0, -1.0))):        # east, north (y runs south)
            score = float(heading @ np.array(want))
            if score > 0.7 and score > best[i, k]:
                best[i, k], room[i, k] = score, float(n)
    return room
