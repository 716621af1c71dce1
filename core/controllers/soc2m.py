"""SOC_2M (§5.1.5): cost intervals by simulation in the interval model; Algorithm 2 (switch only when certainly better).

Algorithm 1 frame, traffic models and selection rules: :mod:`core.controllers.agent`.
"""

from __future__ import annotations

from numba import njit

from core import engine
from core.controllers.agent import COST_INTERVAL_SIM, SELECT_ALGORITHM2, PredictiveAgent, decide_frame
from core.controllers.registry import register


@njit(cache=True, inline="always")
def decide(w, s):
    decide_frame(w, s, COST_INTERVAL_SIM, SELECT_ALGORITHM2)


@njit(cache=True)
def run_chunk(w, s, t_end):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w)


@register
class Soc2M(PredictiveAgent):
    name = "soc2m"
    description = "SOC_2M (§5.1.5): cost intervals by simulation in the interval model; Algorithm 2 (switch only when certainly better)."
    run_chunk = staticmethod(run_chunk)
