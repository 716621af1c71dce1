"""The braking draw is tested in integers (core.rng.threshold53): the same comparison as
``uniform(…) < p``, exactly, for every p and every draw."""

import numpy as np
from hypothesis import given
from hypothesis import strategies as st
from numba import njit

from core.rng import draw53, threshold53, uniform

INV53 = 2.0 ** -53


@given(st.floats(0.0, 1.0))
def test_threshold_splits_the_draws_exactly_where_uniform_does(p):
    t = threshold53(p)
    assert 0 <= t <= 2 ** 53
    if t > 0:
        assert (t - 1) * INV53 < p   # the largest draw below the threshold brakes
    if t < 2 ** 53:
        assert not t * INV53 < p     # the smallest draw at the threshold does not


@njit
def _both(key, p, t53, n):
    same = 0
    for serial in range(n):
        for t in range(20):
            same += (uniform(key, serial, t) < p) == (draw53(key, serial, t) < t53)
    return same


def test_braking_draws_agree_for_the_paper_probabilities():
    key = np.uint64(0x1234_5678_9ABC_DEF0)
    for p in (0.0, 0.1, 0.2, 0.3, 0.5, 1.0, 1.0 / 3.0):
        assert _both(key, p, threshold53(p), 5000) == 5000 * 20
