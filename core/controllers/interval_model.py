"""The interval microscopic model of SOC_2, SOC_M and SOC_2M (paper §4.2, SPEC §4).

Each approach's vehicles are simulated twice, once per endpoint of the interval estimate
(v_max⁻ and v_max⁺, :mod:`core.interval`), under each action's plan: the approaches it serves
green (after the setup time if it switches), the others red.

* :func:`interval_costs` — SOC_2 / SOC_2M: C(α) = [min(S⁻, S⁺), max(S⁻, S⁺)] by simulation
  (eqs. 3–6) over the per-stream horizons of §4.2;
* :func:`interval_windows` — their T(α) (eq. 13) from the model's clear times;
* :func:`interval_eq12_costs` — SOC_M: eq. 12 in interval arithmetic, G and N from the model,
  its waiting counts from recorded red runs of the RVD estimate (:func:`memo_waiting`).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions
from core.controllers.frame import eq13_window, green_run, has_window, switch_back_delay
from core.interval import (
    endpoint_clear_time,
    endpoint_standing,
    endpoint_waiting,
    endpoint_zeros,
    endpoint_zeros_red_or_switch,
    red_updates,
)
from core.interval_pair import pair_green_needed, pair_waiting
from core.jit import inline_kernel, kernel
from core.network import ALL_TURNS

WaitMemo = namedtuple(
    "WaitMemo",
    [
        "epoch",   # [approach · 2 + endpoint] the estimate's epoch when recorded (-1: none)
        "t0",      # [approach · 2 + endpoint] the step at which it was recorded
        "length",  # [approach · 2 + endpoint] red updates recorded
        "counts",  # [approach · 2 + endpoint, s] vehicles standing after s updates of red
    ],
)

MEMO_MAX_UPDATES = 256  # longest red run SOC_M records (memo_waiting); a longer query is stepped afresh


def make_wait_memo(n_approaches: int, updates: int) -> WaitMemo:
    """Room for recorded red runs of ``updates`` updates per approach and endpoint (0: none)."""
    return WaitMemo(epoch=np.full(2 * n_approaches, -1, np.int64), t0=np.zeros(2 * n_approaches, np.int64),
                    length=np.zeros(2 * n_approaches, np.int64),
                    counts=np.zeros((2 * n_approaches, updates + 1), np.int64))


@inline_kernel
def interval_costs(i, current, n_actions, int_appr, appr_serving, appr_green, appr_plain, obs_n, turn, xlo, xhi, vlo,
                   vhi, stop, vmax_lo, vmax_hi, tau, min_green, cost_lo, cost_hi, window, sx, sv, acc,
                   common_horizon):
    """C(α) for every action by simulation in the interval model (paper §4.2, SPEC §4).

    A stream green now is simulated for the minimum green, a stream red now for setup time +
    minimum green (with ``common_horizon``, the ablation's reading: every stream for setup
    time + minimum green); under α its streams get green (after the setup time if α
    switches), the others stay red. S± sums the zero-velocity pairs of every vehicle on the
    intersection's approaches; C(α) = [min(S⁻, S⁺), max(S⁻, S⁺)] (eqs. 3–6). Where a stage
    shows part of an approach's turns (not ``appr_plain``), each vehicle meets the line open or
    closed by its own turn (:func:`core.interval.endpoint_step`), under each action's plan.
    """
    m = cost_lo.shape[1]
    acc[:] = 0.0  # S⁻ of each action, then S⁺ of each action
    for d in range(int_appr.shape[1]):
        a = int_appr[i, d]
        if a < 0:                  # the row's padding (a junction of fewer approaches), at its end
            break
        n = obs_n[a]
        if n == 0:
            continue
        if not appr_plain[a]:
            # by turns: red until α's green starts (setup time if α switches), then α's turns
            horizon = tau + min_green if common_horizon or appr_green[a, current] == 0 else min_green
            for action in range(n_actions):
                green_from = 0 if action == current else tau
                green = appr_green[a, action]
                acc[action] += endpoint_zeros(xlo, vlo, a, n, vmax_lo, stop, green_from, horizon, sx, sv, turn, green)
                acc[m + action] += endpoint_zeros(xhi, vhi, a, n, vmax_hi, stop, green_from, horizon, sx, sv, turn,
                                                  green)
        else:
            plain_line_zeros(a, n, current, n_actions, appr_serving, xlo, xhi, vlo, vhi, stop, vmax_lo, vmax_hi, tau,
                             min_green, sx, sv, acc, m, common_horizon)
    for action in range(n_actions):
        lo, hi = acc[action], acc[m + action]
        decisions.set_cost(cost_lo, cost_hi, window, i, action, min(lo, hi), max(lo, hi), 0.0)


@inline_kernel
def plain_line_zeros(a, n, current, n_actions, appr_serving, xlo, xhi, vlo, vhi, stop, vmax_lo, vmax_hi, tau,
                     min_green, sx, sv, acc, m, common_horizon):
    """Adds S⁻ and S⁺ of line ``a`` (``n`` ≥ 1 vehicles, shown all its turns or none by every
    action) under each action's plan (:func:`stream_plan`) to ``acc[action]``, ``acc[m + action]``."""
    if appr_serving[a, current]:
        # green now, horizon = minimum green: stays green if kept, red if the agent switches
        for action in range(n_actions):
            green_from, horizon = stream_plan(True, True, action == current, tau, min_green, common_horizon)
            acc[action] += endpoint_zeros(xlo, vlo, a, n, vmax_lo, stop, green_from, horizon, sx, sv)
            acc[m + action] += endpoint_zeros(xhi, vhi, a, n, vmax_hi, stop, green_from, horizon, sx, sv)
    else:
        # red now, horizon = setup + minimum green: stays red under an action that keeps it
        # red, green after the setup time under one that serves it (both plans share their
        # first τ red steps)
        switch_at, horizon = stream_plan(False, True, False, tau, min_green, common_horizon)
        red, switch = endpoint_zeros_red_or_switch(xlo, vlo, a, n, vmax_lo, stop, switch_at, horizon, sx, sv)
        for action in range(n_actions):
            acc[action] += switch if appr_serving[a, action] else red
        red, switch = endpoint_zeros_red_or_switch(xhi, vhi, a, n, vmax_hi, stop, switch_at, horizon, sx, sv)
        for action in range(n_actions):
            acc[m + action] += switch if appr_serving[a, action] else red


@inline_kernel
def interval_green_needed(i, action, act_appr, appr_green, obs_n, turn, xs, vs, vmax, stop, tau_a, cap, sx, sv):
    """G^e of one endpoint (v_max = ``vmax``): green steps until every vehicle the agent knows
    that ``action`` serves (each approach's :func:`~core.controllers.frame.green_run`) has
    crossed, red for ``tau_a`` first, at least one decision step (1 s), at most ``cap``
    (:func:`core.interval.endpoint_clear_time`)."""
    g = 0
    for k in range(act_appr.shape[2]):
        a = act_appr[i, action, k]
        if a < 0:
            break
        run = green_run(turn, a, obs_n[a], appr_green[a, action])
        if run > 0:
            g = max(g, endpoint_clear_time(xs, vs, a, run, vmax, stop, tau_a, cap, sx, sv))
    return max(g, 1)


@inline_kernel
def interval_windows(i, current, n_actions, act_appr, appr_green, obs_n, turn, xlo, xhi, vlo, vhi, red_time, window,
                     stop, vmax_lo, vmax_hi, tau, cap, sx, sv, int_lines, appr_serving, taper):
    """T(α) (eq. 13) of SOC_2 and SOC_2M from their own traffic model, the interval model
    (Algorithm 1 line 7, Tab. 1): r_α + τ + G_α with G_α the larger endpoint's clear time
    (:func:`interval_green_needed`, as SOC_M's window; with ``taper`` > 0, lane and pocket
    coupled: :func:`core.controllers.pocket_model.pair_green_needed`), for another action with
    vehicles to serve, else 0."""
    for action in range(n_actions):
        t_win = 0.0
        if has_window(i, action, current, act_appr, appr_green, obs_n, turn):
            if taper > 0:
                g_lo = pair_green_needed(i, action, int_lines, appr_serving, obs_n, xlo, vlo, vmax_lo, stop, taper,
                                         tau, cap, sx, sv)
                g_hi = pair_green_needed(i, action, int_lines, appr_serving, obs_n, xhi, vhi, vmax_hi, stop, taper,
                                         tau, cap, sx, sv)
            else:
                g_lo = interval_green_needed(i, action, act_appr, appr_green, obs_n, turn, xlo, vlo, vmax_lo, stop,
                                             tau, cap, sx, sv)
                g_hi = interval_green_needed(i, action, act_appr, appr_green, obs_n, turn, xhi, vhi, vmax_hi, stop,
                                             tau, cap, sx, sv)
            t_win = eq13_window(red_time, i, action, tau, max(g_lo, g_hi))
        window[i, action] = t_win


@kernel
def interval_eq12_costs(i, current, n_actions, act_appr, act_wait, appr_green, obs_n, turn, xlo, xhi, vlo, vhi,
                        red_time, cost_lo, cost_hi, window, stop, vmax_lo, vmax_hi, tau, cap, sx, sv, acc, t, epoch,
                        memo, use_memo, int_lines, appr_serving, taper):
    """SOC_M (§5.1.4): eq. 12 in interval arithmetic, G_α and N_α from the interval model.

    Per endpoint e (v_max⁻, v_max⁺): G^e = green until every vehicle of the served streams
    has crossed (red during τ_α first), N^e = vehicles of the waiting streams standing after
    τ_α + G^e seconds of red (on an approach α serves in part, those standing after τ_α + G^e
    seconds of α's plan: red for τ_α, then α's turns, :func:`core.interval.endpoint_standing`).
    G = [min G^e, max G^e], N likewise, and with all terms ≥ 0,
    C = [N_min (τ_α + G_min) + Δw, N_max (τ_α + G_max) + Δw]. T(α) uses G_max.
    With ``use_memo`` (the RVD estimate), the stepped waiting counts come from
    :func:`memo_waiting`. With ``taper`` > 0 (pockets, ``pocket_queues = coupled``) each
    approach's lane and pocket are stepped together: G^e from
    :func:`core.interval_pair.pair_green_needed`, N^e the vehicles on the lines α keeps red
    standing after τ_α + G^e updates, the lines it opens green from τ_α
    (:func:`core.interval_pair.pair_waiting`; recorded red runs do not apply).
    """
    for action in range(n_actions):
        tau_a = 0 if action == current else tau
        for e in range(2):
            xs = xlo if e == 0 else xhi
            vs = vlo if e == 0 else vhi
            vmax = vmax_lo if e == 0 else vmax_hi
            if taper > 0:  # lane and pocket coupled (core.interval_pair)
                g = pair_green_needed(i, action, int_lines, appr_serving, obs_n, xs, vs, vmax, stop, taper, tau_a,
                                      cap, sx, sv)
                waiting = pair_waiting(i, action, int_lines, appr_serving, obs_n, xs, vs, vmax, stop, taper, tau_a,
                                       tau_a + g, sx, sv)
            else:
                g = interval_green_needed(i, action, act_appr, appr_green, obs_n, turn, xs, vs, vmax, stop, tau_a,
                                          cap, sx, sv)
                waiting = interval_waiting(i, action, e, act_appr, act_wait, appr_green, obs_n, turn, xs, vs, vmax,
                                           stop, tau_a, tau_a + g, t, epoch, memo, use_memo, sx, sv)
            acc[e] = g        # green needed per endpoint, then vehicles waiting per endpoint
            acc[2 + e] = waiting
        set_eq12_interval(i, action, current, act_appr, appr_green, obs_n, turn, tau, tau_a, acc, red_time, cost_lo,
                          cost_hi, window)


@inline_kernel
def interval_waiting(i, action, e, act_appr, act_wait, appr_green, obs_n, turn, xs, vs, vmax, stop, tau_a, steps, t,
                     epoch, memo, use_memo, sx, sv):
    """N^e of SOC_M: the vehicles of endpoint ``e`` standing after ``steps`` = τ_α + G^e updates
    on the approaches α keeps red (recorded red runs with ``use_memo``, :func:`memo_waiting`)
    and, on those it serves in part, under its plan (red for τ_α, then its turns)."""
    waiting = 0
    for k in range(act_appr.shape[2]):   # approaches α serves in part: its plan, by the turns
        a = act_appr[i, action, k]
        if a < 0:
            break
        green = appr_green[a, action]
        if green != ALL_TURNS and obs_n[a] > 0:
            waiting += endpoint_standing(xs, vs, a, obs_n[a], vmax, stop, tau_a, steps, sx, sv, turn, green)
    for k in range(act_wait.shape[2]):   # approaches α keeps red
        a = act_wait[i, action, k]
        if a < 0:
            break
        if obs_n[a] > 0:
            if use_memo and vmax > 1:
                waiting += memo_waiting(xs, vs, a, e, obs_n[a], vmax, stop, steps, t, epoch, memo, sx, sv)
            else:
                waiting += endpoint_waiting(xs, vs, a, obs_n[a], vmax, stop, steps, sx, sv)
    return waiting


@inline_kernel
def set_eq12_interval(i, action, current, act_appr, appr_green, obs_n, turn, tau, tau_a, acc, red_time, cost_lo,
                      cost_hi, window):
    """SOC_M's C(α) and T(α) from G^e (``acc[0:2]``) and N^e (``acc[2:4]``) of both endpoints:
    with all terms ≥ 0, C = [N_min (τ_α + G_min) + Δw, N_max (τ_α + G_max) + Δw]; T(α) uses G_max."""
    dw = switch_back_delay(i, action, current, act_appr, appr_green, obs_n, turn, tau)
    lo = min(acc[2], acc[3]) * (tau_a + min(acc[0], acc[1])) + dw
    hi = max(acc[2], acc[3]) * (tau_a + max(acc[0], acc[1])) + dw
    t_win = 0.0
    if has_window(i, action, current, act_appr, appr_green, obs_n, turn):
        t_win = eq13_window(red_time, i, action, tau_a, max(acc[0], acc[1]))
    decisions.set_cost(cost_lo, cost_hi, window, i, action, lo, hi, t_win)


@inline_kernel
def stream_plan(green_now, served, kept, tau, min_green, common_horizon):
    """One stream's plan under an action (paper §4.2, SPEC §4): (first green step, horizon). A
    stream green now is simulated for the minimum green (τ + minimum green with
    ``common_horizon``): green throughout under the current action (``kept``), red throughout
    if the agent switches; a stream red now for τ + minimum green: green after the setup time
    under an action that serves it (``served``), red throughout otherwise."""
    if green_now:
        horizon = tau + min_green if common_horizon else min_green
        return (0 if kept else horizon + 1), horizon
    horizon = tau + min_green
    return (tau if served else horizon + 1), horizon


@inline_kernel
def memo_waiting(xs, vs, a, e, n, vmax, stop, steps, t, epoch, memo, sx, sv):
    """:func:`core.interval.endpoint_waiting` for endpoint ``e`` of approach ``a`` at step
    ``t``, read from a recorded red run of the estimate where one applies.

    Between two of its events the RVD estimate moves by red updates of the model only
    (:mod:`core.detection`, ``epoch``), so its state at step t is the one recorded at t₀
    after t − t₀ updates of red, and the count after ``steps`` more is the recorded count
    after t − t₀ + steps. A record runs until every vehicle stands (they then stand for good)
    or for as many updates as a query can ask (τ + T_crit, at most MEMO_MAX_UPDATES; a longer
    query is stepped afresh). Any event starts a new record.
    The answers are the stepped ones exactly; only the stepping is shared.
    """
    if n == 0 or steps <= 0:
        return 0
    if steps >= memo.counts.shape[1]:  # longer than a record holds
        return endpoint_waiting(xs, vs, a, n, vmax, stop, steps, sx, sv)
    r = 2 * a + e
    counts = memo.counts
    if memo.epoch[r] == epoch[a] and t >= memo.t0[r]:
        at = t - memo.t0[r] + steps
        length = memo.length[r]
        if at <= length:
            return counts[r, at]
        if counts[r, length] == n:
            return n
    length = red_updates(xs, vs, a, n, vmax, stop, counts.shape[1] - 1, sx, sv, counts, r)[0]
    memo.epoch[r] = epoch[a]
    memo.t0[r] = t
    memo.length[r] = length
    return counts[r, min(steps, length)]
