"""SOC's queue model (§5.1.2): a constant free-flow speed and a constant saturation flow.

Vehicles are at the centres of their position estimates (SOC: the point estimate); an action's
green G_α discharges the vehicles it serves at the saturation headway, and N_α counts the
vehicles it does not serve that reach their stop line within τ_α + G_α (by approach: all of a
red one, none of a green one, and behind the served front run where a stage shows part of
the approach's turns, :func:`~core.controllers.frame.green_run`).
"""

from __future__ import annotations

from core import decisions
from core.controllers.frame import eq13_window, green_run, has_window, switch_back_delay
from core.jit import inline_kernel, kernel
from core.network import ALL_TURNS


@kernel
def queue_green_time(xlo, xhi, row, n, stop, free_speed, headway, green_from):
    """Green needed to discharge ``n`` vehicles (front first) at positions (xlo + xhi) / 2:
    vehicle k reaches the stop line at (stop − x_k) / v_free and departs at max(arrival,
    previous departure + headway); the green starts at ``green_from``. Returns last
    departure − green start (0 without vehicles)."""
    if n == 0:
        return 0.0
    pace = 1.0 / free_speed
    dep = float(green_from)
    for k in range(n):
        dep = max((stop - 0.5 * (xlo[row, k] + xhi[row, k])) * pace, dep + headway)
    return dep - green_from


@kernel
def queue_arrivals(xs, row, first, n, stop, free_speed, horizon):
    """Vehicles ``first`` … n − 1 that reach the stop line within ``horizon`` seconds at
    free-flow speed."""
    count = 0
    for k in range(first, n):
        if (stop - xs[row, k]) <= horizon * free_speed:
            count += 1
    return count


@inline_kernel
def queue_green_needed(i, action, act_appr, appr_green, obs_n, turn, xlo, xhi, stop, free_speed, headway,
                       green_from):
    """G_α of the queue model: the longest discharge of the vehicles ``action`` serves (each
    approach's :func:`~core.controllers.frame.green_run`), at least one decision step (1 s)."""
    g = 0.0
    for k in range(act_appr.shape[2]):
        a = act_appr[i, action, k]
        if a < 0:
            break
        run = green_run(turn, a, obs_n[a], appr_green[a, action])
        g = max(g, queue_green_time(xlo, xhi, a, run, stop, free_speed, headway, green_from))
    return max(g, 1.0)


@kernel
def queue_windows(i, current, n_actions, act_appr, appr_green, obs_n, turn, xlo, xhi, red_time, window, stop, tau,
                  free_speed, headway):
    """T(α) (eq. 13) for every action, with G_α from the queue model on the centres of the
    position estimates: r_α + τ + G_α for another action with vehicles to serve, else 0."""
    for action in range(n_actions):
        t_win = 0.0
        if has_window(i, action, current, act_appr, appr_green, obs_n, turn):
            g = queue_green_needed(i, action, act_appr, appr_green, obs_n, turn, xlo, xhi, stop, free_speed,
                                   headway, tau)
            t_win = eq13_window(red_time, i, action, tau, g)
        window[i, action] = t_win


@kernel
def queue_eq12_costs(i, current, n_actions, act_appr, act_wait, appr_green, obs_n, turn, xp, red_time, cost_lo,
                     cost_hi, window, stop, tau, free_speed, headway):
    """SOC (§5.1.2): eq. 12 with N_α, G_α from the queue model (numbers), and T(α) (eq. 13).
    N_α counts the vehicles α does not serve (behind each approach's served run) that reach
    their stop line within τ_α + G_α."""
    for action in range(n_actions):
        tau_a = 0 if action == current else tau
        g = queue_green_needed(i, action, act_appr, appr_green, obs_n, turn, xp, xp, stop, free_speed, headway,
                               tau_a)
        waiting = 0
        for k in range(act_wait.shape[2]):   # the approaches α keeps red: all their vehicles
            a = act_wait[i, action, k]
            if a < 0:
                break
            waiting += queue_arrivals(xp, a, 0, obs_n[a], stop, free_speed, tau_a + g)
        for k in range(act_appr.shape[2]):   # those it serves in part: the vehicles behind the run
            a = act_appr[i, action, k]
            if a < 0:
                break
            if appr_green[a, action] != ALL_TURNS:
                run = green_run(turn, a, obs_n[a], appr_green[a, action])
                waiting += queue_arrivals(xp, a, run, obs_n[a], stop, free_speed, tau_a + g)
        dw = switch_back_delay(i, action, current, act_appr, appr_green, obs_n, turn, tau)
        cost = waiting * (tau_a + g) + dw
        t_win = 0.0
        if has_window(i, action, current, act_appr, appr_green, obs_n, turn):
            t_win = eq13_window(red_time, i, action, tau_a, g)
        decisions.set_cost(cost_lo, cost_hi, window, i, action, cost, cost, t_win)
