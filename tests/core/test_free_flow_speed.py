"""Paper Fig. 4: on an empty road fast vehicles average 1.8 and slow ones 1.2 cells/step."""

import numpy as np
import pytest

from core.config import Scenario
from core.network import Network
from core.simulation import Simulation


@pytest.mark.parametrize("cls, expected", [(0, 1.8), (1, 1.2)])
def test_free_flow_mean_speed(cls, expected):
    steps = 20000
    sim = Simulation(Scenario(q=0, duration_s=steps, seed=7), network=Network.ring(500))
    sim.place_vehicle(0, 0, cls)
    speeds = np.empty(steps)
    for t in range(steps):
        sim.step(1)
        speeds[t] = sim.vehicles()["vel"][0]
    assert abs(speeds.mean() - expected) < 0.03
    assert set(np.unique(speeds)) <= {1, 2}  # in free flow a vehicle never stops
