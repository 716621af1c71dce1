"""SOTL-platoon (§5.1.1; Gershenson 2005, pseudo-code of Cools et al. 2013).

Each signal has a counter κ, set to zero when it turns red and increased every second by the
number of vehicles approaching it (within ``count_cells``: 80 m = 11 cells) while it is red.
When the red signal's κ reaches θ the action switches, unless the green has lasted less than
φ_min, or 1 … μ vehicles are within ``platoon_cells`` (25 m = 3 cells) of the green signal
(the platoon is let through). Vehicles are read from the detection (:mod:`core.detection`):
exact cells under VSN, the point estimate at 1.5 cells/s under RVD. The decision record holds
−κ of each action as its cost (the red action's counter; lower is more urgent).
"""

from __future__ import annotations

from numba import njit

from core import decisions, engine
from core.config import Param
from core.controllers.agent import make_agent_state, observe
from core.controllers.base import Controller
from core.controllers.registry import register
from core.signals import N_ACTIONS


@njit(cache=True)
def _approaching(w, s, i, axis, cells):
    """Vehicles within ``cells`` of the stop line on the approaches of ``axis``."""
    net, obs = w.net, s.obs
    stop = obs.params[0]
    count = 0
    for d in range(4):
        a = net.int_appr[i, d]
        if net.appr_axis[a] != axis:
            continue
        for k in range(obs.n[a]):
            if obs.xp[a, k] >= stop - cells:
                count += 1
            else:
                break  # front first: the rest are farther away
    return count


@njit(cache=True, inline="always")
def decide(w, s):
    observe(w, s)
    theta, mu, count_cells, platoon_cells, phi_min = s.sotl[0], s.sotl[1], s.sotl[2], s.sotl[3], s.sotl[4]
    sig, dec = w.sig, w.dec
    for i in range(sig.action.shape[0]):
        green = sig.action[i]
        if green != s.prev_action[i]:
            s.counters[i, s.prev_action[i]] = 0.0  # that signal just turned red
            s.prev_action[i] = green
        red = 1 - green
        s.counters[i, red] += _approaching(w, s, i, red, count_cells)
        if not sig.deciding[i]:
            continue
        platoon = _approaching(w, s, i, green, platoon_cells)
        switch = (sig.green_time[i] >= phi_min and not (1 <= platoon <= mu) and s.counters[i, red] >= theta)
        chosen = red if switch else green
        for a in range(N_ACTIONS):
            decisions.set_cost(dec.cost_lo, dec.cost_hi, dec.window, i, a, -s.counters[i, a], -s.counters[i, a],
                               0.0)
        sig.request[i] = chosen
        decisions.record(dec.chosen, dec.certain, dec.decided, dec.n_decisions, dec.n_uncertain, i, chosen, True)


@njit(cache=True)
def run_chunk(w, s, t_end):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w)


@register
class Sotl(Controller):
    name = "sotl"
    description = ("SOTL-platoon (§5.1.1, Gershenson 2005): switch when the red signal's vehicle counter "
                   "reaches θ, keeping platoons of 1…μ vehicles together.")
    uses_detection = True
    params = (
        Param("theta", 50, 1, 10000, "threshold θ of the counter κ (vehicle-seconds)"),
        Param("mu", 3, 0, 50, "platoon size μ kept together at the green signal", integer=True),
        Param("count_cells", 11, 1, 200, "distance counted for κ (80 m)", integer=True, unit="cells"),
        Param("platoon_cells", 3, 1, 200, "distance for the platoon rule (25 m)", integer=True, unit="cells"),
        Param("phi_min_s", 5, 0, 600, "minimum green φ_min", integer=True, unit="s"),
    )
    run_chunk = staticmethod(run_chunk)

    def make_state(self):
        v = self.values
        state = make_agent_state(self, interval=False,
                                 sotl=(v["theta"], v["mu"], v["count_cells"], v["platoon_cells"], v["phi_min_s"]))
        state.prev_action[:] = self.initial_actions()
        return state
