"""Max-pressure control (Varaiya 2013), the modern baseline.

Every ``slot_s`` seconds an intersection serves the action (stage) with the largest
pressure, the sum over the movements it shows green of (vehicles upstream − vehicles
downstream): upstream = the vehicles of the approach that the green can serve (from the front
of its incoming link, then its entry queue, up to the first vehicle whose movement is red:
one lane carries every movement, so that vehicle blocks the rest; ``upstream = front_run``),
downstream = the vehicles on the link the movement leaves the box into. ``upstream =
movement`` reads instead every vehicle of the approach making the movement (Varaiya's
x(l, m), whose model has a queue per movement). Movements whose turn has share 0 carry no traffic and
are left out, so with straight routes an approach is one movement whose upstream is its whole
link under either reading, as before turns existed. With left-turn pockets (core/pockets.py)
a pocket's vehicles are the left turn's own queue, and a left turn still on the shared lane
blocks no run (it leaves the lane at the pocket). Queues are read
directly from the simulation (no detection model). Ties keep the current action. The
decision record holds −pressure as each action's cost (lower is better, like every cost).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.params import Choice, Param
from core.controllers.base import Controller
from core.controllers.registry import register
from core.demand import vehicle_serial
from core.jit import inline_kernel, kernel, stage_kernel
from core.network import LEFT, STAGE_SETS
from core.turns import plan_turn

MaxPressureState = namedtuple("MaxPressureState", ["slot", "next_decision", "run", "broken", "exists", "front_run"])
# run = [approach, turn mask] scratch: vehicles of the approach whose turn is in the mask (with front_run: from the
# front, up to the first whose turn is not); broken = [approach, mask] scratch; exists = [τ] the turn has a share > 0

UPSTREAM = Choice("upstream", "front_run", ("front_run", "movement"),
                  "a stage's upstream vehicles on an approach: the front run its green can serve now (a held vehicle "
                  "blocks the shared lane) or every vehicle making its movements (Varaiya's x(l, m))")


@inline_kernel
def _count_vehicle(run, broken, a, turn, front_run, leaves=False):
    """One more vehicle (front to back) of approach ``a``: it counts for every turn mask that
    holds its turn; with ``front_run``, only until a vehicle of another turn broke the mask's run.
    A vehicle that ``leaves`` the lane before the line (a left turn bound for its pocket) breaks
    no run."""
    for mask in range(8):
        if not broken[a, mask]:
            if (mask >> turn) & 1:
                run[a, mask] += 1
            elif front_run and not leaves:
                broken[a, mask] = True


@inline_kernel
def _count_pockets(net, tr, run):
    """The left turns in each approach's pocket (core/pockets.py) before its line: a queue of
    their own, which every stage that shows the left turn green can serve."""
    cap = tr.lv_pos.shape[1]
    for a in range(net.appr_pocket.shape[0]):
        lane = net.appr_pocket[a]
        stop = net.lane_len[lane] - 2
        r = tr.lane_head[lane]
        for _ in range(tr.lane_count[lane]):
            if tr.lv_pos[lane, r] < stop:
                for mask in range(8):
                    if (mask >> LEFT) & 1:
                        run[a, mask] += 1
            r = r + 1 if r + 1 < cap else 0


@stage_kernel
def upstream_runs(w, run, broken, front_run):
    """Per approach and set of turns (mask), the vehicles making those turns on the incoming
    link and the entry queue of a network entry link (with ``front_run``: from the front up
    to the first vehicle that turns otherwise and so blocks its lane). Without turns every
    vehicle goes straight (link counts, no walk)."""
    net, tr = w.net, w.tr
    run[:, :] = 0
    broken[:, :] = False
    n_entries = tr.q_count.shape[0]
    if not w.env.turns[0]:
        for a in range(run.shape[0]):
            link = net.appr_link_in[a]
            n = tr.link_count[link]
            if net.link_entry[link] >= 0:
                n += tr.q_count[net.link_entry[link]]
            for mask in range(1, 8, 2):
                run[a, mask] = n
        return
    cap = tr.lv_pos.shape[1]
    pockets = net.appr_pocket.shape[0] > 0 and net.appr_pocket[0] >= 0
    for lane in range(tr.lane_count.shape[0]):
        r = tr.lane_head[lane]
        for _ in range(tr.lane_count[lane]):
            a = net.lane_appr[lane, tr.lv_pos[lane, r]]
            if a >= 0:
                turn = tr.lv_mv[lane, r] % 3
                _count_vehicle(run, broken, a, turn, front_run, pockets and turn == LEFT)
            r = r + 1 if r + 1 < cap else 0
    if pockets:
        _count_pockets(net, tr, run)
    qcap = tr.q_gen.shape[1]
    for e in range(n_entries):   # queued vehicles, head first: their route is drawn already
        a = net.lane_appr[e, 0]
        for k in range(tr.q_count[e]):
            t_gen = tr.q_gen[e, (tr.q_head[e] + k) % qcap]
            mv, _ = plan_turn(True, w.env.keys[3], w.env.turn_p53, vehicle_serial(t_gen, e, n_entries), 0, e, 0,
                              net.lane_dir, net.lane_appr, net.mv_merge)
            _count_vehicle(run, broken, a, mv % 3, front_run, pockets and mv % 3 == LEFT)


@inline_kernel
def stage_pressure(i, act, net, link_count, run, exists):
    """The stage's pressure: per approach, the vehicles its green movements can serve
    (:func:`upstream_runs`) minus, per green movement with traffic (``exists``), the vehicles
    on the link it leaves the box into."""
    p = 0
    for d in range(4):
        a = net.int_appr[i, d]
        mask = 0
        for turn in range(3):
            if exists[turn] and net.stage_mv[i, act, 3 * net.appr_dir[a] + turn]:
                mask |= 1 << turn
                p -= link_count[net.cell_link[net.mv_exit[a, turn]]]
        p += run[a, mask]
    return p


@stage_kernel
def decide(w, s):
    t = w.tr.clock[0]
    int_n_actions = w.net.int_n_actions
    action, deciding, request = w.sig.action, w.sig.deciding, w.sig.request
    dec = w.dec
    cost_lo, cost_hi, window = dec.cost_lo, dec.cost_hi, dec.window
    chosen_rec, certain_rec, decided, n_decisions, n_uncertain = (dec.chosen, dec.certain, dec.decided,
                                                                  dec.n_decisions, dec.n_uncertain)
    next_decision, slot = s.next_decision, s.slot[0]
    counted = False
    for i in range(next_decision.shape[0]):
        if not deciding[i] or t < next_decision[i]:
            continue
        if not counted:
            upstream_runs(w, s.run, s.broken, s.front_run[0])
            counted = True
        next_decision[i] = t + slot
        current = action[i]
        best, best_p = current, -1 << 62
        for act in range(int_n_actions[i]):
            p = stage_pressure(i, act, w.net, w.tr.link_count, s.run, s.exists)
            decisions.set_cost(cost_lo, cost_hi, window, i, act, -p, -p, np.nan)
            if p > best_p or (p == best_p and act == current):
                best, best_p = act, p
        request[i] = best
        decisions.record(chosen_rec, certain_rec, decided, n_decisions, n_uncertain, i, best, True)


@kernel
def run_chunk(w, s, t_end, threads):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w, threads)


@register
class MaxPressure(Controller):
    name = "maxpressure"
    stage_sets = tuple(STAGE_SETS)
    pockets = True  # a pocket's left turns are their own queue (_count_pockets)
    description = ("Max-pressure (Varaiya 2013): every slot, serve the action with the largest "
                   "upstream-minus-downstream vehicle count; queues read directly.")
    params = (
        Param("slot_s", 10, 1, 600, "time between two decisions of an intersection (default: setup time "
              "+ minimum green, the shortest slot in which a switch completes and serves)", integer=True, unit="s"),
        UPSTREAM,
    )
    run_chunk = staticmethod(run_chunk)

    def make_state(self):
        sc = self.scenario
        return MaxPressureState(slot=np.array([self.values["slot_s"]], np.int64),
                                next_decision=np.zeros(self.network.n_intersections, np.int64),
                                run=np.zeros((len(self.network.arrays.appr_int), 8), np.int64),
                                broken=np.zeros((len(self.network.arrays.appr_int), 8), np.bool_),
                                exists=np.array([sc.turn_left + sc.turn_right < 1, sc.turn_left > 0,
                                                 sc.turn_right > 0], np.bool_),
                                front_run=np.array([self.values["upstream"] == "front_run"]))
