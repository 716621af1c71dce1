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
from numba import njit

from core import decisions, engine
from core.config import Param
from core.controllers.base import Controller
from core.controllers.registry import register
from core.signals import N_ACTIONS

MaxPressureState = namedtuple("MaxPressureState", ["slot", "next_decision"])


@njit(cache=True, inline="always")
def approach_pressure(net, tr, a):
    """Upstream minus downstream vehicles of approach ``a``."""
    link_in = net.appr_link_in[a]
    upstream = tr.link_count[link_in]
    entry = net.link_entry[link_in]
    if entry >= 0:
        upstream += tr.q_count[entry]
    return upstream - tr.link_count[net.appr_link_out[a]]


@njit(cache=True, inline="always")
def decide(w, s):
    t = w.tr.clock[0]
    net, dec = w.net, w.dec
    for i in range(s.next_decision.shape[0]):
        if not w.sig.deciding[i] or t < s.next_decision[i]:
            continue
        s.next_decision[i] = t + s.slot[0]
        current = w.sig.action[i]
        best, best_p = current, -1 << 62
        for action in range(N_ACTIONS):
            p = 0
            for d in range(4):
                a = net.int_appr[i, d]
                if net.appr_axis[a] == action:
                    p += approach_pressure(net, w.tr, a)
            decisions.set_cost(dec.cost_lo, dec.cost_hi, dec.window, i, action, -p, -p, np.nan)
            if p > best_p or (p == best_p and action == current):
                best, best_p = action, p
        w.sig.request[i] = best
        decisions.record(dec.chosen, dec.certain, dec.decided, dec.n_decisions, dec.n_uncertain, i, best, True)


@njit(cache=True)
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
