"""Algorithm 1's rules shared by every traffic model of the predictive agents.

The turns each action shows green on each approach are network data (``appr_green[a, α]``;
the approaches it shows any green ``act_appr[i, α]``, the others ``act_wait[i, α]``, -1
padded: :mod:`core.network`), so these kernels hold no assumption about how many actions an
intersection has or which movements they group; where a stage shows part of an approach's
turns, the vehicles it serves there are the front run whose turns it shows
(:func:`green_run`: one lane per approach, a held vehicle blocks those behind it). The
agents pass the stop-line tables (``int_lines``, ``act_line``, ``line_green``, …:
:func:`core.network.stages.line_stage_tables`), so an "approach" here is a row of the observation,
one per stop line: the approach itself without pockets, its lane or its pocket with them.

Definitions the paper leaves open (docs/model.md, "Agents"): for action α with served streams
S(α) and waiting streams W(α), τ_α = 0 for the current action and τ otherwise; Δw_α =
(vehicles known on the current action's streams) × τ for a switch, 0 for the current action;
T(α) = r_α + τ_α + G_α (eq. 13) for another action with vehicles to serve, 0 otherwise
(T(α^C) = 0 as in the paper). Each of these is one kernel, used by every model.
"""

from __future__ import annotations

import numpy as np

from core.jit import inline_kernel, kernel
from core.network import ALL_TURNS


@inline_kernel
def green_run(turn, a, n, green):
    """Vehicles of approach ``a`` a stage can serve: the front ones whose turn it shows green
    (bits ``green``), up to the first it holds, who blocks the lane behind it (one lane per
    approach); all ``n`` or none where it shows every turn or none (no turn is read)."""
    if green == ALL_TURNS:
        return n
    if green == 0:
        return 0
    k = 0
    while k < n and (green >> turn[a, k]) & 1:
        k += 1
    return k


@inline_kernel
def served_count(i, action, act_appr, appr_green, obs_n, turn):
    """Vehicles the agent knows that ``action`` serves at intersection ``i`` (:func:`green_run`
    of each approach it shows any green, ``act_appr``)."""
    count = 0
    for k in range(act_appr.shape[2]):
        a = act_appr[i, action, k]
        if a < 0:
            break
        count += green_run(turn, a, obs_n[a], appr_green[a, action])
    return count


@inline_kernel
def has_window(i, action, current, act_appr, appr_green, obs_n, turn):
    """Whether T(α) is defined: another action than the current one, with vehicles to serve
    (T(α^C) = 0, and an action with nothing to serve has no deadline)."""
    return action != current and served_count(i, action, act_appr, appr_green, obs_n, turn) > 0


@inline_kernel
def is_finished(i, current, n_actions, act_appr, appr_green, obs_n, turn):
    """Whether the current action is finished: it serves no vehicle the agent knows while another
    action does (the reading ``empty_stage = leave`` of SOC / SOC_M)."""
    if served_count(i, current, act_appr, appr_green, obs_n, turn) > 0:
        return False
    for a in range(n_actions):
        if a != current and served_count(i, a, act_appr, appr_green, obs_n, turn) > 0:
            return True
    return False


@inline_kernel
def serving_costs(i, n_actions, act_appr, appr_green, obs_n, turn, lo, hi, acc):
    """The costs ``lo``, ``hi`` of the actions with vehicles to serve, +inf for the others
    (copies in ``acc[0 : 2 n_actions]``), for a selection that leaves a finished action: every
    rule then chooses among the actions that serve someone (Algorithm 2 finds each of them
    certainly below the finished one's +inf)."""
    sel_lo, sel_hi = acc[0:n_actions], acc[n_actions:2 * n_actions]
    for a in range(n_actions):
        if served_count(i, a, act_appr, appr_green, obs_n, turn) > 0:
            sel_lo[a], sel_hi[a] = lo[a], hi[a]
        else:
            sel_lo[a], sel_hi[a] = np.inf, np.inf
    return sel_lo, sel_hi


@inline_kernel
def eq13_window(red_time, i, action, tau_a, g):
    """Eq. 13: T(α) = r_α + τ_α + G_α (r_α the preceding red time, ``red_time``)."""
    return red_time[i, action] + tau_a + g


@inline_kernel
def switch_back_delay(i, action, current, act_appr, appr_green, obs_n, turn, tau):
    """Δw_α of eq. 12: the vehicles the current action serves each lose one more setup time
    when the agent switches; 0 for the current action."""
    return 0.0 if action == current else served_count(i, current, act_appr, appr_green, obs_n, turn) * tau


@inline_kernel
def critical_action(window, i, current, n_actions, t_crit):
    """Algorithm 1, lines 8–12: an action whose window reached T_crit, else -1 (always -1
    without a critical window, ``t_crit`` = 0)."""
    if t_crit <= 0:
        return -1
    for a in range(n_actions):
        if a != current and window[i, a] >= t_crit:
            return a
    return -1


@kernel
def argmin_keep(values, current):
    """Index of the smallest value; ties keep ``current``."""
    best = current
    for a in range(values.shape[0]):
        if values[a] < values[best]:
            best = a
    return best
