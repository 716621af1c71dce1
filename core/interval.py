"""The interval microscopic model (paper §4.1–4.3; SPEC §4) and interval ordering.

Each vehicle has a position interval [x⁻, x⁺] and a velocity pair (v⁻, v⁺). Each endpoint
is advanced by the deterministic cellular-automaton rule of eqs. 1–2 with its own maximum
velocity (v_max⁻ = 1, v_max⁺ = 2), its gap measured to the same endpoint of the vehicle
ahead or to a closed stop line; there is no randomization. The two endpoints never mix, so
one kernel (:func:`endpoint_step`) simulates one endpoint of every vehicle of a lane and is
called once per endpoint.

Conventions (SPEC §4, decoded from Fig. 1): positions are cells along the approach,
``stop_cell`` is the first cell a vehicle may not enter while red (vehicles stop in
``stop_cell − 1`` at most); a horizon of H steps counts the velocities computed for
t = 0 … H (H + 1 updates); the road beyond the stop line is empty and vehicles that cross it
stay in the model. Vehicle arrays are ordered front first.

Cost (eqs. 3–6): S± = number of (vehicle, step) pairs with v± = 0 over the horizon;
C = [min(S⁻, S⁺), max(S⁻, S⁺)].
"""

from __future__ import annotations

from typing import Optional, Sequence

import numpy as np

from core.jit import inline_kernel, kernel

VMAX_INTERVAL = (1, 2)
_FAR = 1 << 30


@inline_kernel
def endpoint_velocity(xo, vo, lead, closed, stop_cell, vmax):
    """Eqs. 1–2 for one endpoint of one vehicle at ``xo`` with velocity ``vo``: v = min(vo + 1,
    g, v_max), the gap g counting the free cells up to ``lead`` (the same endpoint of the vehicle
    ahead, at the start of the step) and, while ``closed``, up to ``stop_cell``."""
    gap = lead - xo - 1
    if closed and xo < stop_cell:
        gap = min(gap, stop_cell - xo - 1)
    return min(vo + 1, gap, vmax)


@inline_kernel
def endpoint_step(x, v, row, n, vmax, stop_cell, red, lead=_FAR, turn=None, trow=0, green=0):
    """One update (eqs. 1–2) of one endpoint of the ``n`` vehicles in ``x[row]``, ``v[row]``
    (front first; 2-D arrays and a row index, so that callers need no array views).

    v(t) = min(v(t−1) + 1, g(t), v_max); x(t+1) = x(t) + v(t). The gap g counts the free
    cells up to the same endpoint of the vehicle ahead (its position at the start of the
    step: parallel update) and, while ``red``, up to ``stop_cell``. ``lead`` is the position
    of the vehicle ahead of the first one (none by default). With ``turn`` (the vehicles'
    turns, ``turn[trow, k]``), the line is also closed to a vehicle whose turn is not among
    the ``green`` bits (a stage that shows part of the approach's movements). Returns the
    number of vehicles with v = 0 (eqs. 5–6).
    """
    zeros = 0
    leader_old = lead
    for k in range(n):
        xo = x[row, k]
        closed = red
        if turn is not None:
            closed = red or ((green >> turn[trow, k]) & 1) == 0
        vk = endpoint_velocity(xo, v[row, k], leader_old, closed, stop_cell, vmax)
        leader_old = xo
        x[row, k] = xo + vk
        v[row, k] = vk
        if vk == 0:
            zeros += 1
    return zeros


# -- a standing queue at the stop line, v_max = 2 ------------------------------------------
# Vehicles that stand nose to tail from the stop line back (x_j = stop − 1 − j, v_j = 0) move
# in closed form with v_max = 2: they stay while the line is red; from green at update g,
# vehicle j stands through update g + j − 1, moves 1 cell at update g + j and 2 cells at every
# update after (proof by induction on j: its leader is one update ahead on the same path, so
# the gap is 0, then 1, then 2 for ever). The kernels below simulate only the vehicles behind
# such a queue, with the queue's last vehicle as their leader (:func:`jam_lead`); about half
# the vehicles SOC_M predicts at high demand stand in one. (The short horizons of SOC_2 and
# SOC_2M gain nothing from it: their kernels step every vehicle.)

@inline_kernel
def jam_length(x0, v0, row, n, vmax, stop_cell):
    """Vehicles standing nose to tail from the stop line back (counted only for v_max = 2)."""
    if vmax != 2:
        return 0
    j = 0
    while j < n and x0[row, j] == stop_cell - 1 - j and v0[row, j] == 0:
        j += 1
    return j


@inline_kernel
def jam_lead(stop_cell, jam, green_from, u):
    """Position, at the start of update ``u``, of the last of ``jam`` vehicles standing at the
    stop line, green from update ``green_from`` (no vehicle if ``jam`` = 0)."""
    if jam == 0:
        return _FAR
    return stop_cell - jam + max(0, 2 * (u - green_from - jam + 1) - 1)


@inline_kernel
def _load(x0, v0, row, first, m, vmax, x, v):
    """Copy vehicles first … first + m − 1 of ``row`` into the scratch row, speeds clipped."""
    for k in range(m):
        x[0, k] = x0[row, first + k]
        v[0, k] = min(v0[row, first + k], vmax)


@inline_kernel
def endpoint_zeros(x0, v0, row, n, vmax, stop_cell, green_from, horizon, x, v, turn=None, green=0):
    """S for one endpoint: zero-velocity (vehicle, step) pairs over t = 0 … horizon.

    Vehicles are ``x0[row, :n]``, ``v0[row, :n]``. The stop line is closed (red) for
    t < ``green_from`` and open afterwards (with ``turn``, ``turn[row, :n]``: open to the
    turns among the ``green`` bits only, :func:`endpoint_step`); ``x``, ``v`` are scratch
    arrays of shape (1, ≥ n). Initial velocities are clipped to vmax.
    """
    _load(x0, v0, row, 0, n, vmax, x, v)
    zeros = 0
    for t in range(horizon + 1):
        zeros += endpoint_step(x, v, 0, n, vmax, stop_cell, t < green_from, _FAR, turn, row, green)
    return zeros


@inline_kernel
def endpoint_standing(x0, v0, row, n, vmax, stop_cell, green_from, steps, x, v, turn, green):
    """Vehicles of an endpoint standing after ``steps`` updates: red for t < ``green_from``,
    then open to the turns among the ``green`` bits (``turn[row, :n]``): SOC_M's waiting
    count on an approach a stage serves in part (:func:`endpoint_waiting` where it serves none)."""
    if n == 0 or steps <= 0:
        return 0
    _load(x0, v0, row, 0, n, vmax, x, v)
    standing = 0
    for t in range(steps):
        standing = endpoint_step(x, v, 0, n, vmax, stop_cell, t < green_from, _FAR, turn, row, green)
    return standing


@inline_kernel
def endpoint_zeros_red_or_switch(x0, v0, row, n, vmax, stop_cell, switch_at, horizon, x, v):
    """S for one endpoint under two plans that share their first ``switch_at`` red steps:
    red throughout, and red until ``switch_at`` then green. Returns (S_red, S_switch).
    The shared steps are simulated once (``x``, ``v``: scratch of shape (2, ≥ n))."""
    _load(x0, v0, row, 0, n, vmax, x, v)
    shared = 0
    for t in range(min(switch_at, horizon + 1)):
        shared += endpoint_step(x, v, 0, n, vmax, stop_cell, True)
    for k in range(n):
        x[1, k] = x[0, k]
        v[1, k] = v[0, k]
    s_red, s_switch = shared, shared
    for t in range(switch_at, horizon + 1):
        s_red += endpoint_step(x, v, 0, n, vmax, stop_cell, True)
        s_switch += endpoint_step(x, v, 1, n, vmax, stop_cell, False)
    return s_red, s_switch


@kernel
def endpoint_zeros_plan(x0, v0, n, vmax, stop_cell, red_plan, x, v):
    """As :func:`endpoint_zeros` (row 0) with an explicit red flag per step t = 0 … len(red_plan) − 1."""
    _load(x0, v0, 0, 0, n, vmax, x, v)
    zeros = 0
    for t in range(red_plan.shape[0]):
        zeros += endpoint_step(x, v, 0, n, vmax, stop_cell, red_plan[t])
    return zeros


@inline_kernel
def endpoint_clear_time(x0, v0, row, n, vmax, stop_cell, green_from, max_steps, x, v):
    """Green time an endpoint needs to let every vehicle cross the stop line.

    Red until ``green_from``, then green. Returns the number of green steps until the last
    vehicle has entered ``stop_cell`` (0 without vehicles), at most ``max_steps``.

    With v_max = 1 the result comes in closed form (:func:`unit_clear_time`). Otherwise the
    vehicles are stepped with :func:`endpoint_step`, except a queue standing at the line (in
    closed form, :func:`jam_lead`), until the last vehicle crosses or every vehicle runs
    free: at v_max with at least v_max free cells ahead, behind a vehicle that runs free
    too, it keeps v_max for ever, and the last one's remaining time follows.
    """
    if n == 0:
        return 0
    if vmax == 1:
        return unit_clear_time(x0, row, n, stop_cell, green_from, max_steps)
    jam = jam_length(x0, v0, row, n, vmax, stop_cell)
    if jam == n:  # the last vehicle moves at update green_from + n − 1 and crosses n // 2 updates later
        return min(n + n // 2, max_steps)
    m = n - jam
    _load(x0, v0, row, jam, m, vmax, x, v)
    last = m - 1
    free = 0  # vehicles 0 … free − 1 run free
    lead_free_from = green_from + jam  # the queue's last vehicle moves v_max = 2 from this update on
    for t in range(green_from + max_steps):
        if x[0, last] >= stop_cell:
            return max(0, t - green_from)
        lead = jam_lead(stop_cell, jam, green_from, t)
        if t >= lead_free_from:
            while free < m and v[0, free] + 1 >= vmax and (
                    (lead if free == 0 else x[0, free - 1]) - x[0, free] - 1 >= vmax):
                free += 1
            if free == m:
                return min(t + (stop_cell - x[0, last] + vmax - 1) // vmax - green_from, max_steps)
        endpoint_step(x, v, 0, m, vmax, stop_cell, t < green_from, lead)
    return max_steps


@inline_kernel
def endpoint_waiting(x0, v0, row, n, vmax, stop_cell, steps, x, v):
    """Vehicles of an endpoint standing (v = 0) after ``steps`` updates of red.

    With v_max = 1 the result comes in closed form (:func:`unit_red_waiting`), otherwise
    by stepping (:func:`red_updates`).
    """
    if n == 0 or steps <= 0:
        return 0
    if vmax == 1:
        return unit_red_waiting(x0, row, n, stop_cell, steps, x, v)
    return red_updates(x0, v0, row, n, vmax, stop_cell, steps, x, v)[1]


@inline_kernel
def red_updates(x0, v0, row, n, vmax, stop_cell, steps, x, v, counts=None, crow=0):
    """Up to ``steps`` updates of red for one endpoint (n ≥ 1), stepping every vehicle with
    :func:`endpoint_step` except a queue standing at the line, which stands throughout.

    Stops early once every vehicle stands: then all stand for good (each has a gap of 0 to
    a standing leader or to the line). Returns (updates done, vehicles standing after the
    last of them); with ``counts``, also the standing count after each update s = 1, 2, …
    in ``counts[crow, s]``.
    """
    jam = jam_length(x0, v0, row, n, vmax, stop_cell)
    m = n - jam
    _load(x0, v0, row, jam, m, vmax, x, v)
    lead = jam_lead(stop_cell, jam, _FAR, 0)
    stopped = jam
    for s in range(1, steps + 1):
        stopped = jam + endpoint_step(x, v, 0, m, vmax, stop_cell, True, lead)
        if counts is not None:
            counts[crow, s] = stopped
        if stopped == n:
            return s, stopped
    return steps, stopped


# -- v_max = 1 in closed form ---------------------------------------------------------------
# With v_max = 1, eqs. 1–2 read v = min(gap, 1) whatever the previous speed, so a lane evolves
# by the min-plus linear recurrence (rule 184 with a wall)
#     x_k(t+1) = min(x_k(t) + 1,  x_{k−1}(t) − 1,  stop − 1 while red and x_k(t) < stop),
# vehicles front first. Its solution is the minimum over the paths that reach (k, t): from a
# vehicle j ≤ k at t = 0, k − j hops back (one step and one cell each) and the rest of the time
# driving, x_j(0) + t − 2(k − j) for k − j ≤ t; from the red stop line into the first vehicle
# k0 still before it, at an update s < green_from, stop − 2 − 2(k − k0) + t − s. These kernels
# evaluate that minimum instead of stepping; tests/core/test_interval_closed_form.py checks
# them against endpoint_step on random lanes.

@inline_kernel
def _first_before(x0, row, n, stop_cell):
    """Index of the front-most vehicle still before the stop line (n if none)."""
    k0 = 0
    while k0 < n and x0[row, k0] >= stop_cell:
        k0 += 1
    return k0


@inline_kernel
def unit_clear_time(x0, row, n, stop_cell, green_from, max_steps):
    """:func:`endpoint_clear_time` for v_max = 1 in closed form.

    The last vehicle (k = n − 1) reaches ``stop_cell`` at the first t at which every path term
    is ≥ stop: t ≥ stop − x_j(0) + 2(n − 1 − j) for each vehicle j whose term is still below
    the stop line when it starts to count, and, while the line was red first, t ≥ green_from
    + 2(n − 1 − k0) + 1 (the queue held at the line discharges one vehicle every two steps).
    """
    if n == 0:
        return 0
    last = n - 1
    t_cross = 0
    for j in range(n):
        hops = last - j
        xj = x0[row, j]
        if xj < stop_cell + hops:
            t_cross = max(t_cross, stop_cell - xj + 2 * hops)
    k0 = _first_before(x0, row, n, stop_cell)
    if green_from >= 1 and k0 <= last:
        t_cross = max(t_cross, green_from + 2 * (last - k0) + 1)
    if t_cross < green_from + max_steps:
        return max(0, t_cross - green_from)
    return max_steps


@inline_kernel
def _unit_red_positions(x0, row, n, stop_cell, t, k0, out, orow, dq):
    """x_k(t) of every vehicle after t updates of red (v_max = 1), into ``out[orow]``.

    min over j ∈ [k − t, k] of (x_j(0) + 2j) + t − 2k is a sliding-window minimum (a
    monotone deque of indices in ``dq[0]``); the stop line adds stop − 1 − (k − k0) once
    t > k − k0.
    """
    head, tail = 0, 0
    for k in range(n):
        a_k = x0[row, k] + 2 * k
        while tail > head and x0[row, dq[0, tail - 1]] + 2 * dq[0, tail - 1] >= a_k:
            tail -= 1
        dq[0, tail] = k
        tail += 1
        if dq[0, head] < k - t:
            head += 1
        j = dq[0, head]
        pos = x0[row, j] + 2 * j + t - 2 * k
        if k >= k0 and t >= k - k0 + 1:
            pos = min(pos, stop_cell - 1 - (k - k0))
        out[orow, k] = pos


@inline_kernel
def unit_red_waiting(x0, row, n, stop_cell, steps, scratch, dq):
    """:func:`endpoint_waiting` for v_max = 1 in closed form: the vehicles whose position
    after ``steps`` updates equals the one after ``steps − 1`` (``scratch``, ``dq``: work
    arrays of shape (2, ≥ n)).

    Once ``steps − 1 ≥ n − 1`` every window reaches the front vehicle, so both positions
    come from one running (prefix) minimum of x_j(0) + 2j.
    """
    if n == 0 or steps <= 0:
        return 0
    k0 = _first_before(x0, row, n, stop_cell)
    if steps - 1 >= n - 1:
        standing = 0
        prefix = _FAR
        for k in range(n):
            prefix = min(prefix, x0[row, k] + 2 * k)
            now, before = prefix + steps - 2 * k, prefix + steps - 1 - 2 * k
            if k >= k0:
                wall = stop_cell - 1 - (k - k0)
                if steps >= k - k0 + 1:
                    now = min(now, wall)
                if steps - 1 >= k - k0 + 1:
                    before = min(before, wall)
            if now == before:
                standing += 1
        return standing
    _unit_red_positions(x0, row, n, stop_cell, steps, k0, scratch, 0, dq)
    _unit_red_positions(x0, row, n, stop_cell, steps - 1, k0, scratch, 1, dq)
    standing = 0
    for k in range(n):
        if scratch[0, k] == scratch[1, k]:
            standing += 1
    return standing


def lane_cost(cells: Sequence[int], stop_cell: int, horizon: int, vmax: tuple[int, int] = VMAX_INTERVAL,
              v0: Optional[Sequence[int]] = None, red=True) -> tuple[int, int]:
    """Cost interval of one lane (eqs. 1–6); public interface (SPEC §4).

    ``cells``: vehicle cells on the lane (any order); ``stop_cell``: first cell closed while
    red; ``horizon``: H (velocities for t = 0 … H are counted); ``red``: True, False, or one
    bool per step t = 0 … H; ``v0``: initial speeds of the vehicles in the order of ``cells``
    (default ``vmax[1]``). Returns the integer interval (lo, hi).

    >>> lane_cost([1, 3, 10], stop_cell=11, horizon=6)
    (8, 14)
    """
    cells = np.asarray(cells, np.int64)
    n = len(cells)
    speeds = np.full(n, vmax[1], np.int64) if v0 is None else np.asarray(v0, np.int64)
    if speeds.shape != cells.shape:
        raise ValueError(f"v0: expected {n} speeds, got {speeds.shape[0]}")
    if len(np.unique(cells)) != n:
        raise ValueError("cells: two vehicles in one cell")
    if isinstance(red, (bool, np.bool_)):
        plan = np.full(horizon + 1, bool(red))
    else:
        plan = np.asarray(red, np.bool_)
        if plan.shape != (horizon + 1,):
            raise ValueError(f"red: expected {horizon + 1} flags (t = 0 … {horizon}), got {plan.shape[0]}")
    order = np.argsort(-cells, kind="stable")  # front first
    x0, s0 = cells[order][None, :], speeds[order][None, :]
    x, v = np.empty((1, n), np.int64), np.empty((1, n), np.int64)
    s_lo = endpoint_zeros_plan(x0, s0, n, vmax[0], stop_cell, plan, x, v)
    s_hi = endpoint_zeros_plan(x0, s0, n, vmax[1], stop_cell, plan, x, v)
    return (int(min(s_lo, s_hi)), int(max(s_lo, s_hi)))


# -- interval ordering (eqs. 7–11) and Algorithm 2 -------------------------------------------

@inline_kernel
def certainly_less(a_lo, a_hi, b_lo, b_hi):
    """Moore (eq. 7): A < B iff a⁺ < b⁻."""
    return a_hi < b_lo


@inline_kernel
def interval_equal(a_lo, a_hi, b_lo, b_hi):
    """Moore (eq. 8): A = B iff a⁻ = b⁻ and a⁺ = b⁺."""
    return a_lo == b_lo and a_hi == b_hi


@inline_kernel
def possibly_less(a_lo, a_hi, b_lo, b_hi):
    """Ishibuchi–Tanaka (eqs. 9–10): A ≺ B iff a⁻ ≤ b⁻, a⁺ ≤ b⁺ and A ≠ B."""
    return a_lo <= b_lo and a_hi <= b_hi and not interval_equal(a_lo, a_hi, b_lo, b_hi)


@inline_kernel
def algorithm2(cost_lo, cost_hi, current):
    """Paper Algorithm 2: leave the current action only for one certainly cheaper; among
    several such, pick by the uncertain order ≺. ``cost_lo/hi`` hold one row of intervals
    (one per action, actions 0 … m−1). Returns the selected action."""
    m = cost_lo.shape[0]
    best = current
    a = 0
    while a < m and best == current:
        if certainly_less(cost_lo[a], cost_hi[a], cost_lo[current], cost_hi[current]):
            best = a
        a += 1
    while a < m:
        if possibly_less(cost_lo[a], cost_hi[a], cost_lo[best], cost_hi[best]):
            best = a
        a += 1
    return best


@inline_kernel
def choice_is_certain(cost_lo, cost_hi, chosen):
    """A choice is certain if its cost is certainly below (or equal to) every other's."""
    for a in range(cost_lo.shape[0]):
        if a == chosen:
            continue
        if not (certainly_less(cost_lo[chosen], cost_hi[chosen], cost_lo[a], cost_hi[a])
                or interval_equal(cost_lo[chosen], cost_hi[chosen], cost_lo[a], cost_hi[a])):
            return False
    return True
