"""Runs on several threads (``Simulation(threads=…)``) are the serial run, bit for bit.

With more than one thread the lanes of a step move side by side (core.ca.move_lanes_parallel)
and the predictive agents' intersections decide side by side
(core.controllers.agent.decide_parallel); both rely on the iterations sharing nothing they
write. These tests run every controller and detection both ways on a grid at saturation and
compare every measure and the whole decision history.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.config import Scenario
from core.controllers import registry
from core.jit import numba_threads
from core.simulation import Simulation

pytestmark = pytest.mark.skipif(numba_threads() < 2, reason="numba has one thread here (NUMBA_NUM_THREADS)")


def _run(scenario: Scenario, threads: int):
    sim = Simulation(scenario, threads=threads)
    result = sim.run()
    return result.measures, sim.decision_history(), sim.vehicles()


@pytest.mark.parametrize("detection", ["rvd", "vsn"])
@pytest.mark.parametrize("controller", registry.names())
def test_two_threads_give_the_serial_run(controller, detection):
    scenario = Scenario(grid=(5, 4), q=600, slow_fraction=0.2, duration_s=900, seed=3, controller=controller,
                        detection=detection, record_decisions=True)
    serial, parallel = _run(scenario, 1), _run(scenario, 2)
    assert parallel[0] == serial[0]
    assert serial[0]["vehicles_completed"] > 0  # traffic crossed the grid: the runs did something
    for field, values in serial[1].items():
        assert np.array_equal(parallel[1][field], values, equal_nan=True), field
    for field, values in serial[2].items():
        assert np.array_equal(parallel[2][field], values), field


def test_threads_are_checked_and_capped():
    scenario = Scenario(grid=(2, 2), duration_s=10)
    with pytest.raises(ValueError, match="threads"):
        Simulation(scenario, threads=0)
    assert Simulation(scenario, threads=10_000).threads == numba_threads()


def test_a_process_that_loads_the_kernels_from_the_cache_runs():
    """A kernel that calls a parallel one, loaded from the on-disk cache into a process that
    never compiled it, crashed that process (segfault) before numba's thread pool was started
    at import (core.jit). The second interpreter here loads what the first compiled."""
    import subprocess
    import sys

    code = ("from core.config import Scenario; from core.simulation import Simulation; "
            "r = Simulation(Scenario(grid=(2, 2), duration_s=30, controller='soc2m')).run(); "
            "print(r.measures['vehicles_generated'])")
    for _ in range(2):
        done = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, timeout=600)
        assert done.returncode == 0, done.stderr[-2000:]
        assert int(done.stdout.split()[-1]) > 0


@pytest.mark.parametrize("controller", ["maxpressure", "soc2m"])
def test_two_threads_give_the_serial_run_on_uneven_blocks_with_turns(controller):
    """A grid of uneven blocks (links of 6 to 30 cells; Scenario.network) with turning traffic."""
    scenario = Scenario(grid=(2, 3), network={"kind": "grid", "we_links": [10, 25, 8, 30], "ns_links": [12, 20, 6]},
                        q=450, turn_left=0.2, turn_right=0.1, duration_s=900, seed=3, controller=controller,
                        record_decisions=True)
    serial, parallel = _run(scenario, 1), _run(scenario, 2)
    assert parallel[0] == serial[0] and serial[0]["vehicles_completed"] > 0
    for field, values in serial[1].items():
        assert np.array_equal(parallel[1][field], values, equal_nan=True), field
