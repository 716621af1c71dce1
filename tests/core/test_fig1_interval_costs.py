"""Paper Fig. 1: a 12-cell lane, stop line in cell 11, red throughout, H = 6, V_max = [1, 2]."""

import pytest

from core.interval import lane_cost


def test_fig1a_cells_1_3_10_cost_8_14():
    assert lane_cost([1, 3, 10], stop_cell=11, horizon=6, vmax=(1, 2), red=True) == (8, 14)


def test_fig1b_cells_0_4_8_cost_7_13():
    assert lane_cost([0, 4, 8], stop_cell=11, horizon=6) == (7, 13)


def test_order_of_cells_and_explicit_plan_do_not_matter():
    assert lane_cost([10, 1, 3], 11, 6, red=[True] * 7) == (8, 14)


def test_green_lets_the_queue_go():
    lo, hi = lane_cost([8, 9, 10], 11, 6, red=False, v0=[0, 0, 0])
    assert (lo, hi) < (8, 14) and lo <= hi
    # a red-then-green plan costs between the two
    mixed = lane_cost([8, 9, 10], 11, 6, red=[True] * 3 + [False] * 4, v0=[0, 0, 0])
    red = lane_cost([8, 9, 10], 11, 6, red=True, v0=[0, 0, 0])
    assert hi <= mixed[1] <= red[1]


def test_bad_input_is_refused():
    with pytest.raises(ValueError, match="v0"):
        lane_cost([1, 2], 11, 6, v0=[1])
    with pytest.raises(ValueError, match="red"):
        lane_cost([1, 2], 11, 6, red=[True, False])
    with pytest.raises(ValueError, match="cells"):
        lane_cost([1, 1], 11, 6)
