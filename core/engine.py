"""One simulation step as a list of named stages (jitted), shared by every controller.

A step ``t`` (one second) is::

    begin_step(w)        arrivals join the entry queues; who may decide (not in setup time)
    <controller>(w, s)   each deciding agent writes a request and a decision record
    end_step(w, threads) signals apply the requests (safety rules), stop lines, entry,
                         velocities, movement, timers, measures; the clock advances

Each controller module provides ``run_chunk(w, s, t_end, threads)``, a loop over exactly these three
calls with its own ``decide`` in the middle (:func:`core.controllers.base` explains why the
loop is spelled out per controller: numba cannot cache a kernel that takes a function as an
argument). ``w`` is a :data:`World` of plain-array namedtuples.
"""

from __future__ import annotations

from collections import namedtuple

from core import ca, decisions, demand, metrics, signals, stoplines, turns
from core.jit import stage_kernel

World = namedtuple("World", ["net", "tr", "env", "sig", "dec", "met"])


@stage_kernel
def begin_step(w):
    """Stage 1: demand for this second, and the decision cadence (Algorithm 1, line 4)."""
    t = w.tr.clock[0]
    demand.generate_arrivals(t, w.env.keys, w.env.demand_prob, w.env.slow_fraction,
                             w.tr.q_gen, w.tr.q_cls, w.tr.q_head, w.tr.q_count, w.met.generated)
    signals.open_decisions(w.sig.setup_left, w.net.int_n_actions, w.sig.deciding)
    decisions.clear(w.dec.decided)


@stage_kernel
def end_step(w, threads):
    """Stage 3: execute the decisions and advance the traffic by one second (``threads``:
    :data:`core.jit.ON` to move the lanes side by side, :data:`core.jit.OFF` serial)."""
    t = w.tr.clock[0]
    net, tr, env, sig, dec, met = w.net, w.tr, w.env, w.sig, w.dec, w.met
    decisions.archive(dec.history, t, dec.cost_lo, dec.cost_hi, dec.window, dec.chosen, dec.certain,
                      dec.decided, sig.action, sig.setup_left, sig.green_time, sig.timing)
    signals.apply_requests(sig.action, sig.setup_left, sig.green_time, sig.request, sig.switches,
                           sig.deciding, sig.timing)
    if env.turns[0]:
        turns.find_fronts(net.lane_cell, net.lane_apprs, net.appr_stop, net.appr_box, net.appr_first,
                          net.appr_link_in, net.appr_pocket, net.lane_len, tr.link_count, tr.occ, tr.lane_head,
                          tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_mv, net.mv_turn, t, tr.appr_front,
                          tr.appr_front_gap, tr.line_since)
    stoplines.stopline_open(net.int_box, net.int_lines, net.line_mv, net.line_appr, net.appr_pocket, net.stage_mv,
                            net.mv_exit, net.int_kind, net.kind_conflict, net.kind_rank, net.kind_yield, net.kind_stop,
                            net.lane_mv, tr.occ, tr.occ_mv, tr.box_occ, tr.appr_front, tr.appr_front_gap, tr.line_since,
                            env.turns[0], env.gap_cells[0], sig.action, sig.setup_left, tr.appr_open, env.keep_room[0])
    if env.entry_drop[0]:
        ca.drop_blocked_arrivals(tr, met, net.lane_cell)
    ca.insert_from_queues(t, tr, env, net)
    n_updated = tr.n_veh[0]
    speed_sum, halted = ca.advance_vehicles(t, tr, met, env, net, threads)
    if env.turns[0] and net.appr_pocket.shape[0] > 0 and net.appr_pocket[0] >= 0:
        turns.retry_tapers(tr, net)
    signals.advance_timers(sig.action, sig.setup_left, sig.green_time, sig.red_time, sig.setup_steps)
    metrics.record_step(t, n_updated, tr.n_veh[0], speed_sum, halted, met.minute_acc, met.series, met.veh_steps,
                        met.generated, met.completed, tr.q_count, sig.switches)
    metrics.record_stillness(t, n_updated, speed_sum, met.still)
    tr.clock[0] = t + 1
