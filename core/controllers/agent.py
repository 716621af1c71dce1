"""Shared parts of the paper's predictive agents (SOC, SOC_2, SOC_M, SOC_2M).

* :func:`observe` — the agent's view of its incoming links each step (VSN or RVD,
  :mod:`core.detection`).
* Algorithm 1, the decision frame: the signal skips decisions in setup time; for each action
  the agent predicts C(α) and T(α); an action whose window T(α) ≥ T_crit is executed at once
  (:func:`critical_action`), otherwise the agent's own selection rule picks (min of numbers,
  min of interval centres, or Algorithm 2) and :func:`finish_decision` records it.
* The two traffic models: the queue model of SOC (constant free-flow speed, constant
  saturation flow: :func:`queue_green_time`, :func:`queue_arrivals`) and the interval
  microscopic model (:func:`interval_costs`, eqs. 3–6 over the per-stream horizons of §4.2).

Definitions the paper leaves open (docs/model.md, "Agents"): for action α with served streams
S(α) and waiting streams W(α) (the other axis), τ_α = 0 for the current action and τ
otherwise; G_α = green time needed until every detected vehicle of S(α) has crossed, at least
one decision step (1 s); N_α = vehicles of W(α) expected to be waiting by the end of α's
execution (τ_α + G_α); Δw_α = (vehicles detected on the current action's streams) × τ for a
switch, 0 for the current action; T(α) = r_α + τ_α + G_α for another action with vehicles to
serve, 0 otherwise (T(α^C) = 0 as in the paper). G_α of T(α) comes from the agent's own traffic model
(Algorithm 1 line 7): the queue model for SOC, the interval model's clear time for SOC_2,
SOC_M and SOC_2M (:func:`interval_green_needed`, per endpoint, the larger one). The readings
the paper leaves open are named options (:data:`WINDOW`, :data:`HORIZON`, ``t_crit_s = 0``).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.calibration import SOC_SATURATION_FLOW_VEH_S
from core.params import Choice, ConfigError, Param
from core.controllers.base import Controller
from core.detection import make_observation, rvd_update, vsn_observe
from core.interval import (
    algorithm2,
    choice_is_certain,
    endpoint_clear_time,
    endpoint_waiting,
    endpoint_zeros,
    endpoint_zeros_red_or_switch,
    red_updates,
)
from core.jit import inline_kernel, kernel
from core.signals import N_ACTIONS

VSN, RVD = 0, 1

AgentState = namedtuple(
    "AgentState",
    [
        "obs",        # core.detection.Observation
        "mode",       # [5] detection (VSN/RVD), interval estimate (1) or point estimate (0), reuse of
                      #     recorded red runs under RVD (1, memo_waiting) or none (0: every query stepped),
                      #     T(α)'s traffic model (WINDOW_INTERVAL / WINDOW_QUEUE), horizons (HORIZON_*)
        "timing",     # [4] setup time τ, minimum green, T_crit (0: none), clearing cap (s)
        "queue",      # [2] SOC queue model: free-flow speed (cells/s), saturation headway (s/veh)
        "counters",   # [n_int, 2] SOTL's κ per action (unused by the predictive agents)
        "prev_action",  # [n_int] SOTL: action at the previous step
        "sotl",       # [6] SOTL: θ, μ, count cells, platoon cells, φ_min, platoon count (sotl.COUNT_*)
        "scratch_x",  # [link_cells] work arrays for the interval model
        "scratch_v",
        "acc",        # [4] accumulators: S⁻ and S⁺ per action
        "memo",       # WaitMemo: SOC_M's recorded red runs of the RVD estimate
    ],
)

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
T_CRIT = Param("t_crit_s", 120, 0, 3600, "critical time window T_crit (Algorithm 1); 0 = none", integer=True,
               unit="s")
NO_T_CRIT_CAP = 3600  # clear times are capped at T_crit (a longer window is critical anyway); without T_crit, 1 h
WINDOW = Choice("window", "interval", ("interval", "queue"),
                "traffic model of T(α)'s green time G_α (eq. 13): the interval model's clear time (Algorithm 1 "
                "line 7, Tab. 1) or SOC's queue model at the measured saturation flow")
HORIZON = Choice("horizon", "stream", ("stream", "common"),
                 "prediction horizon of the cost intervals (§4.2): per stream (green now: min green; red now: "
                 "setup + min green) or one common horizon τ + min green for every stream")
WINDOW_INTERVAL, WINDOW_QUEUE = 0, 1
HORIZON_STREAM, HORIZON_COMMON = 0, 1
VMAX_LO = Param("vmax_lo", 1, 1, 5, "lower endpoint of the interval V_max", integer=True, unit="cells/s")
VMAX_HI = Param("vmax_hi", 2, 1, 5, "upper endpoint of the interval V_max", integer=True, unit="cells/s")
SIMULATED_COST_PARAMS = (T_CRIT, VMAX_LO, VMAX_HI, WINDOW, HORIZON)  # SOC_2 and SOC_2M


def make_agent_state(controller, interval: bool, vmax=(1, 2), free_speed: float = 1.5, headway: float = 0.0,
                     sotl=(0, 0, 0, 0, 0, 0)) -> AgentState:
    scenario, net = controller.scenario, controller.network
    n_appr = len(net.arrays.appr_int)
    obs = make_observation(n_appr, net.link_cells, vmax=vmax, free_speed=free_speed)
    t_crit = controller.values.get("t_crit_s", 0)
    memo_used = getattr(controller, "cost_kind", None) == COST_INTERVAL_EQ12 and scenario.detection == "rvd" and interval
    cap = t_crit if t_crit > 0 else NO_T_CRIT_CAP
    memo_updates = min(scenario.setup_time_s + cap, MEMO_MAX_UPDATES) if memo_used else 0
    values = controller.values
    return AgentState(
        obs=obs,
        mode=np.array([VSN if scenario.detection == "vsn" else RVD, 1 if interval else 0, 1,
                       WINDOW.index(values.get("window", WINDOW.default)),
                       HORIZON.index(values.get("horizon", HORIZON.default))], np.int64),
        timing=np.array([scenario.setup_time_s, scenario.min_green_s, t_crit, cap], np.int64),
        queue=np.array([free_speed, headway]),
        counters=np.zeros((net.n_intersections, N_ACTIONS)),
        prev_action=np.zeros(net.n_intersections, np.int64),
        sotl=np.array(sotl, np.float64),
        scratch_x=np.zeros((2, max(net.link_cells, 1)), np.int64),
        scratch_v=np.zeros((2, max(net.link_cells, 1)), np.int64),
        acc=np.zeros(2 * N_ACTIONS),
        memo=WaitMemo(epoch=np.full(2 * n_appr, -1, np.int64), t0=np.zeros(2 * n_appr, np.int64),
                      length=np.zeros(2 * n_appr, np.int64),
                      counts=np.zeros((2 * n_appr, memo_updates + 1), np.int64)),
    )


@kernel
def observe(w, s):
    """Refresh the agent's view of every incoming link for this step (VSN: the truth; RVD:
    the estimate advanced by the last second and corrected by its detector events)."""
    net, tr = w.net, w.tr
    if s.mode[0] == VSN:
        vsn_observe(net.lane_appr, net.appr_first, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, s.obs)
    else:
        rvd_update(net.lane_cell, net.lane_apprs, net.appr_first, net.appr_stop, net.appr_link_in, tr.link_count,
                   tr.occ, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_serial, s.obs, s.mode[1] == 1)


# -- Algorithm 1 --------------------------------------------------------------------------
# The per-intersection kernels below take plain arrays, unpacked once per step by
# decide_frame. (That was once needed for speed: with numba's reference counting, reading a
# namedtuple field in a loop touched the count of every array in it. Kernels are now compiled
# without it, core.jit, so the unpacking only keeps each kernel's inputs in its signature.)

@inline_kernel
def critical_action(window, i, current, t_crit):
    """Algorithm 1, lines 8–12: an action whose window reached T_crit, else -1 (always -1
    without a critical window, ``t_crit`` = 0)."""
    if t_crit <= 0:
        return -1
    for a in range(N_ACTIONS):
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


@inline_kernel
def axis_count(i, axis, int_appr, appr_axis, obs_n):
    """Vehicles the agent knows on the approaches of ``axis`` at intersection ``i``."""
    count = 0
    for d in range(4):
        a = int_appr[i, d]
        if appr_axis[a] == axis:
            count += obs_n[a]
    return count


# -- eq. 13 and Δw, shared by every model ------------------------------------------------------

@inline_kernel
def has_window(i, action, current, int_appr, appr_axis, obs_n):
    """Whether T(α) is defined: another action than the current one, with vehicles to serve
    (T(α^C) = 0, and an action with nothing to serve has no deadline)."""
    return action != current and axis_count(i, action, int_appr, appr_axis, obs_n) > 0


@inline_kernel
def eq13_window(red_time, i, action, tau_a, g):
    """Eq. 13: T(α) = r_α + τ_α + G_α (r_α the preceding red time, ``red_time``)."""
    return red_time[i, action] + tau_a + g


@inline_kernel
def switch_back_delay(i, action, current, int_appr, appr_axis, obs_n, tau):
    """Δw_α of eq. 12: the vehicles known on the current action's streams each lose one more
    setup time when the agent switches back; 0 for the current action."""
    return 0.0 if action == current else axis_count(i, current, int_appr, appr_axis, obs_n) * tau


# -- the queue model (SOC) ----------------------------------------------------------------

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
def queue_arrivals(xs, row, n, stop, free_speed, horizon):
    """Vehicles that reach the stop line within ``horizon`` seconds at free-flow speed."""
    count = 0
    for k in range(n):
        if (stop - xs[row, k]) <= horizon * free_speed:
            count += 1
    return count


@inline_kernel
def queue_windows(i, current, int_appr, appr_axis, obs_n, xlo, xhi, red_time, window, stop, tau, free_speed,
                  headway):
    """T(α) (eq. 13) for every action, with G_α from the queue model on the centres of the
    position estimates: r_α + τ + G_α for another action with vehicles to serve, else 0."""
    for action in range(N_ACTIONS):
        t_win = 0.0
        if has_window(i, action, current, int_appr, appr_axis, obs_n):
            g = 0.0
            for d in range(4):
                a = int_appr[i, d]
                if appr_axis[a] == action:
                    g = max(g, queue_green_time(xlo, xhi, a, obs_n[a], stop, free_speed, headway, tau))
            t_win = eq13_window(red_time, i, action, tau, max(g, 1.0))
        window[i, action] = t_win


@inline_kernel
def queue_eq12_costs(i, current, int_appr, appr_axis, obs_n, xp, red_time, cost_lo, cost_hi, window, stop, tau,
                     free_speed, headway):
    """SOC (§5.1.2): eq. 12 with N_α, G_α from the queue model (numbers), and T(α) (eq. 13)."""
    for action in range(N_ACTIONS):
        tau_a = 0 if action == current else tau
        g = 0.0
        for d in range(4):
            a = int_appr[i, d]
            if appr_axis[a] == action:
                g = max(g, queue_green_time(xp, xp, a, obs_n[a], stop, free_speed, headway, tau_a))
        g = max(g, 1.0)
        waiting = 0
        for d in range(4):
            a = int_appr[i, d]
            if appr_axis[a] != action:
                waiting += queue_arrivals(xp, a, obs_n[a], stop, free_speed, tau_a + g)
        dw = switch_back_delay(i, action, current, int_appr, appr_axis, obs_n, tau)
        cost = waiting * (tau_a + g) + dw
        t_win = 0.0
        if has_window(i, action, current, int_appr, appr_axis, obs_n):
            t_win = eq13_window(red_time, i, action, tau_a, g)
        decisions.set_cost(cost_lo, cost_hi, window, i, action, cost, cost, t_win)


# -- the interval microscopic model (SOC_2, SOC_M, SOC_2M) ------------------------------------

@inline_kernel
def interval_costs(i, current, int_appr, appr_axis, obs_n, xlo, xhi, vlo, vhi, stop, vmax_lo, vmax_hi, tau,
                   min_green, cost_lo, cost_hi, window, sx, sv, acc, common_horizon):
    """C(α) for both actions by simulation in the interval model (paper §4.2, SPEC §4).

    A stream green now is simulated for the minimum green, a stream red now for setup time +
    minimum green (with ``common_horizon``, the ablation's reading: every stream for setup
    time + minimum green); under α its streams get green (after the setup time if α
    switches), the others stay red. S± sums the zero-velocity pairs of every vehicle on the
    four approaches; C(α) = [min(S⁻, S⁺), max(S⁻, S⁺)] (eqs. 3–6).
    """
    acc[:] = 0.0  # S⁻ of each action, then S⁺ of each action
    for d in range(4):
        a = int_appr[i, d]
        n = obs_n[a]
        if n == 0:
            continue
        other = 1 - current
        if appr_axis[a] == current:
            # green now, horizon = minimum green: stays green if kept, red if the agent switches
            horizon = tau + min_green if common_horizon else min_green
            for action in range(N_ACTIONS):
                green_from = 0 if action == current else horizon + 1
                acc[action] += endpoint_zeros(xlo, vlo, a, n, vmax_lo, stop, green_from, horizon, sx, sv)
                acc[N_ACTIONS + action] += endpoint_zeros(xhi, vhi, a, n, vmax_hi, stop, green_from, horizon,
                                                          sx, sv)
        else:
            # red now, horizon = setup + minimum green: stays red if kept, green after the setup
            # time if the agent switches (both plans share their first τ red steps)
            horizon = tau + min_green
            red, switch = endpoint_zeros_red_or_switch(xlo, vlo, a, n, vmax_lo, stop, tau, horizon, sx, sv)
            acc[current] += red
            acc[other] += switch
            red, switch = endpoint_zeros_red_or_switch(xhi, vhi, a, n, vmax_hi, stop, tau, horizon, sx, sv)
            acc[N_ACTIONS + current] += red
            acc[N_ACTIONS + other] += switch
    for action in range(N_ACTIONS):
        lo, hi = acc[action], acc[N_ACTIONS + action]
        decisions.set_cost(cost_lo, cost_hi, window, i, action, min(lo, hi), max(lo, hi), 0.0)


@inline_kernel
def interval_green_needed(i, action, int_appr, appr_axis, obs_n, xs, vs, vmax, stop, tau_a, cap, sx, sv):
    """G^e of one endpoint (v_max = ``vmax``): green steps until every vehicle the agent knows
    on the streams of ``action`` has crossed, red for ``tau_a`` first, at least one decision
    step (1 s), at most ``cap`` (:func:`core.interval.endpoint_clear_time`)."""
    g = 0
    for d in range(4):
        a = int_appr[i, d]
        if appr_axis[a] == action and obs_n[a] > 0:
            g = max(g, endpoint_clear_time(xs, vs, a, obs_n[a], vmax, stop, tau_a, cap, sx, sv))
    return max(g, 1)


@inline_kernel
def interval_windows(i, current, int_appr, appr_axis, obs_n, xlo, xhi, vlo, vhi, red_time, window, stop, vmax_lo,
                     vmax_hi, tau, cap, sx, sv):
    """T(α) (eq. 13) of SOC_2 and SOC_2M from their own traffic model, the interval model
    (Algorithm 1 line 7, Tab. 1): r_α + τ + G_α with G_α the larger endpoint's clear time
    (:func:`interval_green_needed`, as SOC_M's window), for another action with vehicles to
    serve, else 0."""
    for action in range(N_ACTIONS):
        t_win = 0.0
        if has_window(i, action, current, int_appr, appr_axis, obs_n):
            g_lo = interval_green_needed(i, action, int_appr, appr_axis, obs_n, xlo, vlo, vmax_lo, stop, tau, cap,
                                         sx, sv)
            g_hi = interval_green_needed(i, action, int_appr, appr_axis, obs_n, xhi, vhi, vmax_hi, stop, tau, cap,
                                         sx, sv)
            t_win = eq13_window(red_time, i, action, tau, max(g_lo, g_hi))
        window[i, action] = t_win


@inline_kernel
def interval_eq12_costs(i, current, int_appr, appr_axis, obs_n, xlo, xhi, vlo, vhi, red_time, cost_lo, cost_hi,
                        window, stop, vmax_lo, vmax_hi, tau, cap, sx, sv, acc, t, epoch, memo, use_memo):
    """SOC_M (§5.1.4): eq. 12 in interval arithmetic, G_α and N_α from the interval model.

    Per endpoint e (v_max⁻, v_max⁺): G^e = green until every vehicle of the served streams
    has crossed (red during τ_α first), N^e = vehicles of the waiting streams standing after
    τ_α + G^e seconds of red. G = [min G^e, max G^e], N likewise, and with all terms ≥ 0,
    C = [N_min (τ_α + G_min) + Δw, N_max (τ_α + G_max) + Δw]. T(α) uses G_max.
    With ``use_memo`` (the RVD estimate), the stepped waiting counts come from
    :func:`memo_waiting`.
    """
    for action in range(N_ACTIONS):
        tau_a = 0 if action == current else tau
        for e in range(2):
            xs = xlo if e == 0 else xhi
            vs = vlo if e == 0 else vhi
            vmax = vmax_lo if e == 0 else vmax_hi
            g = interval_green_needed(i, action, int_appr, appr_axis, obs_n, xs, vs, vmax, stop, tau_a, cap, sx, sv)
            waiting = 0
            for d in range(4):
                a = int_appr[i, d]
                if appr_axis[a] != action and obs_n[a] > 0:
                    if use_memo and vmax > 1:
                        waiting += memo_waiting(xs, vs, a, e, obs_n[a], vmax, stop, tau_a + g, t, epoch, memo, sx,
                                                sv)
                    else:
                        waiting += endpoint_waiting(xs, vs, a, obs_n[a], vmax, stop, tau_a + g, sx, sv)
            acc[e] = g        # green needed per endpoint, then vehicles waiting per endpoint
            acc[2 + e] = waiting
        dw = switch_back_delay(i, action, current, int_appr, appr_axis, obs_n, tau)
        lo = min(acc[2], acc[3]) * (tau_a + min(acc[0], acc[1])) + dw
        hi = max(acc[2], acc[3]) * (tau_a + max(acc[0], acc[1])) + dw
        t_win = 0.0
        if has_window(i, action, current, int_appr, appr_axis, obs_n):
            t_win = eq13_window(red_time, i, action, tau_a, max(acc[0], acc[1]))
        decisions.set_cost(cost_lo, cost_hi, window, i, action, lo, hi, t_win)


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


# -- the frame shared by the four predictive agents ------------------------------------------

COST_QUEUE_EQ12, COST_INTERVAL_SIM, COST_INTERVAL_EQ12 = 0, 1, 2
SELECT_MIN, SELECT_MIN_CENTRE, SELECT_ALGORITHM2 = 0, 1, 2


@inline_kernel
def decide_frame(w, s, cost_kind, select_kind):
    """Algorithm 1 for every deciding intersection, with the agent's traffic model
    (``cost_kind``) and selection rule (``select_kind``); each decision is recorded (certain
    if forced by T_crit or if the chosen cost is certainly lowest)."""
    observe(w, s)
    int_appr, appr_axis = w.net.int_appr, w.net.appr_axis
    obs = s.obs
    obs_n, xlo, xhi, vlo, vhi, xp = obs.n, obs.xlo, obs.xhi, obs.vlo, obs.vhi, obs.xp
    stop, vmax_lo, vmax_hi = obs.params[0], obs.params[1], obs.params[2]
    action, deciding, request, red_time = w.sig.action, w.sig.deciding, w.sig.request, w.sig.red_time
    cost_lo, cost_hi, window = w.dec.cost_lo, w.dec.cost_hi, w.dec.window
    chosen_rec, certain_rec, decided = w.dec.chosen, w.dec.certain, w.dec.decided
    n_decisions, n_uncertain = w.dec.n_decisions, w.dec.n_uncertain
    tau, min_green, t_crit, cap = s.timing[0], s.timing[1], s.timing[2], s.timing[3]
    free_speed, headway = s.queue[0], s.queue[1]
    sx, sv, acc = s.scratch_x, s.scratch_v, s.acc
    t = w.tr.clock[0]
    use_memo = s.mode[0] == RVD and s.mode[1] == 1 and s.mode[2] == 1
    queue_window = s.mode[3] == WINDOW_QUEUE
    common_horizon = s.mode[4] == HORIZON_COMMON
    for i in range(action.shape[0]):
        if not deciding[i]:
            continue
        current = action[i]
        if cost_kind == COST_QUEUE_EQ12:
            queue_eq12_costs(i, current, int_appr, appr_axis, obs_n, xp, red_time, cost_lo, cost_hi, window, stop,
                             tau, free_speed, headway)
        elif cost_kind == COST_INTERVAL_EQ12:
            interval_eq12_costs(i, current, int_appr, appr_axis, obs_n, xlo, xhi, vlo, vhi, red_time, cost_lo,
                                cost_hi, window, stop, vmax_lo, vmax_hi, tau, cap, sx, sv, acc, t, obs.epoch, s.memo,
                                use_memo)
        else:
            interval_costs(i, current, int_appr, appr_axis, obs_n, xlo, xhi, vlo, vhi, stop, vmax_lo, vmax_hi, tau,
                           min_green, cost_lo, cost_hi, window, sx, sv, acc, common_horizon)
            if queue_window:
                queue_windows(i, current, int_appr, appr_axis, obs_n, xlo, xhi, red_time, window, stop, tau,
                              free_speed, headway)
            else:
                interval_windows(i, current, int_appr, appr_axis, obs_n, xlo, xhi, vlo, vhi, red_time, window, stop,
                                 vmax_lo, vmax_hi, tau, cap, sx, sv)
        forced = critical_action(window, i, current, t_crit)
        if forced >= 0:
            chosen = forced
        elif select_kind == SELECT_ALGORITHM2:
            chosen = algorithm2(cost_lo[i], cost_hi[i], current)
        elif select_kind == SELECT_MIN_CENTRE:
            for a in range(N_ACTIONS):
                acc[a] = 0.5 * (cost_lo[i, a] + cost_hi[i, a])
            chosen = argmin_keep(acc[0:N_ACTIONS], current)
        else:
            chosen = argmin_keep(cost_lo[i], current)
        certain = forced >= 0 or choice_is_certain(cost_lo[i], cost_hi[i], chosen)
        request[i] = chosen
        decisions.record(chosen_rec, certain_rec, decided, n_decisions, n_uncertain, i, chosen, certain)


@kernel
def run_chunk(w, s, t_end, cost_kind, select_kind):
    """The step loop of every predictive agent (see core.controllers.base); the agent's model
    and rule are run-time arguments, so the four agents share one cached kernel."""
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide_frame(w, s, cost_kind, select_kind)
        engine.end_step(w)


class PredictiveAgent(Controller):
    """Base of SOC, SOC_2, SOC_M and SOC_2M: Algorithm 1 with a traffic model and a rule."""

    uses_detection = True
    params = (T_CRIT, VMAX_LO, VMAX_HI)
    interval_estimate = True  # RVD estimate kept by the interval model (else the point estimate)
    cost_kind: int            # COST_* above
    select_kind: int          # SELECT_* above

    def advance(self, world, t_end: int) -> None:
        run_chunk(world, self.state, t_end, self.cost_kind, self.select_kind)

    @classmethod
    def check_params(cls, values, scenario):
        if "vmax_lo" in values and values["vmax_lo"] > values["vmax_hi"]:
            raise ConfigError("controller_params.vmax_lo",
                              f"must not exceed vmax_hi = {values['vmax_hi']} (got {values['vmax_lo']})")

    def make_state(self):
        v = self.values
        return make_agent_state(self, interval=self.interval_estimate,
                                vmax=(v.get("vmax_lo", 1), v.get("vmax_hi", 2)),
                                free_speed=v.get("free_speed", 1.5),
                                headway=1.0 / v.get("saturation_flow_veh_s", SOC_SATURATION_FLOW_VEH_S))
