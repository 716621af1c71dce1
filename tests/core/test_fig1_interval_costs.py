"""Paper Fig. 1: a 12-cell lane, stop line in cell 11, red throughout, H = 6, V_max = [1, 2]."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from core.interval import endpoint_zeros, endpoint_zeros_plan, endpoint_zeros_red_or_switch, lane_cost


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


def _lane(cells, queued, data):
    """Vehicles front first on a 40-cell approach; ``queued`` of them standing nose to tail
    at the stop line, as most of the vehicles the agents predict at high demand do."""
    behind = sorted((c for c in cells if c < 39 - queued), reverse=True)
    x0 = np.array([39 - j for j in range(queued)] + behind, np.int64)[None, :]
    v0 = np.array([0] * queued + [data.draw(st.integers(0, 2)) for _ in behind], np.int64)[None, :]
    return x0, v0, x0.shape[1]


@settings(max_examples=300)
@given(st.sets(st.integers(0, 39), max_size=25), st.integers(0, 12), st.integers(0, 12), st.integers(1, 2),
       st.integers(0, 20), st.data())
def test_plan_kernels_agree(cells, green_from, horizon, vmax, queued, data):
    """The agents' kernel (red until green_from) and the explicit-plan kernel agree."""
    x0, v0, n = _lane(cells, queued, data)
    x = np.zeros((1, max(n, 1)), np.int64)
    v = np.zeros((1, max(n, 1)), np.int64)
    plan = np.arange(horizon + 1) < green_from
    expected = endpoint_zeros_plan(x0, v0, n, vmax, 40, plan, x, v)
    assert endpoint_zeros(x0, v0, 0, n, vmax, 40, green_from, horizon, x, v) == expected


@settings(max_examples=200)
@given(st.sets(st.integers(0, 39), max_size=25), st.integers(0, 11), st.integers(0, 12), st.integers(1, 2),
       st.integers(0, 20), st.data())
def test_shared_prefix_kernel_equals_two_separate_runs(cells, switch_at, horizon, vmax, queued, data):
    x0, v0, n = _lane(cells, queued, data)
    x, v = np.zeros((2, max(n, 1)), np.int64), np.zeros((2, max(n, 1)), np.int64)
    red = endpoint_zeros(x0, v0, 0, n, vmax, 40, horizon + 1, horizon, x, v)
    switch = endpoint_zeros(x0, v0, 0, n, vmax, 40, switch_at, horizon, x, v)
    assert endpoint_zeros_red_or_switch(x0, v0, 0, n, vmax, 40, switch_at, horizon, x, v) == (red, switch)

