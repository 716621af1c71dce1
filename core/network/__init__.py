"""The road network (SPEC §1): lanes, cells, links, boxes and approaches. This module holds the
container (:class:`Network`); a network is built from a network description
(:mod:`core.network.description`, docs/network.md) by the compiler (:mod:`core.network.compiler`),
the paper's grid from its builder's description (:func:`core.network.builders.grid`). The arrays
and their encoding are :mod:`core.network.arrays`, the grid's compass :mod:`core.network.compass`,
the stage tables :mod:`core.network.stages`, the pockets :mod:`core.network.pockets`, the views'
drawing data :mod:`core.network.drawing`.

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

import copy
from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Optional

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
    four_leg_priority,
    movement_ids,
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
from core.network import builders
from core.network.compiler import compile_description
from core.network.stages import STAGE_SETS, line_stage_tables, plain_greens, stage_tables  # noqa: F401


@dataclass(frozen=True)
class Network:
    """A built road network: sizes plus the kernel arrays and drawing coordinates."""

    rows: int
    cols: int
    link_cells: int          # cells per link on the grid; in general the longest incoming link (the agents' view)
    arrays: NetArrays
    cell_xy: np.ndarray  # [cell, 2] drawing coordinates in cells (x east, y south)
    action_names: tuple = ACTION_NAMES  # name of each action index
    stages: str = "two-phase"           # the stage set (STAGE_SETS) the actions are ("custom": none of them)
    plan: Optional[dict] = None         # demand and timing of its description (core.network.compiler.Compiled)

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
        """Network entries: the lanes from a source (lanes ``0 … n_entries - 1``; the lanes that
        start inside a junction and the pockets come after them)."""
        return int((self.arrays.link_entry >= 0).sum()) if not self.arrays.lane_wrap.any() else self.n_lanes

    @property
    def pocket_cells(self) -> int:
        """Cells of each left-turn pocket (0: none)."""
        pockets = self.arrays.appr_pocket
        return int(self.arrays.lane_len[pockets[0]] - 2) if len(pockets) and pockets[0] >= 0 else 0

    def own_turn_shares(self) -> Optional[np.ndarray]:
        """The network's own turn shares, ``[approach, τ]`` (straight, left, right), where its
        description's turn ratios differ between approaches or leave a movement out (a T's stem
        has no straight); None where one pair of shares describes every approach (the grid)."""
        shares = (self.plan or {}).get("appr_shares")
        if shares is None or not len(shares):
            return None
        shares = np.asarray(shares, np.float64)
        every = bool((self.arrays.mv_lane >= 0).all())       # every approach has all three movements
        return None if every and np.all(shares == shares[0]) else shares

    def entry_weights(self) -> Optional[np.ndarray]:
        """Each entry's share of the demand, ``[entry]``, mean 1: its source's rate over the
        sources' mean, where the description's rates differ; None where every source has one
        rate (the grid). The scenario's ``q`` is the level, these the pattern
        (:func:`core.simulation.entry_probabilities`)."""
        weights = (self.plan or {}).get("entry_weights")
        return None if weights is None else np.asarray(weights, np.float64)

    def turn_shares(self, scenario) -> np.ndarray:
        """The turn shares a run of ``scenario`` draws, ``[approach, τ]`` (straight, left, right):
        the network's own (:meth:`own_turn_shares`), else the scenario's ``turn_left`` and
        ``turn_right`` at every approach."""
        own = self.own_turn_shares()
        if own is not None:
            return own
        left, right = scenario.turn_left, scenario.turn_right
        return np.tile(np.array([1.0 - left - right, left, right]), (len(self.arrays.appr_int), 1))

    # ----------------------------------------------------------------------------------
    @classmethod
    def from_description(cls, description) -> "Network":
        """The network a description (:class:`core.network.description.Description`) compiles to
        (:func:`core.network.compiler.compile_description`: refuses, naming the element, what
        it breaks or what today's kernels cannot run)."""
        c = compile_description(description)
        return cls(0, 0, c.link_cells, c.arrays, c.cell_xy, action_names=c.action_names, stages=c.stages,
                   plan=c.plan)

    @classmethod
    def for_scenario(cls, scenario) -> "Network":
        """The network a :class:`core.config.Scenario` describes."""
        blocks = {} if scenario.network is None else {"we_links": scenario.network["we_links"],
                                                      "ns_links": scenario.network["ns_links"]}
        return cls.grid(*scenario.grid, scenario.link_cells, stages=scenario.stages,
                        pocket_cells=scenario.pocket_cells, **blocks, q=scenario.q, turn_left=scenario.turn_left,
                        turn_right=scenario.turn_right, setup_time_s=scenario.setup_time_s,
                        min_green_s=scenario.min_green_s)

    @classmethod
    def grid(cls, rows: int, cols: int, link_cells: int = 40, stages: str = "two-phase",
             pocket_cells: int = 0, **plan) -> "Network":
        """The paper's network: ``rows`` × ``cols`` intersections, two-way streets; its
        intersections' actions are the stages of ``stages`` (:data:`STAGE_SETS`; the paper's
        two-phase NS / WE by default); with ``pocket_cells`` > 0, a left-turn pocket of that
        many cells on every approach (:mod:`core.network.pockets`). Built as a description
        (:func:`core.network.builders.grid`; ``plan``: its demand and timing keywords) and
        compiled, array for array the network the grid's own builder made before issue 29
        (``tests/core/test_network_compile.py``). The compiled grids of the last few argument
        sets are kept (:func:`_compiled_grid`): every run of a sweep's point builds the same
        network, and each gets its own copy of the arrays."""
        key = tuple(sorted((k, tuple(v) if isinstance(v, (list, tuple)) else v) for k, v in plan.items()))
        return _compiled_grid(rows, cols, link_cells, stages, pocket_cells, key).copy()

    def copy(self) -> "Network":
        """The same network with arrays of its own (nothing shared with this one)."""
        return replace(self, arrays=NetArrays(*(np.array(a, copy=True) for a in self.arrays)),
                       cell_xy=self.cell_xy.copy(), plan=copy.deepcopy(self.plan))

    @classmethod
    def ring(cls, length: int, lanes: int = 1) -> "Network":
        """Independent periodic roads of ``length`` cells, no intersections (for CA tests)."""
        n_cells = length * lanes
        conflict, rank, yld, stop = four_leg_priority()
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
            appr_int=empty, appr_axis=empty.astype(np.int8), appr_lane=empty, appr_stop=empty, appr_first=empty, appr_origin=empty,
            appr_link_in=empty, appr_link_out=empty, appr_box=empty,
            int_box=np.zeros((0, 4), np.int32), int_appr=np.zeros((0, 4), np.int32),
            **stage_tables(np.zeros((0, 4), np.int32), "two-phase"),
            lane_dir=np.zeros(lanes, np.int8), appr_dir=empty.astype(np.int8),
            mv_lane=np.zeros((0, 3), np.int32), mv_merge=np.zeros((0, 3), np.int32), mv_join=np.zeros((0, 3), np.int32),
            mv_exit=np.zeros((0, 3), np.int32), int_kind=np.zeros(0, np.int32), kind_conflict=conflict[None],
            kind_rank=rank[None], kind_yield=yld[None], kind_stop=np.array([stop]),
            **identity_lines(np.zeros((0, 4), np.int32), empty.astype(np.int8)),
        )
        arrays = arrays._replace(**line_stage_tables(arrays))
        arrays = arrays._replace(**movement_ids(arrays))
        xy = np.stack([np.tile(np.arange(length), lanes), np.repeat(np.arange(lanes), length)], 1)
        return cls(0, 0, length, arrays, xy.astype(np.float32))


@lru_cache(maxsize=8)
def _compiled_grid(rows: int, cols: int, link_cells: int, stages: str, pocket_cells: int, plan: tuple) -> Network:
    """:meth:`Network.grid`, compiled once per argument set (callers copy it: :meth:`Network.copy`)."""
    net = Network.from_description(builders.grid(rows, cols, link_cells, stages, pocket_cells, **dict(plan)))
    return replace(net, rows=rows, cols=cols)
