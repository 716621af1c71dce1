"""SOC (§5.1.2, Helbing et al. 2005 / Lämmer & Helbing 2008): eq. 12 cost and eq. 13 window
from a queue model with a constant free-flow speed (1.5 cells/s) and a constant saturation
flow measured from the CA (:mod:`core.calibration`); the action of minimum cost.

Algorithm 1 frame and the queue model: :mod:`core.controllers.agent`.
"""

from __future__ import annotations

from core.calibration import SOC_SATURATION_FLOW_VEH_S
from core.params import Param
from core.controllers.agent import COST_QUEUE_EQ12, SELECT_MIN, T_CRIT, PredictiveAgent
from core.controllers.registry import register


@register
class Soc(PredictiveAgent):
    name = "soc"
    description = ("SOC (§5.1.2): eq. 12 cost and eq. 13 window from a queue model (constant free-flow "
                   "speed and saturation flow); the action of minimum cost.")
    params = (
        T_CRIT,
        Param("free_speed", 1.5, 0.1, 5.0, "free-flow speed of the queue model (mean of the classes)",
              unit="cells/s"),
        Param("saturation_flow_veh_s", round(SOC_SATURATION_FLOW_VEH_S, 4), 0.01, 1.0,
              "saturation flow of the queue model, measured from the CA (core/calibration.py)", unit="veh/s"),
    )
    interval_estimate = False
    cost_kind = COST_QUEUE_EQ12
    select_kind = SELECT_MIN
