"""SOTL-platoon (§5.1.1; Gershenson 2005, pseudo-code of Cools et al. 2013).

Each signal has a counter κ, set to zero when it turns red and increased every second by the
number of vehicles approaching it (within ``count_cells``: 80 m = 11 cells) while it is red.
When the red signal's κ reaches θ the action switches, unless the green has lasted less than
φ_min, or 1 … μ vehicles are approaching the green signal within ``platoon_cells`` (25 m = 3
cells): the platoon is let through. *Approaching* vehicles are moving ones (v > 0, SPEC §5;
``platoon_count = "all"`` counts standing ones too, the ablation's reading): a queue standing
behind a blocked exit is no platoon, and counting it stops SOTL switching for good.
Vehicles are read from the detection (:mod:`core.detection`): exact cells and speeds under
VSN, the point estimate at 1.5 cells/s under RVD (moving: it advanced in the last second).
The decision record holds −κ of each action as its cost (the red action's counter; lower is
more urgent).
"""

from __future__ import annotations

from core import decisions, engine
from core.params import Choice, Param
from core.controllers.agent import make_agent_state, observe
from core.controllers.base import Controller
from core.controllers.registry import register
from core.jit import inline_kernel, kernel
from core.signals import N_ACTIONS


COUNT_MOVING, COUNT_ALL = 0, 1
PLATOON_COUNT = Choice("platoon_count", "moving", ("moving", "all"),
                       "vehicles the platoon rule counts near the green signal: approaching ones (v > 0, "
                       "Gershenson's 'approaching') or every vehicle, standing ones included")


@kernel
def approaching(i, axis, cells, int_appr, appr_axis, obs_n, xp, vp, stop, moving_only):
    """Vehicles within ``cells`` of the stop line on the approaches of ``axis`` (with
    ``moving_only``, those with speed > 0)."""
    count = 0
    for d in range(4):
        a = int_appr[i, d]
        if appr_axis[a] != axis:
            continue
        for k in range(obs_n[a]):
            if xp[a, k] >= stop - cells:
                if not moving_only or vp[a, k] > 0:
                    count += 1
            else:
                break  # front first: the rest are farther away
    return count


@inline_kernel
def decide(w, s):
    observe(w, s)
    theta, mu, count_cells, platoon_cells, phi_min = s.sotl[0], s.sotl[1], s.sotl[2], s.sotl[3], s.sotl[4]
    moving_only = s.sotl[5] == COUNT_MOVING
    int_appr, appr_axis = w.net.int_appr, w.net.appr_axis
    obs_n, xp, vp, stop = s.obs.n, s.obs.xp, s.obs.vp, s.obs.params[0]
    counters, prev_action = s.counters, s.prev_action
    action, deciding, request, green_time = w.sig.action, w.sig.deciding, w.sig.request, w.sig.green_time
    dec = w.dec
    cost_lo, cost_hi, window = dec.cost_lo, dec.cost_hi, dec.window
    chosen_rec, certain_rec, decided, n_decisions, n_uncertain = (dec.chosen, dec.certain, dec.decided,
                                                                  dec.n_decisions, dec.n_uncertain)
    for i in range(action.shape[0]):
        green = action[i]
        if green != prev_action[i]:
            counters[i, prev_action[i]] = 0.0  # that signal just turned red
            prev_action[i] = green
        red = 1 - green
        counters[i, red] += approaching(i, red, count_cells, int_appr, appr_axis, obs_n, xp, vp, stop, False)
        if not deciding[i]:
            continue
        platoon = approaching(i, green, platoon_cells, int_appr, appr_axis, obs_n, xp, vp, stop, moving_only)
        switch = green_time[i] >= phi_min and not (1 <= platoon <= mu) and counters[i, red] >= theta
        chosen = red if switch else green
        for a in range(N_ACTIONS):
            decisions.set_cost(cost_lo, cost_hi, window, i, a, -counters[i, a], -counters[i, a], 0.0)
        request[i] = chosen
        decisions.record(chosen_rec, certain_rec, decided, n_decisions, n_uncertain, i, chosen, True)


@kernel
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
        PLATOON_COUNT,
    )
    run_chunk = staticmethod(run_chunk)

    def make_state(self):
        v = self.values
        state = make_agent_state(self, interval=False,
                                 sotl=(v["theta"], v["mu"], v["count_cells"], v["platoon_cells"], v["phi_min_s"],
                                       PLATOON_COUNT.index(v["platoon_count"])))
        state.prev_action[:] = self.initial_actions()
        return state
