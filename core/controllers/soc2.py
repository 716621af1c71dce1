"""SOC_2 (§5.1.3): cost intervals by simulation in the interval microscopic model; the action with the lowest interval centre.

Algorithm 1 frame, traffic models and selection rules: :mod:`core.controllers.agent`.
"""

from __future__ import annotations

from numba import njit

from core import engine
from core.controllers.agent import COST_INTERVAL_SIM, SELECT_MIN_CENTRE, PredictiveAgent, decide_frame
from core.controllers.registry import register


@njit(cache=True, inline="always")
def decide(w, s):
    decide_frame(w, s, COST_INTERVAL_SIM, SELECT_MIN_CENTRE)


@njit(cache=True)
def run_chunk(w, s, t_end):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w)


@register
class Soc2(PredictiveAgent):
    name = "soc2"
    description = "SOC_2 (§5.1.3): cost intervals by simulation in the interval microscopic model; the action with the lowest interval centre."
    run_chunk = staticmethod(run_chunk)
