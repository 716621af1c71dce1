"""The grid of SPEC §1: lane lengths, contiguous paths, 2 × 2 boxes shared by crossing lanes."""

import numpy as np
import pytest

from core.network import Network


@pytest.mark.parametrize("rows, cols", [(1, 1), (2, 3), (4, 4), (5, 2)])
def test_grid_lanes_boxes_and_approaches(rows, cols):
    net = Network.grid(rows, cols, link_cells=40)
    a = net.arrays
    assert net.n_lanes == net.n_entries == 2 * (rows + cols)
    for lane in range(net.n_lanes):
        n_int = rows if a.lane_axis[lane] == 0 else cols
        length = a.lane_len[lane]
        assert length == 40 * (n_int + 1) + 2 * n_int
        cells = a.lane_cell[lane, :length]
        xy = net.cell_xy[cells]
        steps = np.abs(np.diff(xy, axis=0)).sum(axis=1)
        assert np.all(steps == 1), "consecutive cells of a lane are neighbours"
        assert (a.lane_stop[lane, :length] >= 0).sum() == n_int
    # every box cell is on exactly two lanes: one north–south, one west–east
    box = a.int_box.ravel()
    for cell in box:
        lanes = np.flatnonzero((a.lane_cell == cell).any(axis=1))
        assert sorted(a.lane_axis[lanes].tolist()) == [0, 1]
    # all other cells belong to exactly one lane
    counts = np.bincount(a.lane_cell[a.lane_cell >= 0], minlength=net.n_cells)
    assert np.all(counts[box] == 2) and np.all(np.delete(counts, box) == 1)
    # each approach: stop line before the first box cell, 40-cell links either side
    for ap in range(4 * rows * cols):
        lane, stop = a.appr_lane[ap], a.appr_stop[ap]
        assert a.lane_cell[lane, stop] in a.int_box[a.appr_int[ap]]
        assert a.cell_link[a.lane_cell[lane, stop - 1]] == a.appr_link_in[ap]
        assert a.cell_link[a.lane_cell[lane, stop + 2]] == a.appr_link_out[ap]
        assert (a.cell_link == a.appr_link_in[ap]).sum() == 40
