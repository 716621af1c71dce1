"""The interval model of an approach with a left-turn pocket: its lane and its pocket stepped
together, coupled at the taper (the reading ``pocket_queues = coupled``; docs/model.md,
"Turn pockets").

An approach with a pocket (:mod:`core.network.pockets`) is two rows of the observation
(:mod:`core.detection`): row ``a`` its straight and right-turning vehicles, row ``k`` =
``n_approaches + a`` its left turns, front first, in link coordinates (pocket cell j is beside
link cell ``stop − P + j``; the *taper*, link cell ``stop − P``, is the lane cell beside the
pocket's first). The row of left turns holds first the vehicles in the pocket, then those still
on the lane (:func:`pocket_split`). One update of one endpoint (:func:`pair_step`), as the
plant moves them (:mod:`core.ca`, :func:`core.turns.hand_over`):

* the pocket's vehicles follow each other to the pocket's stop line, closed while its plan is
  red;
* the lane's vehicles — row ``a``'s and the left turns not yet in the pocket — are one FIFO,
  ordered by position (a left turn ahead of a straight vehicle in the same cell, the one tie an
  observation can hold): each follows the vehicle ahead of it on the lane, whichever row it
  belongs to; a straight or right-turning vehicle stops at the lane's stop line while its plan
  is red, a left turn at the taper;
* at the end of the update, a left turn standing on the taper moves into the pocket if the
  pocket's first cell is free, in place by position and with its speed; while the pocket is
  full it waits there and holds up the lane behind it (spill-back).

:func:`pair_zeros`, :func:`pair_clear_time`, :func:`pair_standing` are the agents' S, clear
time and waiting count of one approach (:mod:`core.controllers.pocket_model`),
:func:`pair_green_needed` and :func:`pair_waiting` an intersection's G_α and SOC_M's N_α,
:func:`pair_advance` the RVD estimate's second.

Each endpoint is the deterministic rule of eqs. 1–2 (:func:`core.interval.endpoint_velocity`),
no randomization, as in :mod:`core.interval`; where no left turn is on the lane, the two rows
move exactly as :func:`core.interval.endpoint_step` moves them apart (tested). :func:`pair_step`
is a kernel of its own, called by the others (inlined into each it compiled several times over:
a cold start of SOC_2M took about a minute longer).
"""

from __future__ import annotations

from core.interval import _FAR, endpoint_velocity
from core.jit import inline_kernel, kernel

_NEVER = 1 << 30  # a line that stays red: its first green step


@inline_kernel
def pocket_split(x, row, n, taper):
    """How many of the row's left turns (front first) are in the pocket: the front ones at or
    beyond the taper, each strictly behind the one ahead; the first that is not (behind the
    taper, or on the taper beside the pocket's last vehicle, waiting for it to move on) is on
    the lane, and so is every one behind it."""
    k = 0
    while k < n and x[row, k] >= taper and (k == 0 or x[row, k] < x[row, k - 1]):
        k += 1
    return k


@kernel
def pair_step(x, v, rl, nl, rk, nk, kp, vmax, stop, taper, lane_closed, pocket_closed):
    """One update of one endpoint of an approach with a pocket (module docstring): the ``nl``
    vehicles of row ``rl`` (straight and right) and the ``nk`` of row ``rk`` (left turns, the
    first ``kp`` in the pocket). Returns (vehicles of ``rl`` with v = 0, those of ``rk``, the
    left turns now in the pocket)."""
    zl, zk = 0, 0
    lead = _FAR
    for k in range(kp):  # the pocket: a queue to its own line
        xo = x[rk, k]
        vk = endpoint_velocity(xo, v[rk, k], lead, pocket_closed, stop, vmax)
        lead = xo
        x[rk, k] = xo + vk
        v[rk, k] = vk
        if vk == 0:
            zk += 1
    lead = _FAR
    i, j = 0, kp
    while i < nl or j < nk:  # the lane: both rows' vehicles on it, one FIFO by position
        if j < nk and (i >= nl or x[rk, j] >= x[rl, i]):
            xo = x[rk, j]   # a left turn: it drives up to the taper (never beyond it)
            vk = endpoint_velocity(xo, v[rk, j], max(lead, xo + 1), True, max(taper + 1, xo + 1), vmax)
            x[rk, j] = xo + vk
            v[rk, j] = vk
            if vk == 0:
                zk += 1
            j += 1
        else:
            xo = x[rl, i]
            vk = endpoint_velocity(xo, v[rl, i], max(lead, xo + 1), lane_closed, stop, vmax)
            x[rl, i] = xo + vk
            v[rl, i] = vk
            if vk == 0:
                zl += 1
            i += 1
        lead = xo
    if kp < nk and x[rk, kp] == taper and (kp == 0 or x[rk, kp - 1] > taper):
        kp += 1  # from the taper into the pocket's first cell, which is free
    return zl, zk, kp


@inline_kernel
def pair_load(x0, v0, a, k, nl, nk, vmax, taper, x, v):
    """Copy approach rows ``a`` (lane) and ``k`` (left turns) into scratch rows 0 and 1, speeds
    clipped to ``vmax``; a left turn on the lane is at the taper at most. Returns the left
    turns in the pocket (:func:`pocket_split`)."""
    for j in range(nl):
        x[0, j] = x0[a, j]
        v[0, j] = min(v0[a, j], vmax)
    kp = pocket_split(x0, k, nk, taper)
    for j in range(nk):
        x[1, j] = x0[k, j] if j < kp else min(x0[k, j], taper)
        v[1, j] = min(v0[k, j], vmax)
    return kp


@inline_kernel
def pair_zeros(x0, v0, a, k, nl, nk, vmax, stop, taper, green_lane, green_pocket, h_lane, h_pocket, x, v):
    """S of one endpoint for an approach with a pocket: its zero-velocity (vehicle, step) pairs,
    row ``a``'s over t = 0 … ``h_lane``, row ``k``'s over t = 0 … ``h_pocket`` (each stream its
    own horizon, as :func:`core.controllers.interval_model.interval_costs`); the lane's line is
    red for t < ``green_lane``, the pocket's for t < ``green_pocket``. ``x``, ``v``: scratch
    of shape (2, ≥ n)."""
    kp = pair_load(x0, v0, a, k, nl, nk, vmax, taper, x, v)
    zeros = 0
    for t in range(max(h_lane, h_pocket) + 1):
        zl, zk, kp = pair_step(x, v, 0, nl, 1, nk, kp, vmax, stop, taper, t < green_lane, t < green_pocket)
        if t <= h_lane:
            zeros += zl
        if t <= h_pocket:
            zeros += zk
    return zeros


@inline_kernel
def _crossed(x, nl, nk, open_lane, open_pocket, stop):
    """Vehicles of the open rows (scratch rows 0 and 1) beyond their stop line."""
    c = 0
    for j in range(nl if open_lane else 0):
        if x[0, j] >= stop:
            c += 1
    for j in range(nk if open_pocket else 0):
        if x[1, j] >= stop:
            c += 1
    return c


@inline_kernel
def _all_stand(x, v, nl, nk, stop):
    """Whether every vehicle before its stop line (scratch rows 0 and 1) stood in the last update."""
    for j in range(nl):
        if x[0, j] < stop and v[0, j] > 0:
            return False
    for j in range(nk):
        if x[1, j] < stop and v[1, j] > 0:
            return False
    return True


@inline_kernel
def pair_clear_time(x0, v0, a, k, nl, nk, vmax, stop, taper, open_lane, open_pocket, green_from, max_steps, x, v):
    """Green time an endpoint needs until every vehicle of the rows an action opens
    (``open_lane``, ``open_pocket``) that it can serve has crossed its line: red for
    t < ``green_from``, then those lines green, the others red throughout (as
    :func:`core.interval.endpoint_clear_time`, by stepping; at most ``max_steps``).

    Vehicles the plan holds for good are not served by it (as a held turn holds the lane
    behind it, :func:`core.controllers.frame.green_run`): a lane behind a left turn waiting at
    the taper of a full pocket whose line stays red. Once the lines no longer change (t ≥
    ``green_from``) and no vehicle before its line has moved for two updates, nothing ever
    moves again (the rule is deterministic and the vehicles beyond the lines drive on, so a
    vehicle that stood behind one of them moves within an update); the time is then that of
    the last crossing so far.
    """
    if not ((open_lane and nl > 0) or (open_pocket and nk > 0)):
        return 0
    kp = pair_load(x0, v0, a, k, nl, nk, vmax, taper, x, v)
    total = (nl if open_lane else 0) + (nk if open_pocket else 0)
    crossed = _crossed(x, nl, nk, open_lane, open_pocket, stop)
    last, still = 0, 0
    for t in range(green_from + max_steps):
        if crossed == total:
            return max(0, t - green_from)
        red = t < green_from
        kp = pair_step(x, v, 0, nl, 1, nk, kp, vmax, stop, taper, red or not open_lane, red or not open_pocket)[2]
        now = _crossed(x, nl, nk, open_lane, open_pocket, stop)
        if now > crossed:
            crossed, last = now, t + 1
        still = still + 1 if t >= green_from and _all_stand(x, v, nl, nk, stop) else 0
        if still == 2:
            return min(max(0, last - green_from), max_steps)
    return max_steps


@inline_kernel
def pair_standing(x0, v0, a, k, nl, nk, vmax, stop, taper, green_lane, green_pocket, steps, count_lane,
                  count_pocket, x, v):
    """Vehicles of the counted rows standing after ``steps`` updates (SOC_M's waiting count,
    as :func:`core.interval.endpoint_waiting`): the lane's line red for t < ``green_lane``,
    the pocket's for t < ``green_pocket``."""
    if steps <= 0:
        return 0
    kp = pair_load(x0, v0, a, k, nl, nk, vmax, taper, x, v)
    zl, zk = 0, 0
    for t in range(steps):
        zl, zk, kp = pair_step(x, v, 0, nl, 1, nk, kp, vmax, stop, taper, t < green_lane, t < green_pocket)
    return (zl if count_lane else 0) + (zk if count_pocket else 0)


@inline_kernel
def pair_advance(x, v, a, k, nl, nk, vmax, stop, taper):
    """One second of the RVD interval estimate of an approach with a pocket, in place (both
    stop lines held closed, :mod:`core.detection`)."""
    pair_step(x, v, a, nl, k, nk, pocket_split(x, k, nk, taper), vmax, stop, taper, True, True)


@kernel
def pair_green_needed(i, action, int_lines, line_serving, obs_n, xs, vs, vmax, stop, taper, tau_a, cap, sx, sv):
    """G^e of one endpoint at intersection ``i`` (the coupled model's G_α of T(α) and of SOC_M's
    eq. 12): green steps until every vehicle on the lines ``action`` opens that it can serve has
    crossed (each approach's lane and pocket together, red for ``tau_a`` first; a lane held for
    good is not served, :func:`pair_clear_time`), at least one decision step, at most ``cap``."""
    n_appr = obs_n.shape[0] // 2
    g = 0
    for d in range(int_lines.shape[1]):
        a = int_lines[i, d]
        if a < 0 or a >= n_appr:
            continue
        k = a + n_appr
        g = max(g, pair_clear_time(xs, vs, a, k, obs_n[a], obs_n[k], vmax, stop, taper, line_serving[a, action],
                                   line_serving[k, action], tau_a, cap, sx, sv))
    return max(g, 1)


@kernel
def pair_waiting(i, action, int_lines, line_serving, obs_n, xs, vs, vmax, stop, taper, green_from, steps, sx, sv):
    """N^e of SOC_M at intersection ``i``, coupled: the vehicles of one endpoint on the lines
    ``action`` keeps red standing after ``steps`` updates, the lines it opens green from
    ``green_from`` (each approach's lane and pocket together, :func:`pair_standing`)."""
    n_appr = obs_n.shape[0] // 2
    waiting = 0
    for d in range(int_lines.shape[1]):
        a = int_lines[i, d]
        if a < 0 or a >= n_appr:
            continue
        k = a + n_appr
        open_lane, open_pocket = line_serving[a, action], line_serving[k, action]
        if (open_lane or obs_n[a] == 0) and (open_pocket or obs_n[k] == 0):
            continue  # nobody waits on this approach under the action
        waiting += pair_standing(xs, vs, a, k, obs_n[a], obs_n[k], vmax, stop, taper,
                                 green_from if open_lane else _NEVER, green_from if open_pocket else _NEVER, steps,
                                 not open_lane, not open_pocket, sx, sv)
    return waiting
