"""The road network (SPEC §1): lanes, cells, links, boxes and approaches. This module holds the
container (:class:`Network`) and the builder of the paper's grid; its arrays and their encoding
are :mod:`core.network.arrays`, the grid's compass :mod:`core.network.compass`, the stage tables
:mod:`core.network.stages`, the pockets :mod:`core.network.pockets`, the views' drawing data
:mod:`core.network.drawing`, and the network description (issue 29) :mod:`core.network.description`.

The network is a grid of ``rows`` west–east streets and ``cols`` north–south streets, each
two-way with one lane per direction. Every directed lane runs straight through the grid:

    entry link | box | link | box | ... | box | exit link        (links: ``link_cells`` each)

An intersection is a 2 × 2 box of cells. Each box cell is the conflict point of one
north–south lane and one west–east lane and is *shared* by both: both lanes' paths point at
the same global cell, so one occupancy array serves every lane and a crossing conflict is an
ordinary occupied cell. Right-hand traffic fixes which box cells each direction uses::

        NW(0) NE(1)        southbound: NW -> SW     northbound: SE -> NE
        SW(2) SE(3)        eastbound:  SW -> SE     westbound:  NE -> NW

Everything the kernels need is in :class:`NetArrays` (plain arrays, no objects). Ids:

* lane ``l`` = network entry ``l``: southbound of column c is ``c``, northbound ``cols + c``,
  eastbound of row r ``2 cols + r``, westbound ``2 cols + rows + r``;
* intersection ``i = r * cols + c`` (row 0 is the north edge, column 0 the west edge);
* approach ``a = 4 i + d`` with ``d`` the travel direction of its lane (0 southbound, i.e.
  the north approach; 1 northbound; 2 eastbound; 3 westbound); axis 0 is NS, 1 is WE;
* global cell ids: the non-box cells lane by lane, then the 4 box cells of each intersection.

Turning movements (docs/model.md, "Turning movements"): a vehicle of approach ``a`` makes turn
``τ`` (0 straight, 1 left, 2 right) at ``a``'s intersection; its *movement* is ``μ = 3 d + τ``
with ``d`` the approach's direction. A turning vehicle leaves its lane for the lane of its new
direction at the one box cell the two lanes share (its *merge* cell): a left turn at the second
box cell of its own lane, which is the first of the new lane; a right turn at the first box
cell of its own lane, the second of the new lane. So a left turn crosses three box cells (the
third is the opposing stream's), a right turn one, a straight movement two.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

# The package's names (``from core.network import …`` since the first round): the kernels' arrays
# and encoding (arrays), the grid's compass (compass), the stage tables (stages), the pockets
# (pockets); this module holds the container and the grid's builder.
from core.network.arrays import (  # noqa: F401
    ACTION_NAMES,
    ALL_TURNS,
    LEFT,
    N_MOVEMENTS,
    NO_MERGE,
    NO_STOP,
    RIGHT,
    STRAIGHT,
    TURN_NAMES,
    NetArrays,
    identity_lines,
    stop_distances,
)
from core.network.compass import (  # noqa: F401
    AXIS_OF_DIRECTION,
    BOX_PATH,
    EASTBOUND,
    JOIN_AT,
    MERGE_AT,
    NORTHBOUND,
    SOUTHBOUND,
    TURNED,
    WESTBOUND,
    movement_paths,
)
from core.network.pockets import add_pockets
from core.network.stages import STAGE_SETS, line_stage_tables, plain_greens, stage_tables  # noqa: F401


@dataclass(frozen=True)
class Network:
    """A built road network: sizes plus the kernel arrays and drawing coordinates."""

    rows: int
    cols: int
    link_cells: int
    arrays: NetArrays
    cell_xy: np.ndarray  # [cell, 2] drawing coordinates in cells (x east, y south)
    action_names: tuple = ACTION_NAMES  # name of each action index
    stages: str = "two-phase"           # the stage set (STAGE_SETS) the actions are

    @property
    def max_actions(self) -> int:
        """The most actions any intersection has (the width of per-action arrays)."""
        return int(self.arrays.act_appr.shape[1])

    @property
    def n_lanes(self) -> int:
        return int(self.arrays.lane_len.shape[0])

    @property
    def n_cells(self) -> int:
        return int(self.arrays.cell_link.shape[0])

    @property
    def n_intersections(self) -> int:
        return int(self.arrays.int_box.shape[0])

    @property
    def n_links(self) -> int:
        return int(self.arrays.link_lane.shape[0])

    @property
    def n_entries(self) -> int:
        """Network entries: every lane but the pockets'."""
        return self.n_lanes - int((self.arrays.appr_pocket >= 0).sum())

    @property
    def pocket_cells(self) -> int:
        """Cells of each left-turn pocket (0: none)."""
        pockets = self.arrays.appr_pocket
        return int(self.arrays.lane_len[pockets[0]] - 2) if len(pockets) and pockets[0] >= 0 else 0

    # ----------------------------------------------------------------------------------
    @classmethod
    def for_scenario(cls, scenario) -> "Network":
        """The network a :class:`core.config.Scenario` describes."""
        return cls.grid(*scenario.grid, scenario.link_cells, stages=scenario.stages,
                        pocket_cells=scenario.pocket_cells)

    @classmethod
    def grid(cls, rows: int, cols: int, link_cells: int = 40, stages: str = "two-phase",
             pocket_cells: int = 0) -> "Network":
        """The paper's network: ``rows`` × ``cols`` intersections, two-way streets; its
        intersections' actions are the stages of ``stages`` (:data:`STAGE_SETS`; the paper's
        two-phase NS / WE by default); with ``pocket_cells`` > 0, a left-turn pocket of that
        many cells on every approach (:mod:`core.network.pockets`)."""
        pitch = link_cells + 2
        width = (cols + 1) * link_cells + 2 * cols
        height = (rows + 1) * link_cells + 2 * rows

        # Directed lanes: (direction, street index, list of intersections in driving order).
        lanes = []
        for c in range(cols):
            lanes.append((SOUTHBOUND, c, [r * cols + c for r in range(rows)]))
        for c in range(cols):
            lanes.append((NORTHBOUND, c, [r * cols + c for r in reversed(range(rows))]))
        for r in range(rows):
            lanes.append((EASTBOUND, r, [r * cols + c for c in range(cols)]))
        for r in range(rows):
            lanes.append((WESTBOUND, r, [r * cols + c for c in reversed(range(cols))]))

        n_int = rows * cols
        lane_lens = [link_cells * (len(ints) + 1) + 2 * len(ints) for _, _, ints in lanes]
        n_lanes, max_len = len(lanes), max(lane_lens)
        n_plain = sum(lane_lens) - 2 * sum(len(ints) for _, _, ints in lanes)
        box_base = n_plain
        n_cells = n_plain + 4 * n_int

        lane_cell = np.full((n_lanes, max_len), -1, np.int32)
        lane_stop = np.full((n_lanes, max_len), -1, np.int32)
        lane_appr = np.full((n_lanes, max_len), -1, np.int32)
        lane_apprs = np.full((n_lanes, max(rows, cols)), -1, np.int32)
        lane_axis = np.array([AXIS_OF_DIRECTION[d] for d, _, _ in lanes], np.int8)
        cell_link = np.full(n_cells, -1, np.int32)
        cell_xy = np.zeros((n_cells, 2), np.float32)
        link_lane, link_entry = [], []
        appr = np.zeros((4 * n_int, 6), np.int32)  # int, axis, lane, stop, link_in, link_out
        int_box = (box_base + 4 * np.arange(n_int)[:, None] + np.arange(4)[None, :]).astype(np.int32)
        int_appr = (4 * np.arange(n_int)[:, None] + np.arange(4)[None, :]).astype(np.int32)

        for i in range(n_int):
            r, c = divmod(i, cols)
            for j in range(4):
                cell_xy[box_base + 4 * i + j] = (link_cells + c * pitch + j % 2, link_cells + r * pitch + j // 2)

        next_cell = 0
        for lane, (d, street, ints) in enumerate(lanes):
            k = 0
            for seg in range(len(ints) + 1):
                link = len(link_lane)
                link_lane.append(lane)
                link_entry.append(lane if seg == 0 else -1)
                for _ in range(link_cells):
                    lane_cell[lane, k] = next_cell
                    cell_link[next_cell] = link
                    cell_xy[next_cell] = _lane_xy(d, street, k, pitch, link_cells, width, height)
                    next_cell += 1
                    k += 1
                if seg < len(ints):
                    i = ints[seg]
                    a = 4 * i + d
                    appr[a] = (i, AXIS_OF_DIRECTION[d], lane, k, link, link + 1)
                    lane_stop[lane, k] = a
                    lane_appr[lane, k - link_cells:k] = a
                    lane_apprs[lane, seg] = a
                    for j in BOX_PATH[d]:
                        lane_cell[lane, k] = box_base + 4 * i + j
                        k += 1
            assert k == lane_lens[lane]
        assert next_cell == n_plain

        arrays = NetArrays(
            lane_cell=lane_cell,
            lane_len=np.array(lane_lens, np.int32),
            lane_stop=lane_stop,
            lane_stop_ahead=stop_distances(lane_stop),
            lane_appr=lane_appr,
            lane_apprs=lane_apprs,
            lane_axis=lane_axis,
            lane_wrap=np.zeros(n_lanes, np.bool_),
            cell_link=cell_link,
            link_lane=np.array(link_lane, np.int32),
            link_entry=np.array(link_entry, np.int32),
            appr_int=appr[:, 0].copy(),
            appr_axis=appr[:, 1].astype(np.int8),
            appr_lane=appr[:, 2].copy(),
            appr_stop=appr[:, 3].copy(),
            appr_first=appr[:, 3] - link_cells,
            appr_link_in=appr[:, 4].copy(),
            appr_link_out=appr[:, 5].copy(),
            int_box=int_box,
            int_appr=int_appr,
            **stage_tables(int_appr, stages),
            **movement_tables(rows, cols, [d for d, _, _ in lanes], appr[:, 2], appr[:, 3], lane_cell),
            **identity_lines(int_appr),
        )
        if pocket_cells > 0:
            arrays, cell_xy = add_pockets(arrays, cell_xy, pocket_cells)
        arrays = arrays._replace(**line_stage_tables(arrays))
        names = tuple(name for name, _, _ in STAGE_SETS[stages])
        return cls(rows, cols, link_cells, arrays, cell_xy, action_names=names, stages=stages)

    @classmethod
    def ring(cls, length: int, lanes: int = 1) -> "Network":
        """Independent periodic roads of ``length`` cells, no intersections (for CA tests)."""
        n_cells = length * lanes
        lane_cell = np.arange(n_cells, dtype=np.int32).reshape(lanes, length)
        empty = np.zeros(0, np.int32)
        arrays = NetArrays(
            lane_cell=lane_cell,
            lane_len=np.full(lanes, length, np.int32),
            lane_stop=np.full((lanes, length), -1, np.int32),
            lane_stop_ahead=np.full((lanes, length), NO_STOP, np.int32),
            lane_appr=np.full((lanes, length), -1, np.int32),
            lane_apprs=np.full((lanes, 1), -1, np.int32),
            lane_axis=np.zeros(lanes, np.int8),
            lane_wrap=np.ones(lanes, np.bool_),
            cell_link=np.repeat(np.arange(lanes, dtype=np.int32), length),
            link_lane=np.arange(lanes, dtype=np.int32),
            link_entry=np.full(lanes, -1, np.int32),
            appr_int=empty, appr_axis=empty.astype(np.int8), appr_lane=empty, appr_stop=empty, appr_first=empty,
            appr_link_in=empty, appr_link_out=empty,
            int_box=np.zeros((0, 4), np.int32), int_appr=np.zeros((0, 4), np.int32),
            **stage_tables(np.zeros((0, 4), np.int32), "two-phase"),
            **movement_tables(0, 0, [SOUTHBOUND] * lanes, empty, empty, lane_cell),
            **identity_lines(np.zeros((0, 4), np.int32)),
        )
        arrays = arrays._replace(**line_stage_tables(arrays))
        xy = np.stack([np.tile(np.arange(length), lanes), np.repeat(np.arange(lanes), length)], 1)
        return cls(0, 0, length, arrays, xy.astype(np.float32))


def movement_tables(rows: int, cols: int, lane_dirs: list, appr_lane: np.ndarray, appr_stop: np.ndarray,
                    lane_cell: np.ndarray) -> dict:
    """The grid's turning movements (module docstring): where each turn of each approach merges
    into which lane, the first cell after the box, and the movement × movement conflicts."""
    n_appr = len(appr_lane)
    mv_lane = np.zeros((n_appr, 3), np.int32)
    mv_merge = np.full((n_appr, 3), NO_MERGE, np.int32)
    mv_join = np.full((n_appr, 3), -1, np.int32)
    mv_exit = np.zeros((n_appr, 3), np.int32)
    for a in range(n_appr):
        i, d = divmod(a, 4)
        r, c = divmod(i, cols)
        for turn in range(3):
            d2 = TURNED[d][turn]
            lane2 = (c, cols + c, 2 * cols + r, 2 * cols + rows + r)[d2]
            b = 4 * i + d2  # the new lane's approach at this intersection
            mv_lane[a, turn] = lane2
            if turn != STRAIGHT:
                mv_merge[a, turn] = appr_stop[a] + MERGE_AT[turn]
                mv_join[a, turn] = appr_stop[b] + JOIN_AT[turn]
                assert appr_lane[b] == lane2
            mv_exit[a, turn] = lane_cell[lane2, appr_stop[b] + 2]
    paths = [set(p) for p in movement_paths()]
    conflict = np.zeros((N_MOVEMENTS, N_MOVEMENTS), np.bool_)
    for mu in range(N_MOVEMENTS):
        for nu in range(N_MOVEMENTS):
            conflict[mu, nu] = mu // 3 != nu // 3 and bool(paths[mu] & paths[nu])
    rank_of_turn = (0, 2, 1)  # straight, then right, then left yields
    order = sorted(range(N_MOVEMENTS), key=lambda mu: (rank_of_turn[mu % 3], mu // 3))
    rank = np.zeros(N_MOVEMENTS, np.int32)
    rank[order] = np.arange(N_MOVEMENTS)
    return {"lane_dir": np.array(lane_dirs, np.int8), "appr_dir": (np.arange(n_appr) % 4).astype(np.int8),
            "mv_lane": mv_lane, "mv_merge": mv_merge, "mv_join": mv_join, "mv_exit": mv_exit,
            "mv_conflict": conflict, "mv_rank": rank}


def _lane_xy(d: int, street: int, k: int, pitch: int, link_cells: int, width: int, height: int):
    """Drawing position of the k-th cell of a lane (x east, y south, in cells)."""
    x0 = link_cells + street * pitch  # west column / north row of the street's boxes
    if d == SOUTHBOUND:
        return (x0, k)
    if d == NORTHBOUND:
        return (x0 + 1, height - 1 - k)
    if d == EASTBOUND:
        return (k, x0 + 1)
    return (width - 1 - k, x0)
