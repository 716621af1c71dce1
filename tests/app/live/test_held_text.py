"""The viser view's "minimum green" line: which intersections' signals refuse a switch, until when."""

import numpy as np

from app.live.viser_scene import held_text


def test_the_held_intersections_are_listed_with_their_second():
    assert held_text(np.array([-1, 125, -1, 130])) == "1 → t = 125 s, 3 → t = 130 s"
    assert held_text(np.full(4, -1)) == "none"
    assert held_text(None) == "–"
    many = held_text(np.arange(10) + 100)
    assert many.startswith("0 → t = 100 s") and many.endswith("… (10 in all)")
