"""SOTL-platoon (§5.1.1; Gershenson 2005, pseudo-code of Cools et al. 2013).

Each signal has a counter κ, set to zero when it turns red and increased every second by the
number of vehicles approaching it (within ``count_cells``: 80 m = 11 cells) while it is red.
When the red signal's κ reaches θ the action switches, unless the green has lasted less than
φ_min, or 1 … μ vehicles are approaching the green signal within ``platoon_cells`` (25 m = 3
cells): the platoon is let through. With m stages (Gershenson & Rosenblueth 2012), every red
stage keeps its counter and the switch goes to the first stage after the green one in cycle
order whose κ reached θ (:func:`next_due`); a stage's vehicles are those whose movement it
shows green. *Approaching* vehicles are moving ones (v > 0, SPEC §5;
``platoon_count = "all"`` counts standing ones too, the ablation's reading): a queue standing
behind a blocked exit is no platoon, and counting it stops SOTL switching for good.
Vehicles are read from the detection (:mod:`core.detection`): exact cells and speeds under
VSN, the point estimate at the free-flow speed (``FREE_SPEED``, 1.5 cells/s) under RVD (moving: it advanced in the last second).
The decision record holds −κ of each action as its cost (the red action's counter; lower is
more urgent).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.controllers.agent import make_observation_for
from core.controllers.base import Controller
from core.controllers.registry import register
from core.detection import observe
from core.jit import OFF, inline_kernel, kernel, stage_kernel
from core.network import ALL_TURNS, STAGE_SETS
from core.params import Choice, Param

PLATOON_COUNT = Choice("platoon_count", "moving", ("moving", "all"),
                       "vehicles the platoon rule counts near the green signal: approaching ones (v > 0, "
                       "Gershenson's 'approaching') or every vehicle, standing ones included")

SotlConfig = namedtuple(
    "SotlConfig",
    [
        "vsn",            # detection: True VSN, False RVD (the point estimate)
        "theta",          # threshold θ of the counter κ, vehicle-seconds
        "mu",             # platoon size μ kept together
        "count_cells",    # distance counted for κ, cells
        "platoon_cells",  # distance of the platoon rule, cells
        "phi_min",        # minimum green φ_min, s
        "moving_only",    # the platoon rule counts approaching (moving) vehicles only
        "interval",       # False: under RVD, the point estimate (a value, not a literal: SOTL then calls
                          # the agents' compiled rvd_update, not a second specialisation)
    ],
)

SotlState = namedtuple(
    "SotlState",
    [
        "obs",          # core.detection.Observation (point estimate under RVD)
        "config",       # SotlConfig
        "counters",     # [intersection, action] κ of each action's signal
        "prev_action",  # [intersection] action green at the previous step
    ],
)


@kernel
def approaching(i, action, cells, act_appr, appr_green, obs_n, turn, xp, vp, stop, moving_only):
    """Vehicles within ``cells`` of the stop line whose movement ``action`` shows green (all
    vehicles of an approach it serves whole; with ``moving_only``, those with speed > 0)."""
    count = 0
    for j in range(act_appr.shape[2]):
        a = act_appr[i, action, j]
        if a < 0:
            break
        green = appr_green[a, action]
        for k in range(obs_n[a]):
            if xp[a, k] >= stop - cells:
                if (not moving_only or vp[a, k] > 0) and (green == ALL_TURNS or (green >> turn[a, k]) & 1):
                    count += 1
            else:
                break  # front first: the rest are farther away
    return count


@inline_kernel
def next_due(counters, i, green, m, theta):
    """The first red stage after ``green`` in cycle order whose counter reached θ, else -1
    (with two stages: the red one if its κ ≥ θ)."""
    for k in range(1, m):
        a = (green + k) % m
        if counters[i, a] >= theta:
            return a
    return -1


@stage_kernel
def decide(w, s):
    c, obs = s.config, s.obs
    observe(w.net, w.tr, obs, c.vsn, c.interval, OFF)  # RVD serial (the agents' specialisation)
    act_appr, appr_green, int_n_actions = w.net.act_line, w.net.line_green, w.net.int_n_actions  # per stop line
    obs_n, turn, xp, vp, stop = obs.n, obs.turn, obs.xp, obs.vp, obs.stop
    counters, prev_action = s.counters, s.prev_action
    action, deciding, request, green_time = w.sig.action, w.sig.deciding, w.sig.request, w.sig.green_time
    dec = w.dec
    cost_lo, cost_hi, window = dec.cost_lo, dec.cost_hi, dec.window
    chosen_rec, certain_rec, decided, n_decisions, n_uncertain = (dec.chosen, dec.certain, dec.decided,
                                                                  dec.n_decisions, dec.n_uncertain)
    for i in range(action.shape[0]):
        m = int_n_actions[i]
        green = action[i]
        if green != prev_action[i]:
            counters[i, prev_action[i]] = 0.0  # that signal just turned red
            prev_action[i] = green
        for a in range(m):  # every red stage's counter
            if a != green:
                counters[i, a] += approaching(i, a, c.count_cells, act_appr, appr_green, obs_n, turn, xp, vp, stop,
                                              False)
        if not deciding[i]:
            continue
        nxt = next_due(counters, i, green, m, c.theta)
        platoon = approaching(i, green, c.platoon_cells, act_appr, appr_green, obs_n, turn, xp, vp, stop,
                              c.moving_only)
        switch = green_time[i] >= c.phi_min and not (1 <= platoon <= c.mu) and nxt >= 0
        chosen = nxt if switch else green
        for a in range(m):
            decisions.set_cost(cost_lo, cost_hi, window, i, a, -counters[i, a], -counters[i, a], 0.0)
        request[i] = chosen
        decisions.record(chosen_rec, certain_rec, decided, n_decisions, n_uncertain, i, chosen, True)


@kernel
def run_chunk(w, s, t_end, threads):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w, threads)


@register
class Sotl(Controller):
    name = "sotl"
    description = ("SOTL-platoon (§5.1.1, Gershenson 2005): switch when the red signal's vehicle counter "
                   "reaches θ, keeping platoons of 1…μ vehicles together.")
    uses_detection = True
    stage_sets = tuple(STAGE_SETS)
    pockets = True  # one queue per stop line (core.detection, core.network.stages.line_stage_tables)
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
        v, net = self.values, self.network
        config = SotlConfig(vsn=self.scenario.detection == "vsn", theta=float(v["theta"]), mu=int(v["mu"]),
                            count_cells=int(v["count_cells"]), platoon_cells=int(v["platoon_cells"]),
                            phi_min=int(v["phi_min_s"]), moving_only=v["platoon_count"] == "moving", interval=False)
        return SotlState(obs=make_observation_for(self, interval_estimate=False), config=config,
                         counters=np.zeros((net.n_intersections, net.max_actions)),
                         prev_action=self.initial_actions().astype(np.int64))
