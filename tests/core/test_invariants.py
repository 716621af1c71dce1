"""Physics invariants checked at every step of a busy network: no two vehicles in a cell, one
stream at a time in a box, nobody crosses a stop line on red or during setup time, nobody
enters a blocked box, vehicles conserved."""

import numpy as np
import pytest

from core.config import Scenario
from core.controllers import registry
from core.network import Network
from core.simulation import Simulation


def _state(sim):
    v = sim.vehicles()
    return dict(zip(v["serial"].tolist(), zip(v["lane"].tolist(), v["pos"].tolist()))), v


def _check_run(scenario, steps, network=None):
    sim = Simulation(scenario, network=network)
    net = sim.network.arrays
    occ = sim.world.tr.occ
    sig = sim.world.sig
    lane_apprs = {lane: np.flatnonzero(net.appr_lane == lane).tolist() for lane in range(net.lane_len.shape[0])}
    crossings = 0
    for _ in range(steps):
        before, _ = _state(sim)
        occupied_before = occ.copy()
        in_setup_before = sim.signals()["setup_left"] > 0
        sim.step(1)
        after, v = _state(sim)

        # an agent decides only when its signal is not in setup time (Algorithm 1, line 4)
        assert not (sim.last_decisions()["decided"] & in_setup_before).any(), "decided during setup time"

        # one vehicle per cell, and the occupancy array agrees with the vehicles
        assert len(np.unique(v["cell"])) == len(v["cell"])
        assert (occ >= 0).sum() == len(v["cell"])
        assert np.array_equal(occ[v["cell"]], v["lane"])

        # a box holds vehicles of one stream (axis) at a time
        for i in range(net.int_box.shape[0]):
            lanes = occ[net.int_box[i]]
            axes = {int(net.lane_axis[lane]) for lane in lanes if lane >= 0}
            assert len(axes) <= 1, f"box {i} shared by both streams"

        # conservation: generated = completed + in network + in entry queues
        met, tr = sim.world.met, sim.world.tr
        assert met.generated.sum() == met.completed.sum() + len(v["cell"]) + tr.q_count.sum()

        # crossing a stop line needs a green that was shown during this step
        green_during = (sig.setup_left == 0) & (sig.green_time >= 1)
        for serial, (lane, pos) in after.items():
            if serial not in before:
                continue
            old = before[serial][1]
            for a in lane_apprs[lane]:
                stop = net.appr_stop[a]
                if old < stop <= pos:
                    crossings += 1
                    i = net.appr_int[a]
                    assert green_during[i] and net.appr_serving[a, sig.action[i]], "crossed on red"
                    exit_cell = net.lane_cell[lane, stop + 2]
                    assert occupied_before[exit_cell] < 0, "entered a blocked box"
    return sim, crossings


def _every_controller():
    for name in registry.names():
        for detection in (("rvd", "vsn") if registry.get(name).uses_detection else ("rvd",)):
            yield name, detection


@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_invariants_every_step_every_controller(controller, detection):
    """Every controller (and detection it reads) on a saturated 2 × 2 grid, every step."""
    scenario = Scenario(grid=(2, 2), q=720, slow_fraction=0.3, controller=controller, detection=detection,
                        duration_s=600, seed=7)
    sim, crossings = _check_run(scenario, 600)
    assert crossings > 150
    assert sim.world.sig.switches.sum() > 0  # the signals really switched while the checks ran


@pytest.mark.parametrize("controller, detection", list(_every_controller()))
def test_invariants_every_step_on_uneven_blocks(controller, detection):
    """Every controller on a grid of uneven blocks (links of 6 to 30 cells, a network
    description compiled, core.network.compiler): every step."""
    scenario = Scenario(grid=(2, 3), q=600, slow_fraction=0.3, controller=controller, detection=detection,
                        duration_s=600, seed=3)
    net = Network.grid(2, 3, we_links=(10, 25, 8, 30), ns_links=(12, 20, 6))
    sim, crossings = _check_run(scenario, 600, network=net)
    assert crossings > 150 and sim.world.sig.switches.sum() > 0


@pytest.mark.parametrize("controller", ["fixed", "maxpressure"])
def test_invariants_every_step_busy_grid(controller):
    scenario = Scenario(grid=(3, 3), q=720, slow_fraction=0.3, controller=controller, duration_s=900, seed=11)
    sim, crossings = _check_run(scenario, 900)
    assert crossings > 500  # the checks above really saw traffic crossing
    assert sim.world.met.completed.sum() > 0


def test_invariants_with_zero_setup_time():
    scenario = Scenario(grid=(2, 2), q=900, setup_time_s=0, controller="fixed", duration_s=600, seed=5,
                        controller_params={"cycle_s": 12})
    _check_run(scenario, 600)
