"""SOC_2M (§5.1.5): cost intervals by simulation in the interval model; Algorithm 2 (switch only when certainly better).

Algorithm 1 and the selection rules: :mod:`core.controllers.agent`; the traffic model:
:mod:`core.controllers.interval_model`.
"""

from __future__ import annotations

from core.controllers.agent import COST_INTERVAL_SIM, SIMULATED_COST_PARAMS, SELECT_ALGORITHM2, PredictiveAgent
from core.controllers.registry import register


@register
class Soc2M(PredictiveAgent):
    name = "soc2m"
    description = "SOC_2M (§5.1.5): cost intervals by simulation in the interval model; Algorithm 2 (switch only when certainly better)."
    params = SIMULATED_COST_PARAMS
    cost_kind = COST_INTERVAL_SIM
    select_kind = SELECT_ALGORITHM2
