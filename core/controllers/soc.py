"""SOC (§5.1.2, Helbing et al. 2005 / Lämmer & Helbing 2008): eq. 12 cost and eq. 13 window
from a queue model with a constant free-flow speed (1.5 cells/s) and a constant saturation
flow measured from the CA (:mod:`core.calibration`); the action of minimum cost.

Algorithm 1: :mod:`core.controllers.agent`; the queue model: :mod:`core.controllers.queue_model`.
"""

from __future__ import annotations

from core.controllers.agent import (
    COST_QUEUE_EQ12,
    EMPTY_STAGE,
    FREE_SPEED,
    IN_MIN_GREEN,
    SATURATION_FLOW,
    SELECT_MIN,
    T_CRIT,
    PredictiveAgent,
)
from core.controllers.registry import register


@register
class Soc(PredictiveAgent):
    name = "soc"
    description = ("SOC (§5.1.2): eq. 12 cost and eq. 13 window from a queue model (constant free-flow "
                   "speed and saturation flow); the action of minimum cost.")
    params = (T_CRIT, FREE_SPEED, SATURATION_FLOW, EMPTY_STAGE, IN_MIN_GREEN)
    interval_estimate = False
    cost_kind = COST_QUEUE_EQ12
    select_kind = SELECT_MIN
