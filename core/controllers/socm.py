"""SOC_M (§5.1.4): eq. 12 in interval arithmetic with G and N from the interval model; Algorithm 2 (switch only when certainly better).

Algorithm 1 and the selection rules: :mod:`core.controllers.agent`; the traffic model:
:mod:`core.controllers.interval_model`.
"""

from __future__ import annotations

from core.controllers.agent import (
    COST_INTERVAL_EQ12,
    EMPTY_STAGE,
    IN_MIN_GREEN,
    POCKET_QUEUES,
    SELECT_ALGORITHM2,
    T_CRIT,
    VMAX_HI,
    VMAX_LO,
    PredictiveAgent,
)
from core.controllers.registry import register


@register
class SocM(PredictiveAgent):
    name = "socm"
    description = "SOC_M (§5.1.4): eq. 12 in interval arithmetic with G and N from the interval model; Algorithm 2 (switch only when certainly better)."
    cost_kind = COST_INTERVAL_EQ12
    select_kind = SELECT_ALGORITHM2
    params = (T_CRIT, VMAX_LO, VMAX_HI, EMPTY_STAGE, IN_MIN_GREEN, POCKET_QUEUES)
