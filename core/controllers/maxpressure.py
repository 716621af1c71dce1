"""Max-pressure control (Varaiya 2013), the modern baseline, and its capacity-aware variant.

Every ``slot_s`` seconds an intersection serves the action (stage) with the largest
pressure, the sum over the movements it shows green of (vehicles upstream − vehicles
downstream): upstream = the vehicles of the approach that the green can serve (from the front
of its incoming link, then its entry queue, up to the first vehicle whose movement is red:
one lane carries every movement, so that vehicle blocks the rest; ``upstream = front_run``),
downstream = the vehicles on the link the movement leaves the box into. ``upstream =
movement`` reads instead every vehicle of the approach making the movement (Varaiya's
x(l, m), whose model has a queue per movement). Movements whose turn has share 0 carry no traffic and
are left out, so with straight routes an approach is one movement whose upstream is its whole
link under either reading, as before turns existed. With left-turn pockets (core/network/pockets.py)
a pocket's vehicles are the left turn's own queue, and a left turn still on the shared lane
blocks no run (it leaves the lane at the pocket). Queues are read
directly from the simulation (no detection model). Ties keep the current action. The
decision record holds −pressure as each action's cost (lower is better, like every cost).

``variant`` (docs/model.md, "Max-pressure that respects finite links"): ``varaiya`` is the rule
above, every vehicle count as it is; ``capacity`` (after Gregoire, Qian, Frazzoli, de La
Fortelle, "Capacity-aware backpressure traffic signal control", IEEE TCNS 2015) counts each
link's vehicles over its capacity (its cells; a pocket's own), so that pressures are
occupancies, an upstream one at most 1 (an entry link's queue counts only up to the link's
capacity: vehicles outside the network occupy no link), and an approach whose front vehicle the stage
cannot let go now (its movement red, or its exit link full) adds no upstream: a full exit link
attracts no green. A stage that can serve no vehicle now is never chosen while another stage
can (work conservation: Varaiya's rule may hold a stage that serves nobody when every pressure
is ≤ 0); among the stages that can, or if none can, the largest pressure, ties keeping the
current one. Pressures are exact integers in units of 1 / lcm(capacities). The default is
``varaiya`` on the paper's network (its results unchanged) and ``capacity`` beyond it
(:mod:`core.readings`).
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
from core.network import LEFT, STAGE_SETS, STRAIGHT
from core.turns import plan_turn

MaxPressureState = namedtuple("MaxPressureState", ["slot", "next_decision", "run", "broken", "exists", "front_run",
                                                   "capacity", "front", "pocket_n", "link_cap", "weight", "unit",
                                                   "pocket_link"])
# run = [approach, turn mask] scratch: vehicles of the approach whose turn is in the mask (with front_run: from the
# front, up to the first whose turn is not); broken = [approach, mask] scratch; exists = [approach, τ] the turn has
# a share > 0 there (Network.turn_shares); capacity = [1] variant = capacity; front = [approach] scratch: turn of
# the front vehicle of the approach's lane line (-1: none); pocket_n = [approach] scratch: vehicles in its pocket
# before the line; link_cap = [link] cells; weight = [link] unit // link_cap (a vehicle's share of its link, in
# units of 1 / unit); unit = [1] lcm of the capacities; pocket_link = [approach] its pocket's link (-1: none)

UPSTREAM = Choice("upstream", "front_run", ("front_run", "movement"),
                  "a stage's upstream vehicles on an approach: the front run its green can serve now (a held vehicle "
                  "blocks the shared lane) or every vehicle making its movements (Varaiya's x(l, m))")
VARIANT = Choice("variant", "varaiya", ("varaiya", "capacity"),
                 "the pressure: Varaiya's vehicle counts, or capacity-aware (Gregoire et al. 2015): occupancies (a "
                 "link's vehicles over its cells), no upstream for an approach whose front the stage cannot let go "
                 "now (red, or its exit link full), and a stage that can serve nobody now never chosen while another "
                 "can (the default beyond the paper's network: core.readings)", physical="capacity")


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
def _count_pockets(net, tr, run, pocket_n):
    """The left turns in each approach's pocket (core/network/pockets.py) before its line: a queue of
    their own, which every stage that shows the left turn green can serve (also counted apart
    in ``pocket_n``)."""
    cap = tr.lv_pos.shape[1]
    for a in range(net.appr_pocket.shape[0]):
        lane = net.appr_pocket[a]
        stop = net.lane_len[lane] - 2
        r = tr.lane_head[lane]
        for _ in range(tr.lane_count[lane]):
            if tr.lv_pos[lane, r] < stop:
                pocket_n[a] += 1
                for mask in range(8):
                    if (mask >> LEFT) & 1:
                        run[a, mask] += 1
            r = r + 1 if r + 1 < cap else 0


@stage_kernel
def upstream_runs(w, run, broken, front_run, front, pocket_n):
    """Per approach and set of turns (mask), the vehicles making those turns on the incoming
    link and the entry queue of a network entry link (with ``front_run``: from the front up
    to the first vehicle that turns otherwise and so blocks its lane). Without turns every
    vehicle goes straight (link counts, no walk). Also the turn of each approach's front
    vehicle on its lane (``front``: the first that crosses the lane's line, so not a left turn
    bound for its pocket) and the vehicles in each pocket (``pocket_n``)."""
    net, tr = w.net, w.tr
    run[:, :] = 0
    broken[:, :] = False
    front[:] = -1
    pocket_n[:] = 0
    n_entries = tr.q_count.shape[0]
    if not w.env.turns[0]:
        for a in range(run.shape[0]):
            link = net.appr_link_in[a]
            n = tr.link_count[link]
            if net.link_entry[link] >= 0:
                n += tr.q_count[net.link_entry[link]]
            for mask in range(1, 8, 2):
                run[a, mask] = n
            if n > 0:
                front[a] = STRAIGHT
        return
    cap = tr.lv_pos.shape[1]
    pockets = net.appr_pocket.shape[0] > 0 and net.appr_pocket[0] >= 0
    for lane in range(tr.lane_count.shape[0]):
        r = tr.lane_head[lane]
        for _ in range(tr.lane_count[lane]):
            a = net.lane_appr[lane, tr.lv_pos[lane, r]]
            if a >= 0:
                turn = net.mv_turn[tr.lv_mv[lane, r]]
                leaves = pockets and turn == LEFT
                _count_vehicle(run, broken, a, turn, front_run, leaves)
                if front[a] < 0 and not leaves:
                    front[a] = turn
            r = r + 1 if r + 1 < cap else 0
    if pockets:
        _count_pockets(net, tr, run, pocket_n)
    qcap = tr.q_gen.shape[1]
    for e in range(n_entries):   # queued vehicles, head first: their route is drawn already
        a = net.lane_appr[e, 0]
        for k in range(tr.q_count[e]):
            t_gen = tr.q_gen[e, (tr.q_head[e] + k) % qcap]
            mv, _ = plan_turn(True, w.env.keys[3], w.env.turn_p53, vehicle_serial(t_gen, e, n_entries), 0, e, 0,
                              net.lane_mv, net.lane_appr, net.line_mv, net.mv_merge)
            turn = net.mv_turn[mv]
            leaves = pockets and turn == LEFT
            _count_vehicle(run, broken, a, turn, front_run, leaves)
            if front[a] < 0 and not leaves:
                front[a] = turn


@inline_kernel
def stage_pressure(i, act, net, link_count, run, exists):
    """The stage's pressure: per approach, the vehicles its green movements can serve
    (:func:`upstream_runs`) minus, per green movement with traffic (``exists``), the vehicles
    on the link it leaves the box into."""
    p = 0
    for d in range(net.int_appr.shape[1]):
        a = net.int_appr[i, d]
        if a < 0:
            continue
        mask = 0
        green = net.appr_green[a, act]   # bit τ: the stage shows turn τ green
        for turn in range(3):
            if exists[a, turn] and (green >> turn) & 1:
                mask |= 1 << turn
                p -= link_count[net.cell_link[net.mv_exit[a, turn]]]
        p += run[a, mask]
    return p


@inline_kernel
def capacity_pressure(i, act, net, link_count, run, s):
    """``variant = capacity``: the stage's pressure in units of 1 / ``s.unit`` of occupancy, and
    whether it can serve a vehicle now. Per approach: if the stage lets a front vehicle go now
    (the lane's front or the pocket's, its movement green and its exit link not full), the
    vehicles its green serves (:func:`upstream_runs`; the lane's, at most the link's capacity,
    over the link's capacity; the pocket's over the pocket's), else none; minus, per green
    movement with traffic, the occupancy of the link it leaves the box into."""
    p = 0
    serves = False
    for d in range(net.int_appr.shape[1]):
        a = net.int_appr[i, d]
        if a < 0:
            continue
        mask = 0
        can_go = False
        green = net.appr_green[a, act]   # bit τ: the stage shows turn τ green
        for turn in range(3):
            if s.exists[a, turn] and (green >> turn) & 1:
                mask |= 1 << turn
                out = net.cell_link[net.mv_exit[a, turn]]
                p -= link_count[out] * s.weight[out]
                if link_count[out] < s.link_cap[out] and (s.front[a] == turn or (turn == LEFT and s.pocket_n[a] > 0)):
                    can_go = True
        if can_go:
            serves = True
            pocket = s.pocket_n[a] if (mask >> LEFT) & 1 else 0
            link = net.appr_link_in[a]
            p += min(run[a, mask] - pocket, s.link_cap[link]) * s.weight[link]
            if pocket > 0:
                p += pocket * s.weight[s.pocket_link[a]]
    return p, serves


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
            upstream_runs(w, s.run, s.broken, s.front_run[0], s.front, s.pocket_n)
            counted = True
        next_decision[i] = t + slot
        current = action[i]
        best, best_p, best_serves = current, -1 << 62, False
        for act in range(int_n_actions[i]):
            if s.capacity[0]:
                p, serves = capacity_pressure(i, act, w.net, w.tr.link_count, s.run, s)
                decisions.set_cost(cost_lo, cost_hi, window, i, act, -p / s.unit[0], -p / s.unit[0], np.nan)
            else:  # Varaiya's: every stage counts as serving
                p, serves = stage_pressure(i, act, w.net, w.tr.link_count, s.run, s.exists), True
                decisions.set_cost(cost_lo, cost_hi, window, i, act, -p, -p, np.nan)
            # a stage that can serve a vehicle beats one that cannot; else the larger pressure, ties keep the current
            if (serves and not best_serves) or (serves == best_serves and (p > best_p or (p == best_p
                                                                                      and act == current))):
                best, best_p, best_serves = act, p, serves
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
                   "upstream-minus-downstream vehicle count; queues read directly. Beyond the paper's network "
                   "capacity-aware by default (variant: occupancies; a stage that can serve nobody is passed over).")
    params = (
        Param("slot_s", 10, 1, 600, "time between two decisions of an intersection (default: setup time "
              "+ minimum green, the shortest slot in which a switch completes and serves)", integer=True, unit="s"),
        UPSTREAM,
        VARIANT,
    )
    run_chunk = staticmethod(run_chunk)

    def make_state(self):
        sc, arrays = self.scenario, self.network.arrays
        link_cap = np.bincount(arrays.cell_link[arrays.cell_link >= 0], minlength=len(arrays.link_lane)).astype(np.int64)
        unit = int(np.lcm.reduce(link_cap[link_cap > 0]))
        pockets = arrays.appr_pocket
        pocket_link = np.array([arrays.cell_link[arrays.lane_cell[lane, 0]] if lane >= 0 else -1 for lane in pockets],
                               np.int64)
        return MaxPressureState(slot=np.array([self.values["slot_s"]], np.int64),
                                next_decision=np.zeros(self.network.n_intersections, np.int64),
                                run=np.zeros((len(self.network.arrays.appr_int), 8), np.int64),
                                broken=np.zeros((len(self.network.arrays.appr_int), 8), np.bool_),
                                exists=self.network.turn_shares(sc) > 0,
                                front_run=np.array([self.values["upstream"] == "front_run"]),
                                capacity=np.array([self.values["variant"] == "capacity"]),
                                front=np.full(len(arrays.appr_int), -1, np.int64),
                                pocket_n=np.zeros(len(arrays.appr_int), np.int64),
                                link_cap=link_cap, weight=unit // np.maximum(link_cap, 1),
                                unit=np.array([unit], np.int64), pocket_link=pocket_link)
