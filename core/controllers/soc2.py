"""SOC_2 (§5.1.3): cost intervals by simulation in the interval microscopic model; the action with the lowest interval centre.

Algorithm 1 and the selection rules: :mod:`core.controllers.agent`; the traffic model:
:mod:`core.controllers.interval_model`.
"""

from __future__ import annotations

from core.controllers.agent import COST_INTERVAL_SIM, SIMULATED_COST_PARAMS, SELECT_MIN_CENTRE, PredictiveAgent
from core.controllers.registry import register


@register
class Soc2(PredictiveAgent):
    name = "soc2"
    description = "SOC_2 (§5.1.3): cost intervals by simulation in the interval microscopic model; the action with the lowest interval centre."
    params = SIMULATED_COST_PARAMS
    cost_kind = COST_INTERVAL_SIM
    select_kind = SELECT_MIN_CENTRE
