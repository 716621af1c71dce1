"""The CA kernel against the exact Nagel–Schreckenberg result for v_max = 1 on a ring:
J(ρ) = (1 − sqrt(1 − 4 (1−p) ρ (1−ρ))) / 2 (Schreckenberg et al. 1995)."""

import numpy as np
import pytest

from core.config import Scenario
from core.network import Network
from core.simulation import Simulation


def exact_flow(rho, p):
    return (1 - np.sqrt(1 - 4 * (1 - p) * rho * (1 - rho))) / 2


@pytest.mark.parametrize("p", [0.2, 0.5, 0.8])
@pytest.mark.parametrize("rho", [0.1, 0.3, 0.5, 0.8])
def test_ring_flow_matches_exact_nasch_vmax1(p, rho):
    length, warm_min, measure_min = 4000, 30, 100
    sim = Simulation(Scenario(q=0, v_max=1, p_fast=p, duration_s=60 * (warm_min + measure_min), seed=3),
                     network=Network.ring(length))
    n = int(rho * length)
    for cell in np.sort(np.random.default_rng(0).choice(length, n, replace=False))[::-1]:
        sim.place_vehicle(0, int(cell), 0, vel=0)  # front to back
    result = sim.run()
    assert sim.vehicles()["pos"].size == n  # nobody leaves a ring
    # every minute has the same n × 60 vehicle-steps, so the mean of the minutes' mean
    # speeds is the mean speed over the measuring period
    speed = np.mean(result.timeseries["mean_speed_cells_s"][warm_min:])
    assert rho * speed == pytest.approx(exact_flow(rho, p), rel=0.01)
