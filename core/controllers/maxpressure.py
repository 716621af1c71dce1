"""Max-pressure control (Varaiya 2013), the modern baseline.

Every ``slot_s`` seconds an intersection serves the action with the largest pressure, the
sum over its movements of (vehicles upstream − vehicles downstream). With straight routes an
approach is one movement: upstream = vehicles on the incoming link (plus the entry queue for
a network entry link), downstream = vehicles on the link after the box. Queues are read
directly from the simulation (no detection model). Ties keep the current action. The
decision record holds −pressure as each action's cost (lower is better, like every cost).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.params import Param
from core.controllers.base import Controller
from core.controllers.registry import register
from core.jit import inline_kernel, kernel

MaxPressureState = namedtuple("MaxPressureState", ["slot", "next_decision"])


@inline_kernel
def approach_pressure(a, appr_link_in, appr_link_out, link_entry, link_count, q_count):
    """Upstream minus downstream vehicles of approach ``a``."""
    link_in = appr_link_in[a]
    upstream = link_count[link_in]
    entry = link_entry[link_in]
    if entry >= 0:
        upstream += q_count[entry]
    return upstream - link_count[appr_link_out[a]]


@inline_kernel
def decide(w, s):
    t = w.tr.clock[0]
    act_appr, int_n_actions = w.net.act_appr, w.net.int_n_actions
    appr_link_in, appr_link_out, link_entry = w.net.appr_link_in, w.net.appr_link_out, w.net.link_entry
    link_count, q_count = w.tr.link_count, w.tr.q_count
    action, deciding, request = w.sig.action, w.sig.deciding, w.sig.request
    dec = w.dec
    cost_lo, cost_hi, window = dec.cost_lo, dec.cost_hi, dec.window
    chosen_rec, certain_rec, decided, n_decisions, n_uncertain = (dec.chosen, dec.certain, dec.decided,
                                                                  dec.n_decisions, dec.n_uncertain)
    next_decision, slot = s.next_decision, s.slot[0]
    for i in range(next_decision.shape[0]):
        if not deciding[i] or t < next_decision[i]:
            continue
        next_decision[i] = t + slot
        current = action[i]
        best, best_p = current, -1 << 62
        for act in range(int_n_actions[i]):
            p = 0
            for k in range(act_appr.shape[2]):
                a = act_appr[i, act, k]
                if a < 0:
                    break
                p += approach_pressure(a, appr_link_in, appr_link_out, link_entry, link_count, q_count)
            decisions.set_cost(cost_lo, cost_hi, window, i, act, -p, -p, np.nan)
            if p > best_p or (p == best_p and act == current):
                best, best_p = act, p
        request[i] = best
        decisions.record(chosen_rec, certain_rec, decided, n_decisions, n_uncertain, i, best, True)


@kernel
def run_chunk(w, s, t_end):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w)


@register
class MaxPressure(Controller):
    name = "maxpressure"
    description = ("Max-pressure (Varaiya 2013): every slot, serve the action with the largest "
                   "upstream-minus-downstream vehicle count; queues read directly.")
    params = (
        Param("slot_s", 10, 1, 600, "time between two decisions of an intersection (default: setup time "
              "+ minimum green, the shortest slot in which a switch completes and serves)", integer=True, unit="s"),
    )
    run_chunk = staticmethod(run_chunk)

    def make_state(self):
        return MaxPressureState(slot=np.array([self.values["slot_s"]], np.int64),
                                next_decision=np.zeros(self.network.n_intersections, np.int64))
