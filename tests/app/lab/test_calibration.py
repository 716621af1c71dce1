"""The saturation flow the SOC controller uses is what the CA discharges (core/calibration.py).

Fresh measurements use seeds 101-105, disjoint from the calibration's seeds 1-10, so they
are independent estimates; both are deterministic, so these tests fail only if the model's
discharge changes (then re-run ``python -m app.lab.calibration`` and update the constant).
"""

from functools import lru_cache

import math

import pytest

from app.lab.calibration import measure_saturation_flow
from core.calibration import SOC_SATURATION_FLOW_CI95, SOC_SATURATION_FLOW_VEH_S

pytestmark = pytest.mark.slow  # ten 960 s runs on a 1000-cell link per measurement

SEEDS = range(101, 106)


@lru_cache(maxsize=None)
def measured(slow_fraction):
    return measure_saturation_flow(slow_fraction, seeds=SEEDS)


def test_soc_constant_agrees_with_a_fresh_measurement():
    fast, slow = measured(0.0), measured(1.0)
    fresh = (fast["veh_per_s"] + slow["veh_per_s"]) / 2
    fresh_ci = math.hypot(fast["ci95"], slow["ci95"]) / 2
    # Two independent estimates of one quantity: their difference lies within the sum of the
    # two 95 % half-widths (>= 1.96 sd of the difference, since a + b >= sqrt(a² + b²)).
    assert abs(fresh - SOC_SATURATION_FLOW_VEH_S) <= SOC_SATURATION_FLOW_CI95 + fresh_ci, (
        fresh, fresh_ci, SOC_SATURATION_FLOW_VEH_S)
    for r in (fast, slow):  # what was measured is the discharge of a standing queue
        assert r["queue_check"]["min_jam_cells"] >= r["queue_check"]["required_jam_cells"]


def test_discharge_decreases_with_the_slow_share():
    r0, r5, r1 = measured(0.0), measured(0.5), measured(1.0)
    assert r0["veh_per_s"] - r0["ci95"] > r5["veh_per_s"] + r5["ci95"]
    assert r5["veh_per_s"] - r5["ci95"] > r1["veh_per_s"] + r1["ci95"]


def test_a_dissolved_queue_is_refused():
    # A 1000-vehicle queue of fast vehicles lasts about 1200 s: a 1500 s window outlives it.
    with pytest.raises(RuntimeError, match="standing queue dissolved"):
        measure_saturation_flow(0.0, seeds=[1], duration_s=1500)
