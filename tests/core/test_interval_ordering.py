"""Interval relations (eqs. 7–11) and Algorithm 2, property-based, plus the Fig. 2 situations."""

import numpy as np
from hypothesis import given, settings
from hypothesis import strategies as st

from core.interval import algorithm2, certainly_less, choice_is_certain, possibly_less


@st.composite
def interval(draw):
    lo = draw(st.integers(0, 60))
    return lo, lo + draw(st.integers(0, 30))


@given(interval(), interval(), interval())
def test_property_11_moore_and_ishibuchi_tanaka(a, b, c):
    if certainly_less(*a, *b) and possibly_less(*c, *a):
        assert certainly_less(*c, *b)


@given(interval(), interval())
def test_relations_are_strict_orders(a, b):
    assert not (certainly_less(*a, *b) and certainly_less(*b, *a))
    assert not (possibly_less(*a, *b) and possibly_less(*b, *a))
    assert not possibly_less(*a, *a) and not certainly_less(*a, *a)
    if certainly_less(*a, *b):
        assert possibly_less(*a, *b)


@settings(max_examples=300)
@given(st.lists(interval(), min_size=2, max_size=6), st.data())
def test_algorithm2_leaves_current_only_for_a_certainly_better_action(costs, data):
    lo = np.array([c[0] for c in costs], np.float64)
    hi = np.array([c[1] for c in costs], np.float64)
    current = data.draw(st.integers(0, len(costs) - 1))
    chosen = algorithm2(lo, hi, current)
    better = [a for a in range(len(costs)) if certainly_less(lo[a], hi[a], lo[current], hi[current])]
    if not better:
        assert chosen == current
    else:
        assert chosen != current
        assert certainly_less(lo[chosen], hi[chosen], lo[current], hi[current])  # property 11 at work


def _pick(costs, current):
    lo = np.array([c[0] for c in costs], np.float64)
    hi = np.array([c[1] for c in costs], np.float64)
    return algorithm2(lo, hi, current), choice_is_certain(lo, hi, algorithm2(lo, hi, current))


def test_fig2_left_keep_1_when_2_and_3_overlap_it():
    chosen, certain = _pick([(10, 20), (8, 18), (15, 25)], current=0)
    assert chosen == 0 and not certain


def test_fig2_choose_3_certainly_below_1_and_possibly_below_2():
    # C(3) < C(1) (Moore) and C(3) ≺ C(2): action 3 (index 2) is selected
    assert _pick([(20, 30), (8, 18), (5, 15)], current=0)[0] == 2
    # also when C(2) is itself certainly below C(1)
    assert _pick([(20, 30), (6, 19), (5, 15)], current=0)[0] == 2
