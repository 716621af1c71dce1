"""Algorithm 1's rules shared by every traffic model of the predictive agents.

The approaches an action serves and those it keeps red are network data
(``act_appr[i, α]`` / ``act_wait[i, α]``, -1 padded, :mod:`core.network`), so these kernels
hold no assumption about how many actions an intersection has.

Definitions the paper leaves open (docs/model.md, "Agents"): for action α with served streams
S(α) and waiting streams W(α), τ_α = 0 for the current action and τ otherwise; Δw_α =
(vehicles known on the current action's streams) × τ for a switch, 0 for the current action;
T(α) = r_α + τ_α + G_α (eq. 13) for another action with vehicles to serve, 0 otherwise
(T(α^C) = 0 as in the paper). Each of these is one kernel, used by every model.
"""

from __future__ import annotations

from core.jit import inline_kernel, kernel


@inline_kernel
def served_count(i, action, act_appr, obs_n):
    """Vehicles the agent knows on the approaches ``action`` serves at intersection ``i``."""
    count = 0
    for k in range(act_appr.shape[2]):
        a = act_appr[i, action, k]
        if a < 0:
            break
        count += obs_n[a]
    return count


@inline_kernel
def has_window(i, action, current, act_appr, obs_n):
    """Whether T(α) is defined: another action than the current one, with vehicles to serve
    (T(α^C) = 0, and an action with nothing to serve has no deadline)."""
    return action != current and served_count(i, action, act_appr, obs_n) > 0


@inline_kernel
def eq13_window(red_time, i, action, tau_a, g):
    """Eq. 13: T(α) = r_α + τ_α + G_α (r_α the preceding red time, ``red_time``)."""
    return red_time[i, action] + tau_a + g


@inline_kernel
def switch_back_delay(i, action, current, act_appr, obs_n, tau):
    """Δw_α of eq. 12: the vehicles known on the current action's streams each lose one more
    setup time when the agent switches back; 0 for the current action."""
    return 0.0 if action == current else served_count(i, current, act_appr, obs_n) * tau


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
