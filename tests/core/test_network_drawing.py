"""The drawing data (core/network/drawing.py): computed from cell positions alone, the signal
heads stand and point where the grid's compass puts them (the tables the views used to hold)."""

from __future__ import annotations

import numpy as np
import pytest

from core.network import STAGE_SETS, TURNED, Network
from core.network.drawing import glyph_room, junction_centres, signal_heads, stop_cells

TRAVEL = {0: (0, 1), 1: (0, -1), 2: (1, 0), 3: (-1, 0)}           # S-, N-, E-, W-bound: x east, y south
RIGHT_OF_TRAVEL = {0: (-1, 0), 1: (1, 0), 2: (0, 1), 3: (0, -1)}
RANK = {1: 0, 0: 1, 2: 2}                                            # left, straight, right from the road out


@pytest.mark.parametrize("stages, pockets", [(s, p) for s in STAGE_SETS for p in (0, 8)])
def test_the_heads_are_where_the_compass_puts_them(stages, pockets):
    net = Network.grid(2, 3, 20, stages=stages, pocket_cells=pockets)
    a = net.arrays
    heads = signal_heads(net)
    want = [(i, appr, 3 * (appr % 4) + turn, turn) for appr in range(4 * net.n_intersections)
            for i in [appr // 4] for turn in (1, 0, 2) if np.asarray(a.stage_mv)[i, :, 3 * (appr % 4) + turn].any()]
    got = list(zip(heads["intersection"], heads["approach"], heads["movement"], heads["turn"]))
    assert got == want
    for h, (i, appr, mu, turn) in enumerate(want):
        d = appr % 4
        assert heads["rank"][h] == RANK[turn]
        assert heads["cell"][h] == stop_cells(net)[appr] == a.lane_cell[a.appr_lane[appr], a.appr_stop[appr] - 1]
        np.testing.assert_allclose(heads["travel"][h], TRAVEL[d])
        np.testing.assert_allclose(heads["outward"][h], RIGHT_OF_TRAVEL[d])
        np.testing.assert_allclose(heads["exit"][h], TRAVEL[TURNED[d][turn]])


def test_junction_centres_are_the_boxes_centres():
    net = Network.grid(2, 2, 10)
    np.testing.assert_allclose(junction_centres(net), net.cell_xy[net.arrays.int_box].mean(axis=1) + 0.5)


def test_junction_cells_are_the_boxes():
    from core.network.drawing import junction_cells

    net = Network.grid(2, 3, 10, pocket_cells=4)
    assert junction_cells(net) == [list(map(int, row)) for row in net.arrays.int_box]


def test_the_glyph_room_is_the_block_north_east_of_each_junction():
    plain = glyph_room(Network.grid(2, 3, 20))
    assert plain.tolist() == [[20.0, 20.0]] * 6
    we, ns = (10, 25, 8, 30), (12, 20, 6)
    room = glyph_room(Network.grid(2, 3, we_links=we, ns_links=ns))
    for i in range(6):
        r, c = divmod(i, 3)
        assert room[i].tolist() == [we[c + 1], ns[r]], i   # the link east of it, the link north of it
