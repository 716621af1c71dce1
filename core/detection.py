"""What the agents know about their incoming links (SPEC §3; paper §4.2 and §5.3).

Every agent reads its four incoming links through an :data:`Observation`: per approach, the
vehicles on the incoming link front first, in link coordinates (cell 0 is the link's first
cell, the stop cell is ``link_cells``: the first cell a vehicle may not enter on red). It
holds a position interval ``[xlo, xhi]`` with a velocity pair ``(vlo, vhi)`` for the interval
agents and a point position ``xp`` for SOC and SOTL.

* **VSN** (vehicular sensor network): every step, the exact cell and speed of every vehicle
  (:func:`vsn_observe`): ``xlo = xhi = xp`` = the cell, ``vlo``/``vhi`` = the speed clipped to
  each endpoint's v_max.
* **RVD** (road-side detectors): only events — a vehicle entered the incoming link (with the
  cell it reached and its speed, as a detector at the link entrance measures them) and
  vehicles crossed the stop line. Everything between is the agent's own real-time estimate
  (:func:`rvd_update`), advanced one step per second: the interval model (one endpoint at a
  time, :func:`core.interval.endpoint_step`) for the interval agents, free flow at the mean
  free-flow speed (1.5 cells/s) for the point estimate. Vehicles join on entry events and leave
  on crossing events (FIFO: the front one crosses). Corrections, where a detection
  contradicts the estimate (docs/model.md):
  - an estimated vehicle never crosses the stop line by itself: it waits at the line until a
    crossing is detected (the estimate runs with the stop line closed), so the estimate never
    loses a vehicle that is really still there;
  - a crossing event removes the front vehicle whatever its estimated position;
  - an entry event proves that the vehicles ahead are beyond the entry cell: endpoints
    behind it are moved up to keep the order.

The events themselves are derived from the simulation state, which is how a detector sees
it: per step, how many vehicles are on each incoming link and which vehicle is the newest on
it (vehicle serials grow with generation time along a lane).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import njit

from core.interval import endpoint_step

Observation = namedtuple(
    "Observation",
    [
        "n",              # [approach] vehicles on the incoming link (as known to the agent)
        "xlo", "xhi",     # [approach, k] position interval, front first, link cells
        "vlo", "vhi",     # [approach, k] velocity pair
        "xp",             # [approach, k] point estimate (float) for SOC and SOTL
        "last_n",         # [approach] RVD: vehicles counted on the link one step earlier
        "last_serial",    # [approach] RVD: newest vehicle seen entering the link
        "seen_n",         # [approach] scratch: vehicles on the link now (detector count)
        "seen_serial",    # [approach] scratch: newest vehicle on the link now
        "seen_cell",      # [approach] scratch: its cell
        "seen_speed",     # [approach] scratch: its speed
        "params",         # [3] link_cells, vmax_lo, vmax_hi
        "free_speed",     # [1] point estimate speed, cells/s
    ],
)

POINT_FREE_SPEED = 1.5  # cells/s: mean of the two classes' free-flow speeds (paper §5.2)


def make_observation(n_approaches: int, link_cells: int, vmax=(1, 2), free_speed=POINT_FREE_SPEED) -> Observation:
    cap = link_cells
    z = lambda dtype=np.int64: np.zeros((n_approaches, cap), dtype)  # noqa: E731
    return Observation(
        n=np.zeros(n_approaches, np.int64), xlo=z(), xhi=z(), vlo=z(), vhi=z(), xp=z(np.float64),
        last_n=np.zeros(n_approaches, np.int64), last_serial=np.full(n_approaches, -1, np.int64),
        seen_n=np.zeros(n_approaches, np.int64), seen_serial=np.full(n_approaches, -1, np.int64),
        seen_cell=np.zeros(n_approaches, np.int64), seen_speed=np.zeros(n_approaches, np.int64),
        params=np.array([link_cells, vmax[0], vmax[1]], np.int64),
        free_speed=np.array([free_speed]),
    )


@njit(cache=True)
def scan_links(lane_appr, appr_first, lane_head, lane_count, lv_pos, lv_vel, lv_serial, obs, fill):
    """Walk every lane front to back and find, per approach, the vehicles on its incoming
    link: their number and the newest (back-most) one. With ``fill``, also copy them into the
    observation (VSN)."""
    vmax_lo, vmax_hi = obs.params[1], obs.params[2]
    obs.seen_n[:] = 0
    obs.seen_serial[:] = -1
    cap = lv_pos.shape[1]
    for lane in range(lane_count.shape[0]):
        r = lane_head[lane]
        for _ in range(lane_count[lane]):
            x = lv_pos[lane, r]
            a = lane_appr[lane, x]
            if a >= 0:
                k = obs.seen_n[a]
                cell = x - appr_first[a]
                v = lv_vel[lane, r]
                if fill:
                    obs.xlo[a, k] = cell
                    obs.xhi[a, k] = cell
                    obs.vlo[a, k] = min(v, vmax_lo)
                    obs.vhi[a, k] = min(v, vmax_hi)
                    obs.xp[a, k] = cell
                obs.seen_n[a] = k + 1
                obs.seen_serial[a] = lv_serial[lane, r]
                obs.seen_cell[a] = cell
                obs.seen_speed[a] = v
            r = r + 1 if r + 1 < cap else 0


@njit(cache=True)
def vsn_observe(lane_appr, appr_first, lane_head, lane_count, lv_pos, lv_vel, lv_serial, obs):
    """VSN: the exact state of every incoming link."""
    scan_links(lane_appr, appr_first, lane_head, lane_count, lv_pos, lv_vel, lv_serial, obs, True)
    obs.n[:] = obs.seen_n


@njit(cache=True)
def _advance_estimate(obs, a, n, stop, interval):
    """One second of the agent's real-time model of approach ``a`` (stop line held closed)."""
    if interval:
        endpoint_step(obs.xlo, obs.vlo, a, n, obs.params[1], stop, True)
        endpoint_step(obs.xhi, obs.vhi, a, n, obs.params[2], stop, True)
    else:
        limit = stop - 1.0
        for k in range(n):
            x = min(obs.xp[a, k] + obs.free_speed[0], limit)
            obs.xp[a, k] = x
            limit = x - 1.0


@njit(cache=True)
def _drop_front(obs, a, n, count):
    """``count`` vehicles crossed the stop line: the front ones leave the estimate."""
    count = min(count, n)
    if count == 0:
        return n
    for k in range(n - count):
        obs.xlo[a, k] = obs.xlo[a, k + count]
        obs.xhi[a, k] = obs.xhi[a, k + count]
        obs.vlo[a, k] = obs.vlo[a, k + count]
        obs.vhi[a, k] = obs.vhi[a, k + count]
        obs.xp[a, k] = obs.xp[a, k + count]
    return n - count


@njit(cache=True)
def _append(obs, a, n, cell, speed):
    """An entry event: a vehicle at ``cell`` with ``speed`` joins the back of the estimate;
    vehicles ahead are moved up if the estimate had them behind it."""
    if n >= obs.xlo.shape[1]:
        return n
    obs.xlo[a, n] = cell
    obs.xhi[a, n] = cell
    obs.vlo[a, n] = min(speed, obs.params[1])
    obs.vhi[a, n] = min(speed, obs.params[2])
    obs.xp[a, n] = cell
    for k in range(n - 1, -1, -1):
        obs.xlo[a, k] = max(obs.xlo[a, k], obs.xlo[a, k + 1] + 1)
        obs.xhi[a, k] = max(obs.xhi[a, k], obs.xhi[a, k + 1] + 1)
        obs.xp[a, k] = max(obs.xp[a, k], obs.xp[a, k + 1] + 1.0)
    return n + 1


@njit(cache=True)
def rvd_update(lane_appr, appr_first, lane_head, lane_count, lv_pos, lv_vel, lv_serial, obs, interval):
    """RVD: advance the estimate by the second just simulated, then apply its events."""
    scan_links(lane_appr, appr_first, lane_head, lane_count, lv_pos, lv_vel, lv_serial, obs, False)
    stop = obs.params[0]
    for a in range(obs.n.shape[0]):
        n = obs.n[a]
        if n > 0:
            _advance_estimate(obs, a, n, stop, interval)
        entered = obs.seen_n[a] > 0 and obs.seen_serial[a] > obs.last_serial[a]
        crossed = obs.last_n[a] + (1 if entered else 0) - obs.seen_n[a]
        n = _drop_front(obs, a, n, crossed)
        if entered:
            n = _append(obs, a, n, obs.seen_cell[a], obs.seen_speed[a])
            obs.last_serial[a] = obs.seen_serial[a]
        obs.n[a] = n
        obs.last_n[a] = obs.seen_n[a]
