"""The paper's predictive agents (SOC, SOC_2, SOC_M, SOC_2M): Algorithm 1 with a traffic model
and a selection rule.

* Observation: each step the agent's view of its incoming links is refreshed (VSN or RVD,
  :func:`core.detection.observe`).
* Algorithm 1 (:func:`decide_frame`): the signal skips decisions in setup time; for each
  action the agent predicts C(α) and T(α) with its traffic model — the queue model
  (:mod:`core.controllers.queue_model`) for SOC, the interval model
  (:mod:`core.controllers.interval_model`) for the others; an action whose window T(α) ≥
  T_crit is executed at once (:func:`core.controllers.frame.critical_action`), otherwise the
  agent's own rule picks (min of numbers, min of interval centres, or Algorithm 2) and the
  decision is recorded (:mod:`core.decisions`).

G_α of T(α) comes from the agent's own traffic model (Algorithm 1 line 7): the queue model for
SOC, the interval model's clear time for SOC_2, SOC_M and SOC_2M (per endpoint, the larger
one). The readings the paper leaves open are named options (:data:`WINDOW`, :data:`HORIZON`,
``t_crit_s = 0``). Every parameter's default lives in its :class:`~core.params.Param` here.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import get_thread_id, prange

from core import decisions, engine, signals
from core.calibration import SOC_SATURATION_FLOW_VEH_S
from core.controllers.base import Controller
from core.controllers.frame import argmin_keep, critical_action, is_finished, serving_costs
from core.controllers.interval_model import (
    MEMO_MAX_UPDATES,
    interval_costs,
    interval_eq12_costs,
    interval_windows,
    WaitMemo,
    make_wait_memo,
)
from core.controllers.pocket_model import pair_costs
from core.controllers.queue_model import queue_eq12_costs, queue_windows
from core.detection import make_observation, observe
from core.interval import VMAX_INTERVAL, algorithm2, choice_is_certain
from core.jit import OFF, ON, inline_kernel, kernel, numba_threads, parallel_kernel, prange_index, stage_kernel
from core.network import STAGE_SETS
from core.params import Choice, ConfigError, Param

AgentConfig = namedtuple(
    "AgentConfig",
    [
        "vsn",               # detection: True VSN (the truth), False RVD (the agent's estimate)
        "interval_estimate",  # RVD estimate by the interval model (True) or the point estimate
        "reuse_red_runs",    # SOC_M under RVD: read waiting counts from recorded red runs (memo_waiting)
        "queue_window",      # T(α)'s G_α from the queue model (WINDOW = queue) instead of the interval model
        "common_horizon",    # one horizon τ + min green for every stream (HORIZON = common)
        "leave_finished",    # a finished current action is left for one with vehicles (EMPTY_STAGE = leave)
        "skip_min_green",    # no decision while the signal refuses a switch (IN_MIN_GREEN = skip)
        "taper",             # with pockets and POCKET_QUEUES = coupled: the taper's link cell (0: lines apart)
        "tau",               # setup time τ, s
        "min_green",         # minimum green, s
        "t_crit",            # critical window T_crit, s (0: none)
        "clear_cap",         # longest clear time predicted, s
        "free_speed",        # queue model / point estimate: free-flow speed, cells/s
        "headway",           # queue model: saturation headway, s/veh
    ],
)

AgentState = namedtuple(
    "AgentState",
    [
        "obs",        # core.detection.Observation
        "config",     # AgentConfig
        "scratch_x",  # [2, link_cells] work arrays for the interval model
        "scratch_v",
        "acc",        # [2 · actions] accumulators: S⁻ and S⁺ per action
        "memo",       # interval_model.WaitMemo: SOC_M's recorded red runs of the RVD estimate
        "par_x",      # [thread, 2, link_cells] per-thread scratch_x of decide_parallel (1 row: serial decisions)
        "par_v",      # [thread, 2, link_cells] per-thread scratch_v
        "par_acc",    # [thread, 2 · actions] per-thread acc
    ],
)

T_CRIT = Param("t_crit_s", 120, 0, 3600, "critical time window T_crit (Algorithm 1); 0 = none", integer=True,
               unit="s")
NO_T_CRIT_CAP = 3600  # clear times are capped at T_crit (a longer window is critical anyway); without T_crit, 1 h
WINDOW = Choice("window", "interval", ("interval", "queue"),
                "traffic model of T(α)'s green time G_α (eq. 13): the interval model's clear time (Algorithm 1 "
                "line 7, Tab. 1) or SOC's queue model at the measured saturation flow")
EMPTY_STAGE = Choice("empty_stage", "hold", ("hold", "leave"),
                     "SOC / SOC_M on a current action with no vehicle to serve: eq. 12 as written (its cost is "
                     "N × 1 s, so it may be held until T_crit) or leave it: choose among the actions with vehicles "
                     "to serve (the default beyond the paper's network: core.readings)", physical="leave")
IN_MIN_GREEN = Choice("in_min_green", "skip", ("skip", "decide"),
                      "the agents' decisions while the signal refuses any switch (its green has not lasted the "
                      "minimum green): skipped as in setup time (the default: no decision is computed that the "
                      "signal would refuse; the decision history says until when the minimum green holds), or "
                      "taken and recorded at every step but setup time (Algorithm 1 as written); the traffic is "
                      "the same (a refused request changes nothing), only the decision counts differ")
POCKET_QUEUES = Choice("pocket_queues", "apart", ("apart", "coupled"),
                       "the interval model of an approach with a left-turn pocket (SOC_2, SOC_M, SOC_2M; the RVD "
                       "interval estimate too): each stop line's queue on its own, or the lane and the pocket "
                       "stepped together, so that left turns queued back beyond a full pocket hold up the lane "
                       "(spill-back) and a lane held for good is not served (the default beyond the paper's network, "
                       "core.readings; without pockets the two are the same)",
                       physical="coupled")
HORIZON = Choice("horizon", "stream", ("stream", "common"),
                 "prediction horizon of the cost intervals (§4.2): per stream (green now: min green; red now: "
                 "setup + min green) or one common horizon τ + min green for every stream")
VMAX_LO = Param("vmax_lo", VMAX_INTERVAL[0], 1, 5, "lower endpoint of the interval V_max", integer=True, unit="cells/s")
VMAX_HI = Param("vmax_hi", VMAX_INTERVAL[1], 1, 5, "upper endpoint of the interval V_max", integer=True, unit="cells/s")
FREE_SPEED = Param("free_speed", 1.5, 0.1, 5.0, "free-flow speed of the queue model and the point estimate "
                   "(mean of the classes)", unit="cells/s")
SATURATION_FLOW = Param("saturation_flow_veh_s", round(SOC_SATURATION_FLOW_VEH_S, 4), 0.01, 1.0,
                        "saturation flow of the queue model, measured from the CA (core/calibration.py)",
                        unit="veh/s")
SIMULATED_COST_PARAMS = (T_CRIT, VMAX_LO, VMAX_HI, WINDOW, HORIZON, IN_MIN_GREEN, POCKET_QUEUES)  # SOC_2 and SOC_2M


def value(values: dict, param) -> object:
    """A controller's value of ``param``, its default where the controller does not declare it."""
    return values.get(param.name, param.default)


def coupled_taper(controller) -> int:
    """The link cell of the taper where the controller's interval model couples each approach's
    lane and pocket (:mod:`core.controllers.pocket_model`): on a grid with pockets, for an agent
    that declares POCKET_QUEUES at ``coupled``; 0 (each line apart) otherwise."""
    declared = any(p.name == POCKET_QUEUES.name for p in controller.params)
    pockets = int(controller.scenario.pocket_cells)
    if not declared or pockets == 0 or value(controller.values, POCKET_QUEUES) != "coupled":
        return 0
    return int(controller.network.link_cells) - pockets


def make_observation_for(controller, interval_estimate: bool):
    """The observation a controller's agents keep (RVD point estimate at FREE_SPEED unless the
    controller sets its own; each vehicle's turn where a stage shows part of an approach's turns;
    with pockets, the lane and the pocket coupled at :func:`coupled_taper`)."""
    v, arrays = controller.values, controller.network.arrays
    pockets = arrays.appr_pocket[arrays.appr_pocket >= 0]
    return make_observation(len(arrays.appr_int), controller.network.link_cells,
                            vmax=(value(v, VMAX_LO), value(v, VMAX_HI)), free_speed=value(v, FREE_SPEED),
                            movements=not bool(np.all(arrays.line_plain)),
                            pocket_links=arrays.cell_link[arrays.lane_cell[pockets, 0]],
                            taper=coupled_taper(controller) if interval_estimate else 0, mv_turn=arrays.mv_turn)


def make_agent_state(controller, interval_estimate: bool, reuse_red_runs: bool) -> AgentState:
    """The agents' state; with ``controller.threads`` > 1, per-thread scratch for
    :func:`decide_parallel` (one row per numba thread)."""
    scenario, net, v = controller.scenario, controller.network, controller.values
    t_crit = v.get(T_CRIT.name, 0)  # the agents that declare no T_crit have none
    cap = t_crit if t_crit > 0 else NO_T_CRIT_CAP
    memo_used = reuse_red_runs and scenario.detection == "rvd" and interval_estimate and coupled_taper(controller) == 0
    memo_updates = min(scenario.setup_time_s + cap, MEMO_MAX_UPDATES) if memo_used else 0
    config = AgentConfig(
        vsn=scenario.detection == "vsn", interval_estimate=bool(interval_estimate), reuse_red_runs=True,
        queue_window=value(v, WINDOW) == "queue", common_horizon=value(v, HORIZON) == "common",
        leave_finished=value(v, EMPTY_STAGE) == "leave", skip_min_green=value(v, IN_MIN_GREEN) == "skip",
        taper=coupled_taper(controller),
        tau=int(scenario.setup_time_s), min_green=int(scenario.min_green_s), t_crit=int(t_crit), clear_cap=int(cap),
        free_speed=float(value(v, FREE_SPEED)), headway=1.0 / value(v, SATURATION_FLOW))
    width = max(net.link_cells, 1)
    n_acc = max(4, 2 * net.max_actions)
    rows = numba_threads() if controller.threads > 1 else 1
    return AgentState(
        obs=make_observation_for(controller, interval_estimate),
        config=config,
        scratch_x=np.zeros((2, width), np.int64),
        scratch_v=np.zeros((2, width), np.int64),
        acc=np.zeros(n_acc),
        memo=make_wait_memo(len(net.arrays.line_appr), memo_updates),
        par_x=np.zeros((rows, 2, width), np.int64),
        par_v=np.zeros((rows, 2, width), np.int64),
        par_acc=np.zeros((rows, n_acc)),
    )


COST_QUEUE_EQ12, COST_INTERVAL_SIM, COST_INTERVAL_EQ12 = 0, 1, 2
SELECT_MIN, SELECT_MIN_CENTRE, SELECT_ALGORITHM2 = 0, 1, 2


def cost_flags(cost_kind: int) -> tuple:
    """The compile-time switches (:data:`core.jit.ON` / :data:`core.jit.OFF`) of an agent's traffic
    model: ``(queue_eq12, interval_eq12, interval_sim)``, exactly one ON, so that a process running
    one agent compiles its model only (SOC_M's eq. 12 on the interval model alone was a quarter of
    a cold SOC_2M start when every model was compiled for every agent)."""
    return tuple(ON if cost_kind == kind else OFF for kind in (COST_QUEUE_EQ12, COST_INTERVAL_EQ12, COST_INTERVAL_SIM))


@kernel
def decide_one(i, queue_eq12, interval_eq12, interval_sim, select_kind, current, m, t, int_appr, act_appr, act_wait,
               appr_serving, appr_green, appr_plain, obs_n, turn, xlo, xhi, vlo, vhi, xp, stop, vmax_lo, vmax_hi, epoch,
               memo, use_memo, red_time, cost_lo, cost_hi, window, chosen_rec, certain_rec, decided, n_decisions,
               n_uncertain, tau, min_green, t_crit, cap, free_speed, headway, queue_window, common_horizon,
               leave_finished, taper, sx, sv, acc):
    """Algorithm 1 at intersection ``i`` (current action ``current``, ``m`` actions): the agent's
    costs and windows, the critical-window rule, the selection rule, and the decision record.
    It reads the shared observation and writes only intersection ``i``'s rows (and SOC_M's
    records of ``i``'s approaches), so intersections may decide side by side
    (:func:`decide_parallel`); ``sx``, ``sv``, ``acc`` are the caller's scratch. The traffic model
    is the one of the three switches ``queue_eq12`` (SOC), ``interval_eq12`` (SOC_M),
    ``interval_sim`` (SOC_2, SOC_2M) that is ON (:func:`cost_flags`): the others' code is not
    compiled into this specialisation. With ``taper`` > 0 (pockets, ``pocket_queues = coupled``)
    the interval model couples each approach's lane and pocket
    (:mod:`core.controllers.pocket_model`).

    SOC's and SOC_M's cost functions are kernels of their own, SOC_2's and SOC_2M's inline kernels
    (LLVM-inlined): as kernels of their own they cost SOC_2 / SOC_2M 1–2 % of a run (measured when
    the inlining was numba's)."""
    if queue_eq12 is not None:
        queue_eq12_costs(i, current, m, act_appr, act_wait, appr_green, obs_n, turn, xp, red_time, cost_lo, cost_hi,
                         window, stop, tau, free_speed, headway)
    if interval_eq12 is not None:
        interval_eq12_costs(i, current, m, act_appr, act_wait, appr_green, obs_n, turn, xlo, xhi, vlo, vhi, red_time,
                            cost_lo, cost_hi, window, stop, vmax_lo, vmax_hi, tau, cap, sx, sv, acc, t, epoch, memo,
                            use_memo, int_appr, appr_serving, taper)
    if interval_sim is not None:
        if taper > 0:
            pair_costs(i, current, m, int_appr, appr_serving, obs_n, xlo, xhi, vlo, vhi, stop, vmax_lo, vmax_hi, tau,
                       min_green, cost_lo, cost_hi, window, sx, sv, acc, common_horizon, taper)
        else:
            interval_costs(i, current, m, int_appr, appr_serving, appr_green, appr_plain, obs_n, turn, xlo, xhi, vlo,
                           vhi, stop, vmax_lo, vmax_hi, tau, min_green, cost_lo, cost_hi, window, sx, sv, acc,
                           common_horizon)
        if queue_window:
            queue_windows(i, current, m, act_appr, appr_green, obs_n, turn, xlo, xhi, red_time, window, stop, tau,
                          free_speed, headway)
        else:
            interval_windows(i, current, m, act_appr, appr_green, obs_n, turn, xlo, xhi, vlo, vhi, red_time,
                             window, stop, vmax_lo, vmax_hi, tau, cap, sx, sv, int_appr, appr_serving, taper)
    lo, hi = cost_lo[i, :m], cost_hi[i, :m]
    if leave_finished and is_finished(i, current, m, act_appr, appr_green, obs_n, turn):
        lo, hi = serving_costs(i, m, act_appr, appr_green, obs_n, turn, lo, hi, acc)
    forced = critical_action(window, i, current, m, t_crit)
    if forced >= 0:
        chosen = forced
    elif select_kind == SELECT_ALGORITHM2:
        chosen = algorithm2(lo, hi, current)
    elif select_kind == SELECT_MIN_CENTRE:
        for a in range(m):
            acc[a] = 0.5 * (lo[a] + hi[a])
        chosen = argmin_keep(acc[0:m], current)
    else:
        chosen = argmin_keep(lo, current)
    certain = forced >= 0 or choice_is_certain(lo, hi, chosen)
    decisions.record(chosen_rec, certain_rec, decided, n_decisions, n_uncertain, i, chosen, certain)
    return chosen


@inline_kernel
def deciding_now(deciding, green_time, timing, i, skip_min_green):
    """Intersection ``i`` decides this step: not in setup time (``deciding``) and, with
    ``skip_min_green``, only once the signal would execute a switch
    (:func:`core.signals.may_switch`: its green has lasted the minimum green)."""
    return deciding[i] and (not skip_min_green or signals.may_switch(green_time, timing, i))


@stage_kernel
def decide_frame(w, s, queue_eq12, interval_eq12, interval_sim, select_kind, threads):
    """Algorithm 1 for every deciding intersection, with the agent's traffic model (the switch
    of :func:`cost_flags` that is ON) and selection rule (``select_kind``); each decision is
    recorded (certain if forced by T_crit or if the chosen cost is certainly lowest). With
    ``threads`` ON, the intersections decide in parallel (:func:`decide_parallel`)."""
    c, obs = s.config, s.obs
    observe(w.net, w.tr, obs, c.vsn, c.interval_estimate, threads)
    net, sig, dec = w.net, w.sig, w.dec
    t = w.tr.clock[0]
    use_memo = (not c.vsn) and c.interval_estimate and c.reuse_red_runs
    if threads is not None:  # compiled only where ON
        decide_parallel(queue_eq12, interval_eq12, interval_sim, select_kind, t, sig.action, sig.deciding,
                        sig.green_time, sig.timing, c.skip_min_green, sig.request, net.int_n_actions, net.int_lines,
                        net.act_line, net.act_line_wait, net.line_serving, net.line_green, net.line_plain, obs.n,
                        obs.turn, obs.xlo, obs.xhi, obs.vlo, obs.vhi, obs.xp, obs.stop, obs.vmax_lo, obs.vmax_hi,
                        obs.epoch, s.memo.epoch, s.memo.t0, s.memo.length, s.memo.counts, use_memo, sig.red_time,
                        dec.cost_lo, dec.cost_hi, dec.window, dec.chosen, dec.certain, dec.decided, dec.n_decisions,
                        dec.n_uncertain, c.tau, c.min_green, c.t_crit, c.clear_cap, c.free_speed, c.headway,
                        c.queue_window, c.common_horizon, c.leave_finished, c.taper, s.par_x, s.par_v, s.par_acc)
        return
    for i in range(sig.action.shape[0]):
        if not deciding_now(sig.deciding, sig.green_time, sig.timing, i, c.skip_min_green):
            continue
        sig.request[i] = decide_one(
            i, queue_eq12, interval_eq12, interval_sim, select_kind, sig.action[i], net.int_n_actions[i], t,
            net.int_lines, net.act_line, net.act_line_wait, net.line_serving, net.line_green, net.line_plain, obs.n,
            obs.turn, obs.xlo, obs.xhi, obs.vlo, obs.vhi, obs.xp, obs.stop, obs.vmax_lo, obs.vmax_hi, obs.epoch, s.memo,
            use_memo, sig.red_time, dec.cost_lo, dec.cost_hi, dec.window, dec.chosen, dec.certain, dec.decided,
            dec.n_decisions, dec.n_uncertain, c.tau, c.min_green, c.t_crit, c.clear_cap, c.free_speed, c.headway,
            c.queue_window, c.common_horizon, c.leave_finished, c.taper, s.scratch_x, s.scratch_v, s.acc)


@parallel_kernel
def decide_parallel(queue_eq12, interval_eq12, interval_sim, select_kind, t, action, deciding, green_time, timing,
                    skip_min_green, request, int_n_actions, int_appr, act_appr, act_wait, appr_serving, appr_green,
                    appr_plain, obs_n, turn, xlo, xhi, vlo, vhi, xp, stop, vmax_lo, vmax_hi, epoch, memo_epoch, memo_t0,
                    memo_length, memo_counts, use_memo, red_time, cost_lo, cost_hi, window, chosen_rec, certain_rec,
                    decided, n_decisions, n_uncertain, tau, min_green, t_crit, cap, free_speed, headway, queue_window,
                    common_horizon, leave_finished, taper, par_x, par_v, par_acc):
    """:func:`decide_frame`'s loop with the intersections shared among numba's threads (the
    decisions of one step are independent: :func:`decide_one`); each thread has its own
    scratch row of ``par_x``, ``par_v``, ``par_acc``. Same decisions as the serial loop."""
    for i in prange(action.shape[0]):
        if deciding_now(deciding, green_time, timing, i, skip_min_green):
            tid = get_thread_id()
            memo = WaitMemo(memo_epoch, memo_t0, memo_length, memo_counts)
            request[i] = decide_one(
                prange_index(i), queue_eq12, interval_eq12, interval_sim, select_kind, action[i], int_n_actions[i], t,
                int_appr, act_appr, act_wait, appr_serving, appr_green, appr_plain, obs_n, turn, xlo, xhi, vlo, vhi, xp,
                stop, vmax_lo, vmax_hi, epoch, memo, use_memo, red_time, cost_lo, cost_hi, window, chosen_rec,
                certain_rec, decided, n_decisions, n_uncertain, tau, min_green, t_crit, cap, free_speed, headway,
                queue_window, common_horizon, leave_finished, taper, par_x[tid], par_v[tid], par_acc[tid])
    return 0


@kernel
def run_chunk(w, s, t_end, queue_eq12, interval_eq12, interval_sim, select_kind, threads):
    """The step loop of every predictive agent (see core.controllers.base): one kernel, specialised
    by the agent's traffic model (:func:`cost_flags`: SOC_2 and SOC_2M share one specialisation)
    and by ``threads``; the selection rule is a run-time argument."""
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide_frame(w, s, queue_eq12, interval_eq12, interval_sim, select_kind, threads)
        engine.end_step(w, threads)


class PredictiveAgent(Controller):
    """Base of SOC, SOC_2, SOC_M and SOC_2M: Algorithm 1 with a traffic model and a rule."""

    uses_detection = True
    stage_sets = tuple(STAGE_SETS)
    pockets = True  # one queue per stop line (core.detection, core.network.stages.line_stage_tables)
    params = (T_CRIT, VMAX_LO, VMAX_HI)
    interval_estimate = True  # RVD estimate kept by the interval model (else the point estimate)
    cost_kind: int            # COST_* above
    select_kind: int          # SELECT_* above

    def advance(self, world, t_end: int) -> None:
        run_chunk(world, self.state, t_end, *cost_flags(self.cost_kind), self.select_kind, self.threads_flag)

    @classmethod
    def check_params(cls, values, scenario):
        if "vmax_lo" in values and values["vmax_lo"] > values["vmax_hi"]:
            raise ConfigError("controller_params.vmax_lo",
                              f"must not exceed vmax_hi = {values['vmax_hi']} (got {values['vmax_lo']})")

    def make_state(self):
        return make_agent_state(self, interval_estimate=self.interval_estimate,
                                reuse_red_runs=self.cost_kind == COST_INTERVAL_EQ12)
