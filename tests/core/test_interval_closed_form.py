"""The closed-form kernels of SOC_M for the v_max = 1 endpoint (core/interval.py) give the
same clear times and waiting counts as stepping every vehicle with the rule of eqs. 1–2; so
do the dispatching kernels for every v_max, with their closed form for a queue standing at
the stop line (v_max = 2) and their early end once every vehicle runs free."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.interval import (
    endpoint_clear_time,
    endpoint_step,
    endpoint_waiting,
    endpoint_zeros,
    endpoint_zeros_red_or_switch,
    red_updates,
    unit_clear_time,
    unit_red_waiting,
)


def reference_clear_time(x0, v0, n, vmax, stop, green_from, max_steps):
    """The definition: step every vehicle until the last one has entered the stop cell."""
    x, v = x0.copy(), np.minimum(v0, vmax)
    for t in range(green_from + max_steps):
        if x[0, n - 1] >= stop:
            return max(0, t - green_from)
        endpoint_step(x, v, 0, n, vmax, stop, t < green_from)
    return max_steps


def reference_zeros(x0, v0, n, vmax, stop, green_from, horizon):
    """The definition of S (eqs. 5–6): zero-velocity pairs over updates 0 … horizon, red before
    ``green_from``, every vehicle stepped."""
    x, v = x0.copy(), np.minimum(v0, vmax)
    return sum(endpoint_step(x, v, 0, n, vmax, stop, t < green_from) for t in range(horizon + 1))


def reference_waiting_series(x0, v0, n, vmax, stop, steps):
    """The definition, after each of ``steps`` red updates: [0, vehicles with v = 0 in update 1, …]."""
    x, v = x0.copy(), np.minimum(v0, vmax)
    return [0] + [endpoint_step(x, v, 0, n, vmax, stop, True) for _ in range(steps)]


def reference_waiting(x0, v0, n, vmax, stop, steps):
    """The definition: vehicles with v = 0 in the last of ``steps`` red updates."""
    return reference_waiting_series(x0, v0, n, vmax, stop, steps)[-1]


@st.composite
def lanes(draw):
    """Random lanes; half of them with a queue standing nose to tail at the stop line (the
    kernels treat one in closed form), some with vehicles already past the line."""
    stop = draw(st.integers(2, 45))
    vmax = draw(st.integers(1, 3))
    if draw(st.booleans()):
        jam = draw(st.integers(1, min(stop, 30)))
        behind = draw(st.lists(st.integers(0, stop - 2 - jam), max_size=min(max(stop - 1 - jam, 0), 15),
                               unique=True)) if stop - 1 - jam > 0 else []
        cells = [stop - 1 - j for j in range(jam)] + sorted(behind, reverse=True)
        speeds = [0] * jam + draw(st.lists(st.integers(0, 3), min_size=len(behind), max_size=len(behind)))
    else:
        n = draw(st.integers(1, min(stop + 5, 40)))
        cells = sorted(draw(st.lists(st.integers(0, stop + 5), min_size=n, max_size=n, unique=True)), reverse=True)
        speeds = draw(st.lists(st.integers(0, 3), min_size=n, max_size=n))
    x0 = np.array([cells], np.int64)
    v0 = np.array([speeds], np.int64)
    return x0, v0, len(cells), vmax, stop


def scratch():
    return np.zeros((2, 64), np.int64), np.zeros((2, 64), np.int64)


@settings(max_examples=600)
@given(lanes(), st.integers(0, 12), st.integers(1, 130))
def test_clear_time_matches_stepping(lane, green_from, max_steps):
    x0, v0, n, vmax, stop = lane
    expected = reference_clear_time(x0, v0, n, vmax, stop, green_from, max_steps)
    assert endpoint_clear_time(x0, v0, 0, n, vmax, stop, green_from, max_steps, *scratch()) == expected
    if vmax == 1:
        assert unit_clear_time(x0, 0, n, stop, green_from, max_steps) == expected


@settings(max_examples=600)
@given(lanes(), st.integers(0, 15), st.integers(0, 20))
def test_cost_interval_sums_match_stepping(lane, green_from, horizon):
    """The S sums of SOC_2 / SOC_2M's cost intervals (a queue standing at the line in closed
    form, the rest stepped) equal stepping every vehicle: one plan, and the two plans that
    share their first red updates (red throughout, or green from ``green_from``)."""
    x0, v0, n, vmax, stop = lane
    assert endpoint_zeros(x0, v0, 0, n, vmax, stop, green_from, horizon, *scratch()) == \
        reference_zeros(x0, v0, n, vmax, stop, green_from, horizon)
    red, switch = endpoint_zeros_red_or_switch(x0, v0, 0, n, vmax, stop, green_from, horizon, *scratch())
    assert red == reference_zeros(x0, v0, n, vmax, stop, horizon + 1, horizon)
    assert switch == reference_zeros(x0, v0, n, vmax, stop, green_from, horizon)


@settings(max_examples=600)
@given(lanes(), st.integers(0, 130))
def test_waiting_matches_stepping(lane, steps):
    x0, v0, n, vmax, stop = lane
    expected = reference_waiting(x0, v0, n, vmax, stop, steps)
    assert endpoint_waiting(x0, v0, 0, n, vmax, stop, steps, *scratch()) == expected
    if vmax == 1:
        assert unit_red_waiting(x0, 0, n, stop, steps, *scratch()) == expected


@settings(max_examples=300)
@given(lanes(), st.integers(1, 130))
def test_recorded_red_run_gives_every_waiting_count(lane, steps):
    """A red run recorded once (SOC_M's memo) holds the count after every update up to its
    end, and every vehicle stands for good after it ends early."""
    x0, v0, n, vmax, stop = lane
    counts = np.full((3, steps + 1), -1, np.int64)
    done, standing = red_updates(x0, v0, 0, n, vmax, stop, steps, *scratch(), counts, 1)
    assert 1 <= done <= steps and standing == counts[1, done]
    reference = reference_waiting_series(x0, v0, n, vmax, stop, steps)
    for s in range(1, done + 1):
        assert counts[1, s] == reference[s]
    if done < steps:
        assert standing == n == reference[steps]
    assert np.all(counts[[0, 2]] == -1) and counts[1, 0] == -1 and np.all(counts[1, done + 1:] == -1)


def test_queue_discharge_one_vehicle_every_two_steps():
    """Rule 184: a standing queue of 10 held at a red line for 5 s needs 2·9 + 1 green steps."""
    stop = 20
    x0 = np.array([[stop - 1 - k for k in range(10)]], np.int64)
    v0 = np.zeros_like(x0)
    assert unit_clear_time(x0, 0, 10, stop, 5, 200) == 19
    assert reference_clear_time(x0, v0, 10, 1, stop, 5, 200) == 19


def test_standing_queue_discharges_as_derived():
    """v_max = 2: vehicle j of a queue standing at the line moves at green + j, then at 2
    cells per update; the last of 10 crosses 10 + 5 updates after the green."""
    stop = 20
    x0 = np.array([[stop - 1 - k for k in range(10)]], np.int64)
    v0 = np.zeros_like(x0)
    assert reference_clear_time(x0, v0, 10, 2, stop, 5, 200) == 15
    assert endpoint_clear_time(x0, v0, 0, 10, 2, stop, 5, 200, *scratch()) == 15
    assert endpoint_waiting(x0, v0, 0, 10, 2, stop, 7, *scratch()) == 10


def test_vehicles_right_behind_a_standing_queue_move_as_stepped():
    """Every short queue at the line with two vehicles close behind it, every green start:
    the clear time and the waiting count (closed form for the queue, stepping for the
    followers, early end once all run free) equal stepping every vehicle."""
    x, v = scratch()
    for queued in range(1, 8):
        for gap in range(4):
            for speed in range(3):
                stop = 30
                x0 = np.array([[stop - 1 - j for j in range(queued)]
                               + [stop - 1 - queued - gap, stop - 3 - queued - gap]], np.int64)
                v0 = np.array([[0] * queued + [speed, 2]], np.int64)
                n = x0.shape[1]
                for green_from in range(9):
                    for max_steps in (1, 3, 8, 60):
                        assert endpoint_clear_time(x0, v0, 0, n, 2, stop, green_from, max_steps, x, v) == \
                            reference_clear_time(x0, v0, n, 2, stop, green_from, max_steps), (queued, gap, speed,
                                                                                              green_from, max_steps)
                for steps in range(1, 16):
                    assert endpoint_waiting(x0, v0, 0, n, 2, stop, steps, x, v) == \
                        reference_waiting(x0, v0, n, 2, stop, steps), (queued, gap, speed, steps)
