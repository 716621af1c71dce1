"""Left-turn pockets (``Scenario.pocket_cells``; docs/model.md, "Turn pockets").

With ``pocket_cells`` = P > 0, each approach gets a second lane for its last P cells before the
stop line, on the inside of its lane: the *pocket*, for the vehicles that turn left there.

* Geometry: the pocket is a lane of its own, P pocket cells (a link of their own, beside the
  approach's last P link cells) followed by the approach's first two box cells, which it shares
  with the approach's lane. Its stop line is a stop line of its own (``line`` ids after the
  approaches': line ``n_approaches + a`` is approach ``a``'s pocket).
* Entering: a left-turning vehicle's merge cell on its approach is the lane cell beside the
  pocket's first cell (its *taper*, lane index ``stop − P``); standing there it moves sideways into the
  pocket's first cell at the end of the step, in place by position, if that cell is free
  (:func:`core.turns.hand_over`). While the pocket is full it waits at the taper and holds up
  the vehicles behind it (spill-back). Through and right-turning vehicles pass the pocket.
* Leaving: in the pocket the vehicle drives to its stop line and, on green for its left turn,
  through the box to its merge cell, the second box cell, where it joins the lane of its new
  direction as without pockets.
* The two stop lines of an approach lead into the same first box cell: the pocket yields to a
  straight or right-turning vehicle of its own approach that may go and is within
  ``turn_gap_cells`` of its line (straight and right go first at conflicts, ``kind_rank``), so
  the two never enter the box in the same step (:func:`core.stoplines.pocket_yields`); the gap rule
  orders the pocket's left turn against the other approaches' movements as any left turn
  (:func:`core.turns.pocket_fronts` finds the pockets' front vehicles for it).

This module builds the geometry (the stop-line tables: :func:`core.network.stages.line_stage_tables`);
the rules run in :mod:`core.turns` and :mod:`core.ca`. Without
pockets the stop-line tables are the identity (:func:`core.network.arrays.identity_lines`:
``int_lines`` = ``int_appr``, one line per approach), so the straight and shared-lane grids
are unchanged.
"""

from __future__ import annotations

import numpy as np

from core.network.arrays import LEFT, stop_distances
from core.network.compass import EASTBOUND, NORTHBOUND, SOUTHBOUND, WESTBOUND

# Drawing offset of a pocket from its lane, toward the inside of the street (right-hand traffic).
POCKET_OFFSET = {SOUTHBOUND: (0.5, 0.0), NORTHBOUND: (-0.5, 0.0), EASTBOUND: (0.0, -0.5), WESTBOUND: (0.0, 0.5)}


def add_pockets(arrays, cell_xy: np.ndarray, pocket_cells: int) -> tuple:
    """The grid's arrays (a :data:`core.network.NetArrays`) with a left-turn pocket of
    ``pocket_cells`` cells on every approach (module docstring): one pocket lane per approach
    after the grid's lanes, its cells after every other cell, its link after every other link."""
    P = int(pocket_cells)
    n_appr, n_lanes = len(arrays.appr_int), len(arrays.lane_len)
    n_cells, n_links = len(arrays.cell_link), len(arrays.link_lane)
    width = max(arrays.lane_cell.shape[1], P + 2)

    def grow(table, fill):
        out = np.full((n_lanes + n_appr, width), fill, table.dtype)
        out[:n_lanes, :table.shape[1]] = table
        return out

    lane_cell, lane_stop, lane_appr = grow(arrays.lane_cell, -1), grow(arrays.lane_stop, -1), grow(arrays.lane_appr, -1)
    cell_link = np.concatenate([arrays.cell_link, np.repeat(n_links + np.arange(n_appr, dtype=np.int32), P)])
    xy = np.concatenate([cell_xy, np.zeros((n_appr * P, 2), cell_xy.dtype)])
    for a in range(n_appr):
        lane, stop, d = arrays.appr_lane[a], arrays.appr_stop[a], arrays.appr_dir[a]
        pocket = n_lanes + a
        offset = POCKET_OFFSET[int(d)]
        for j in range(P):
            cell = n_cells + a * P + j
            lane_cell[pocket, j] = cell
            xy[cell] = xy[arrays.lane_cell[lane, stop - P + j]] + np.asarray(offset, xy.dtype)
        lane_cell[pocket, P:P + 2] = arrays.lane_cell[lane, stop:stop + 2]
        lane_stop[pocket, P] = n_appr + a
    mv_merge = arrays.mv_merge.copy()
    mv_merge[:, LEFT] = arrays.appr_stop - P  # the taper: the cell beside the pocket's first
    appr_lanes = arrays.appr_lane
    return arrays._replace(
        lane_cell=lane_cell, lane_stop=lane_stop, lane_appr=lane_appr, lane_stop_ahead=stop_distances(lane_stop),
        lane_len=np.concatenate([arrays.lane_len, np.full(n_appr, P + 2, np.int32)]),
        lane_apprs=np.concatenate([arrays.lane_apprs, np.full((n_appr, arrays.lane_apprs.shape[1]), -1, np.int32)]),
        lane_axis=np.concatenate([arrays.lane_axis, arrays.lane_axis[appr_lanes]]),
        lane_dir=np.concatenate([arrays.lane_dir, arrays.lane_dir[appr_lanes]]),
        lane_wrap=np.concatenate([arrays.lane_wrap, np.zeros(n_appr, np.bool_)]),
        cell_link=cell_link,
        link_lane=np.concatenate([arrays.link_lane, n_lanes + np.arange(n_appr, dtype=np.int32)]),
        link_entry=np.concatenate([arrays.link_entry, np.full(n_appr, -1, np.int32)]),
        mv_merge=mv_merge,
        appr_pocket=(n_lanes + np.arange(n_appr)).astype(np.int32),
        int_lines=np.concatenate([arrays.int_appr, np.where(arrays.int_appr >= 0, arrays.int_appr + n_appr, -1)],
                                  axis=1).astype(np.int32),
        line_dir=np.concatenate([arrays.appr_dir, arrays.appr_dir]),
        line_appr=np.concatenate([np.arange(n_appr, dtype=np.int32)] * 2),
    ), xy
