"""What the agents know about their incoming links (SPEC §3; paper §4.2 and §5.3).

Every agent reads its four incoming links through an :data:`Observation`: per approach, the
vehicles on the incoming link front first, in link coordinates (the stop cell, the first cell
a vehicle may not enter on red, is ``stop`` = the network's longest incoming link,
``Network.link_cells``, for every approach; cell 0 is the link's first cell where every link is
that long, and a shorter link starts further along, at ``stop`` less its length: ``appr_origin``). It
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

Between two of its events an approach's interval estimate moves by red updates of the model
only (one per second), so the agents may reuse a prediction of its red future made earlier
(SOC_M's waiting counts, :func:`core.controllers.interval_model.memo_waiting`). ``epoch[a]`` counts
the steps at which anything else changed approach ``a``'s estimate: an entry or a crossing
under RVD, every step under VSN (the truth is observed afresh).

With left-turn pockets (:mod:`core.network.pockets`) the view has a row per stop line: row a holds
approach a's straight and right-turning vehicles, row ``n_approaches + a`` its left turns (in
the pocket, then behind it on the lane), so every model reads one queue per line
(:func:`core.network.stages.line_stage_tables`). Under RVD an entering vehicle joins the row of its
turn (the entry detector's turn indication) and each row loses what its own stop-line detector
counts (:func:`rvd_pocket_approach`); docs/model.md, "Turn pockets".

The events themselves are derived from the simulation state, which is how a detector sees
it: per step, how many vehicles are on each incoming link, how many have entered it so far
and where the newest sits (:func:`count_links`).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import prange

from core.network.arrays import LEFT
from core.interval import endpoint_step
from core.interval_pair import pair_advance, pocket_split
from core.jit import inline_kernel, kernel, parallel_kernel, prange_index, stage_kernel

Observation = namedtuple(
    "Observation",
    [
        "n",              # [approach] vehicles on the incoming link (as known to the agent)
        "xlo", "xhi",     # [approach, k] position interval, front first, link cells
        "vlo", "vhi",     # [approach, k] velocity pair
        "xp",             # [approach, k] point estimate (float) for SOC and SOTL
        "vp",             # [approach, k] its speed: the measured speed (VSN, entry event), else the last advance
        "turn",           # [approach, k] its turn at the approach's box (0 straight, 1 left, 2 right), kept with
                          # ``movements``: the truth under VSN, the entry detector's turn indication under RVD
        "last_n",         # [approach] RVD: vehicles counted on the link one step earlier
        "last_in",        # [approach] RVD: vehicles that had entered the link by one step earlier (detector count)
        "seen_n",         # [approach] scratch: vehicles on the link now (detector count)
        "seen_in",        # [approach] scratch: vehicles that have entered the link by now
        "seen_cell",      # [approach] scratch: its cell
        "seen_speed",     # [approach] scratch: its speed
        "seen_turn",      # [approach] scratch: its turn indication
        "epoch",          # [approach] steps at which the estimate changed other than by a red update
        "stop",           # link cells: the stop cell's index in link coordinates
        "vmax_lo",        # v_max of the interval estimate's lower endpoint, cells/s
        "vmax_hi",        # ... of its upper endpoint
        "free_speed",     # the point estimate's speed, cells/s
        "movements",      # True if the agents read each vehicle's turn (a stage shows part of an approach's turns)
        "pocket_link",    # [approach] its pocket's link (left-turn pockets; empty without): rows are stop lines
        "last_out",       # [row] RVD with pockets: vehicles that had crossed the row's stop line by one step earlier
        "mv_turn",        # [μ] the network's turn of each movement (NetArrays.mv_turn): what a vehicle's turn is
        "taper",          # with pockets, the taper's link cell where the interval estimate couples lane and pocket
                          # (core.interval_pair; 0: each row apart, and VSN places a left turn waiting at the taper
                          # beside a full pocket a cell behind it, as a queue)
    ],
)


def make_observation(n_approaches: int, link_cells: int, vmax: tuple, free_speed: float, mv_turn,
                     movements: bool = False, pocket_links=(), taper: int = 0) -> Observation:
    """An empty view of ``n_approaches`` incoming links of ``link_cells`` cells. ``vmax`` (the
    interval endpoints' v_max) and ``free_speed`` (the point estimate's speed) come from the
    controller's parameters (their defaults: :mod:`core.controllers.agent`); with
    ``movements``, each vehicle's turn is kept too. With ``pocket_links`` (approach a's pocket
    link), the view has a row per stop line: row a the lane's straight and right-turning
    vehicles, row ``n_approaches + a`` the left turns of approach a (module docstring); with
    ``taper`` > 0, the interval estimate moves each approach's two rows coupled at that cell."""
    cap = link_cells
    pocket_links = np.asarray(pocket_links, np.int64)
    n_approaches = n_approaches * (2 if len(pocket_links) else 1)
    z = lambda dtype=np.int64: np.zeros((n_approaches, cap), dtype)  # noqa: E731
    return Observation(
        n=np.zeros(n_approaches, np.int64), xlo=z(), xhi=z(), vlo=z(), vhi=z(), xp=z(np.float64),
        vp=z(np.float64), turn=z(np.int8),
        last_n=np.zeros(n_approaches, np.int64), last_in=np.full(n_approaches, -1, np.int64),
        seen_n=np.zeros(n_approaches, np.int64), seen_in=np.full(n_approaches, -1, np.int64),
        seen_cell=np.zeros(n_approaches, np.int64), seen_speed=np.zeros(n_approaches, np.int64),
        seen_turn=np.zeros(n_approaches, np.int8), epoch=np.zeros(n_approaches, np.int64),
        stop=int(link_cells), vmax_lo=int(vmax[0]), vmax_hi=int(vmax[1]), free_speed=float(free_speed),
        movements=bool(movements), pocket_link=pocket_links, last_out=np.zeros(n_approaches, np.int64),
        mv_turn=np.asarray(mv_turn, np.int8), taper=int(taper),
    )


@stage_kernel
def observe(net, tr, obs, vsn, interval, threads):
    """Refresh the view of every incoming link for this step: VSN (``vsn``) the truth; RVD
    the estimate advanced by the last second and corrected by its detector events (the
    interval estimate with ``interval``, else the point estimate). With ``threads``
    :data:`core.jit.ON`, RVD's approaches are updated side by side (:func:`rvd_parallel`; each
    reads and writes only its own rows), with the same result."""
    if vsn and obs.pocket_link.shape[0] > 0:
        vsn_observe_lines(net.lane_appr, net.appr_origin, net.lane_len, tr.lane_head, tr.lane_count, tr.lv_pos,
                          tr.lv_vel, tr.lv_mv, obs)
    elif vsn:
        vsn_observe(net.lane_appr, net.appr_origin, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_mv, obs)
    elif threads is not None and obs.pocket_link.shape[0] == 0:  # compiled only where ON
        count_links(net.lane_cell, net.lane_apprs, net.appr_origin, net.appr_stop, net.appr_box, net.appr_first,
                    net.appr_link_in, tr.link_count, tr.occ, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_mv,
                    tr.link_in, obs)
        rvd_parallel(obs.xlo, obs.xhi, obs.vlo, obs.vhi, obs.xp, obs.vp, obs.turn, obs.n, obs.last_n, obs.last_in,
                     obs.epoch, obs.seen_n, obs.seen_in, obs.seen_cell, obs.seen_speed, obs.seen_turn, obs.stop,
                     obs.vmax_lo, obs.vmax_hi, obs.free_speed, interval, obs.movements)
    else:
        rvd_update(net.lane_cell, net.lane_apprs, net.appr_origin, net.appr_stop, net.appr_box, net.appr_first,
                   net.appr_link_in, tr.link_count, tr.occ, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_mv,
                   tr.link_in, obs, interval)


@inline_kernel
def _put(xlo, xhi, vlo, vhi, xp, vp, a, k, cell, v, vmax_lo, vmax_hi):
    """Vehicle ``k`` of row ``a`` is at ``cell`` with speed ``v``: both interval endpoints and the
    point estimate there, each velocity clipped to its endpoint's v_max."""
    xlo[a, k] = cell
    xhi[a, k] = cell
    vlo[a, k] = min(v, vmax_lo)
    vhi[a, k] = min(v, vmax_hi)
    xp[a, k] = cell
    vp[a, k] = v


@inline_kernel
def _observe_vehicle(obs, a, cell, v, lv_mv, lane, r, queue):
    """VSN: the vehicle in slot ``r`` of ``lane``, at ``cell`` with speed ``v``, joins the back of
    row ``a`` (with ``queue``, at most a cell behind the row's last vehicle; with
    ``obs.movements``, with its turn)."""
    k = obs.n[a]
    if queue and k > 0:
        cell = min(cell, obs.xlo[a, k - 1] - 1)
    _put(obs.xlo, obs.xhi, obs.vlo, obs.vhi, obs.xp, obs.vp, a, k, cell, v, obs.vmax_lo, obs.vmax_hi)
    if obs.movements:
        obs.turn[a, k] = obs.mv_turn[lv_mv[lane, r]]
    obs.n[a] = k + 1


@kernel
def vsn_observe(lane_appr, appr_origin, lane_head, lane_count, lv_pos, lv_vel, lv_mv, obs):
    """VSN: the exact state of every incoming link. Walks every lane front to back and copies
    the vehicles on incoming links into the observation (front first per approach; with
    ``obs.movements``, their turns); with pockets, :func:`vsn_observe_lines`."""
    obs.n[:] = 0
    for a in range(obs.n.shape[0]):
        obs.epoch[a] += 1
    cap = lv_pos.shape[1]
    for lane in range(lane_count.shape[0]):
        r = lane_head[lane]
        for _ in range(lane_count[lane]):
            x = lv_pos[lane, r]
            a = lane_appr[lane, x]
            if a >= 0:
                _observe_vehicle(obs, a, x - appr_origin[a], lv_vel[lane, r], lv_mv, lane, r, False)
            r = r + 1 if r + 1 < cap else 0


@kernel
def vsn_observe_lines(lane_appr, appr_origin, lane_len, lane_head, lane_count, lv_pos, lv_vel, lv_mv, obs):
    """:func:`vsn_observe` with left-turn pockets: a row per stop line. A pocket line's row
    holds its pocket's vehicles (pocket cell j is beside link cell ``stop`` − P + j), then the
    left turns behind them still on the lane, so the pockets are walked first; a left turn
    standing beside the pocket's full first cell is placed a cell behind it (a queue), except
    for a coupled model (``obs.taper``), which reads it on the taper (:mod:`core.interval_pair`)."""
    obs.n[:] = 0
    for a in range(obs.n.shape[0]):
        obs.epoch[a] += 1
    cap = lv_pos.shape[1]
    n_lanes, n_pockets, n_appr = lane_count.shape[0], obs.pocket_link.shape[0], appr_origin.shape[0]
    n_main = n_lanes - n_pockets
    for lane in range(n_main, n_lanes):  # the pockets (lanes after the grid's, one per approach)
        r = lane_head[lane]
        p = lane_len[lane] - 2
        for _ in range(lane_count[lane]):
            x = lv_pos[lane, r]
            if x < p:
                _observe_vehicle(obs, n_appr + lane - n_main, x + obs.stop - p, lv_vel[lane, r], lv_mv, lane, r, False)
            r = r + 1 if r + 1 < cap else 0
    for lane in range(n_main):
        r = lane_head[lane]
        for _ in range(lane_count[lane]):
            x = lv_pos[lane, r]
            a = lane_appr[lane, x]
            if a >= 0:
                left = obs.mv_turn[lv_mv[lane, r]] == LEFT  # still on the lane: its pocket line's
                _observe_vehicle(obs, n_appr + a if left else a, x - appr_origin[a], lv_vel[lane, r], lv_mv, lane, r,
                                 left and obs.taper == 0)
            r = r + 1 if r + 1 < cap else 0


@inline_kernel
def _advance_estimate(xlo, xhi, vlo, vhi, xp, vp, a, n, stop, vmax_lo, vmax_hi, free_speed, interval):
    """One second of the agent's real-time model of approach ``a`` (stop line held closed).
    The point estimate's speed ``vp`` is the distance it advanced (0: it stands)."""
    if interval:
        endpoint_step(xlo, vlo, a, n, vmax_lo, stop, True)
        endpoint_step(xhi, vhi, a, n, vmax_hi, stop, True)
    else:
        limit = stop - 1.0
        for k in range(n):
            x = min(xp[a, k] + free_speed, limit)
            vp[a, k] = x - xp[a, k]
            xp[a, k] = x
            limit = x - 1.0


@inline_kernel
def _drop_front(xlo, xhi, vlo, vhi, xp, vp, turn, a, n, count, movements):
    """``count`` vehicles crossed the stop line: the front ones leave the estimate."""
    count = min(count, n)
    if count <= 0:
        return n
    for k in range(n - count):
        xlo[a, k] = xlo[a, k + count]
        xhi[a, k] = xhi[a, k + count]
        vlo[a, k] = vlo[a, k + count]
        vhi[a, k] = vhi[a, k + count]
        xp[a, k] = xp[a, k + count]
        vp[a, k] = vp[a, k + count]
        if movements:
            turn[a, k] = turn[a, k + count]
    return n - count


@inline_kernel
def _keep_ahead(x, row, first, n, cell):
    """Vehicles ``first`` … n − 1 of ``row`` (front first) moved up, where the estimate had them
    behind, to lie ahead of ``cell`` and each ahead of the one behind it: an entry event proves
    that the vehicles ahead of the newest are beyond its cell."""
    behind = cell
    for k in range(n - 1, first - 1, -1):
        x[row, k] = max(x[row, k], behind + 1)
        behind = x[row, k]


@inline_kernel
def _append(xlo, xhi, vlo, vhi, xp, vp, turn, a, n, cell, speed, turn_seen, vmax_lo, vmax_hi, first_lo=0, first_hi=0):
    """An entry event: a vehicle at ``cell`` with ``speed`` (and turn indication ``turn_seen``)
    joins the back of the estimate; vehicles ahead are moved up if the estimate had them behind
    it (those from ``first_lo`` / ``first_hi`` of each endpoint: a coupled pocket row's
    vehicles on the lane, not those in the pocket beside it)."""
    if n >= xlo.shape[1]:
        return n
    _put(xlo, xhi, vlo, vhi, xp, vp, a, n, cell, speed, vmax_lo, vmax_hi)
    turn[a, n] = turn_seen
    _keep_ahead(xlo, a, first_lo, n, xlo[a, n])
    _keep_ahead(xhi, a, first_hi, n, xhi[a, n])
    _keep_ahead(xp, a, 0, n, xp[a, n])
    return n + 1


@inline_kernel
def lane_in_box(occ, lane_cell, lane, stop, cells):
    """How many of ``lane``'s own vehicles are in the ``cells`` junction cells from lane index
    ``stop`` on (an approach's box: ``appr_stop``, ``appr_box``; a crossing or handed-over
    vehicle there is another lane's)."""
    n = 0
    for b in range(cells):
        if occ[lane_cell[lane, stop + b]] == lane:
            n += 1
    return n


@kernel
def lane_lead_count(occ, lane_cell, lane_apprs, appr_first, lane):
    """How many of ``lane``'s own vehicles are on the junction cells it starts with, before
    its first link (a lane that starts inside a junction; none on the grid): the back of its
    queue. A kernel of its own, called, not inlined into its three callers (one copy of its
    code to compile; a cold SOC_2M compile measured 67.6 s this way against 83.5 s inlined, in
    one noisy pair of runs)."""
    a = lane_apprs[lane, 0]
    # 0 as an int32, the type of appr_stop's entries: lane_in_box keeps one specialisation
    return lane_in_box(occ, lane_cell, lane, np.int32(0), appr_first[a]) if a >= 0 else 0


@kernel
def count_links(lane_cell, lane_apprs, appr_origin, appr_stop, appr_box, appr_first, appr_link_in, link_count, occ,
                lane_head, lane_count, lv_pos, lv_vel, lv_mv, link_in, obs):
    """What the road-side detectors see, per approach: the vehicles on its incoming link and
    the newest of them (and how many have entered the link so far, ``link_in``: turning
    vehicles join a link whatever their age), without walking every vehicle. A lane's queue
    holds, from its back, the vehicles of the junction cells it starts with (a lane that starts
    inside a junction), of its first link, of its first box, of its second link, …; the link
    counts and the box cells' occupancy (:func:`lane_in_box`) give where
    each link's newest vehicle sits (and its turn at the link's box, which a detector with turn
    indication reports)."""
    cap = lv_pos.shape[1]
    seen_n, seen_in, seen_cell, seen_speed = obs.seen_n, obs.seen_in, obs.seen_cell, obs.seen_speed
    for lane in range(lane_count.shape[0]):
        behind = lane_lead_count(occ, lane_cell, lane_apprs, appr_first, lane)  # upstream of the link looked at
        n = lane_count[lane]
        for j in range(lane_apprs.shape[1]):
            a = lane_apprs[lane, j]
            if a < 0:
                break
            c = link_count[appr_link_in[a]]
            seen_n[a] = c
            if c > 0:
                r = lane_head[lane] + n - 1 - behind
                if r >= cap:
                    r -= cap
                seen_in[a] = link_in[appr_link_in[a]]
                seen_cell[a] = lv_pos[lane, r] - appr_origin[a]
                seen_speed[a] = lv_vel[lane, r]
                if obs.movements or obs.pocket_link.shape[0] > 0:
                    obs.seen_turn[a] = obs.mv_turn[lv_mv[lane, r]]  # a detector with turn indication
            behind += c + lane_in_box(occ, lane_cell, lane, appr_stop[a], appr_box[a])


@inline_kernel
def rvd_line(r, entered, crossed, cell, speed, turn_seen, xlo, xhi, vlo, vhi, xp, vp, turn, est_n, epoch, stop,
             vmax_lo, vmax_hi, free_speed, interval, movements, advanced=False, taper=0):
    """RVD for row ``r``: advance its estimate by the second just simulated, then apply its
    detector events: ``crossed`` vehicles crossed its stop line, and with ``entered`` a
    vehicle at ``cell`` with ``speed`` (and turn ``turn_seen``) joined it. ``advanced``: the
    estimate has moved already (a coupled approach, :func:`rvd_pocket_approach`); with ``taper``
    > 0 the row is a coupled pocket row (:func:`core.interval_pair.pocket_split`)."""
    n = est_n[r]
    if n > 0 and not advanced:
        _advance_estimate(xlo, xhi, vlo, vhi, xp, vp, r, n, stop, vmax_lo, vmax_hi, free_speed, interval)
    n = _drop_front(xlo, xhi, vlo, vhi, xp, vp, turn, r, n, crossed, movements)
    if entered:
        first_lo, first_hi = 0, 0
        if taper > 0:
            first_lo, first_hi = pocket_split(xlo, r, n, taper), pocket_split(xhi, r, n, taper)
        n = _append(xlo, xhi, vlo, vhi, xp, vp, turn, r, n, cell, speed, turn_seen, vmax_lo, vmax_hi, first_lo,
                    first_hi)
    if entered or crossed > 0:
        epoch[r] += 1
    est_n[r] = n


@inline_kernel
def rvd_approach(a, xlo, xhi, vlo, vhi, xp, vp, turn, est_n, last_n, last_in, epoch, seen_n, seen_in, seen_cell,
                 seen_speed, seen_turn, stop, vmax_lo, vmax_hi, free_speed, interval, movements):
    """RVD for approach ``a``: its detector events (``seen_*``, :func:`count_links`) applied to
    its estimate (:func:`rvd_line`)."""
    entered = seen_n[a] > 0 and seen_in[a] > last_in[a]  # the newest vehicle is new: someone entered
    crossed = last_n[a] + (1 if entered else 0) - seen_n[a]
    rvd_line(a, entered, crossed, seen_cell[a], seen_speed[a], seen_turn[a], xlo, xhi, vlo, vhi, xp, vp, turn, est_n,
             epoch, stop, vmax_lo, vmax_hi, free_speed, interval, movements)
    if entered:
        last_in[a] = seen_in[a]
    last_n[a] = seen_n[a]


@inline_kernel
def rvd_pocket_approach(a, n_appr, lane_link, link_count, link_in, obs, interval):
    """RVD for approach ``a`` with a left-turn pocket: two stop lines, two rows. An entering
    vehicle joins the row of its turn (the entry detector's turn indication: left turns the
    pocket line's); each row loses the vehicles its own stop-line detector counts (the lane's:
    those that left the link less those that moved into the pocket, ``link_in`` of the
    pocket's link). With ``obs.taper`` (the interval estimate of ``pocket_queues = coupled``)
    both rows advance together (:func:`core.interval_pair.pair_advance`), and an entry moves
    the other row's vehicles on the lane ahead of the newest too."""
    pocket_link = obs.pocket_link[a]
    entered = obs.seen_n[a] > 0 and obs.seen_in[a] > obs.last_in[a]
    left = entered and obs.seen_turn[a] == LEFT
    out_lane = link_in[lane_link] - link_count[lane_link] - link_in[pocket_link]
    out_pocket = link_in[pocket_link] - link_count[pocket_link]
    k = n_appr + a
    taper = obs.taper if interval else 0
    if taper > 0:  # the coupled interval estimate: both rows advance together (core.interval_pair)
        pair_advance(obs.xlo, obs.vlo, a, k, obs.n[a], obs.n[k], obs.vmax_lo, obs.stop, taper)
        pair_advance(obs.xhi, obs.vhi, a, k, obs.n[a], obs.n[k], obs.vmax_hi, obs.stop, taper)
    for r, joins, out in ((a, entered and not left, out_lane), (k, left, out_pocket)):
        rvd_line(r, joins, out - obs.last_out[r], obs.seen_cell[a], obs.seen_speed[a], obs.seen_turn[a], obs.xlo,
                 obs.xhi, obs.vlo, obs.vhi, obs.xp, obs.vp, obs.turn, obs.n, obs.epoch, obs.stop, obs.vmax_lo,
                 obs.vmax_hi, obs.free_speed, interval, obs.movements, taper > 0, taper if r == k else 0)
        obs.last_out[r] = out
    if taper > 0 and entered:  # the vehicles of the other row on the lane are ahead of the newest too
        other = a if left else k
        first_lo = pocket_split(obs.xlo, k, obs.n[k], taper) if other == k else 0
        first_hi = pocket_split(obs.xhi, k, obs.n[k], taper) if other == k else 0
        _keep_ahead(obs.xlo, other, first_lo, obs.n[other], obs.seen_cell[a])
        _keep_ahead(obs.xhi, other, first_hi, obs.n[other], obs.seen_cell[a])
    if entered:
        obs.last_in[a] = obs.seen_in[a]
    obs.last_n[a] = obs.seen_n[a]


@kernel
def rvd_update(lane_cell, lane_apprs, appr_origin, appr_stop, appr_box, appr_first, appr_link_in, link_count, occ,
               lane_head, lane_count, lv_pos, lv_vel, lv_mv, link_in, obs, interval):
    """RVD: advance the estimate by the second just simulated, then apply its events."""
    count_links(lane_cell, lane_apprs, appr_origin, appr_stop, appr_box, appr_first, appr_link_in, link_count, occ,
                lane_head, lane_count, lv_pos, lv_vel, lv_mv, link_in, obs)
    n_appr = appr_link_in.shape[0]
    if obs.pocket_link.shape[0] > 0:
        for a in range(n_appr):
            rvd_pocket_approach(a, n_appr, appr_link_in[a], link_count, link_in, obs, interval)
        return
    for a in range(n_appr):
        rvd_approach(a, obs.xlo, obs.xhi, obs.vlo, obs.vhi, obs.xp, obs.vp, obs.turn, obs.n, obs.last_n,
                     obs.last_in, obs.epoch, obs.seen_n, obs.seen_in, obs.seen_cell, obs.seen_speed, obs.seen_turn,
                     obs.stop, obs.vmax_lo, obs.vmax_hi, obs.free_speed, interval, obs.movements)


@kernel
def rvd_one(a, xlo, xhi, vlo, vhi, xp, vp, turn, est_n, last_n, last_in, epoch, seen_n, seen_in, seen_cell,
            seen_speed, seen_turn, stop, vmax_lo, vmax_hi, free_speed, interval, movements):
    """:func:`rvd_approach` as a call of its own (the body of :func:`rvd_parallel`'s loop)."""
    rvd_approach(a, xlo, xhi, vlo, vhi, xp, vp, turn, est_n, last_n, last_in, epoch, seen_n, seen_in, seen_cell,
                 seen_speed, seen_turn, stop, vmax_lo, vmax_hi, free_speed, interval, movements)
    return 0


@parallel_kernel
def rvd_parallel(xlo, xhi, vlo, vhi, xp, vp, turn, est_n, last_n, last_in, epoch, seen_n, seen_in, seen_cell,
                 seen_speed, seen_turn, stop, vmax_lo, vmax_hi, free_speed, interval, movements):
    """:func:`rvd_update`'s approach loop on numba's threads (after :func:`count_links`)."""
    for a in prange(est_n.shape[0]):
        rvd_one(prange_index(a), xlo, xhi, vlo, vhi, xp, vp, turn, est_n, last_n, last_in, epoch, seen_n, seen_in,
                seen_cell, seen_speed, seen_turn, stop, vmax_lo, vmax_hi, free_speed, interval, movements)
    return 0
