"""Constants of the grid's geometry and one lane-table helper, shared by :mod:`core.network`
and :mod:`core.pockets` (a leaf module: it imports no other part of core)."""

from __future__ import annotations

import numpy as np

SOUTHBOUND, NORTHBOUND, EASTBOUND, WESTBOUND = 0, 1, 2, 3   # travel directions
STRAIGHT, LEFT, RIGHT = 0, 1, 2                              # turns
ALL_TURNS = 7                                                # bits 1 << τ of all three turns


NO_STOP = 1 << 20  # "no stop line ahead": farther than any vehicle looks


def stop_distances(lane_stop: np.ndarray) -> np.ndarray:
    """For every lane cell k, the distance d ≥ 1 to the next cell k + d before which a stop
    line lies (``lane_stop[lane, k + d] >= 0``), or NO_STOP: lets the vehicle update look
    up the one stop line within reach instead of testing every cell ahead."""
    out = np.full(lane_stop.shape, NO_STOP, np.int32)
    for lane in range(lane_stop.shape[0]):
        nxt = NO_STOP
        for k in range(lane_stop.shape[1] - 1, -1, -1):
            out[lane, k] = nxt - k if nxt < NO_STOP else NO_STOP
            if lane_stop[lane, k] >= 0:
                nxt = k
    return out


def plain_greens(green: np.ndarray) -> np.ndarray:
    """Per row of ``green`` (bits of the turns each action shows, 7 = all): True if every action
    shows all of them or none, and one action at most shows them (two-phase): the agents'
    models need no vehicle's turn there."""
    return np.all((green == 0) | (green == ALL_TURNS), axis=1) & ((green == ALL_TURNS).sum(1) <= 1)
