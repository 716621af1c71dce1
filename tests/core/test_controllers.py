"""Registry and the two baseline controllers."""

from core.config import Scenario
from core.controllers import registry
from core.network import EASTBOUND
from core.simulation import Simulation


def test_registry_lists_controllers_with_parameters():
    specs = {s["name"]: s for s in registry.describe_all()}
    assert set(specs) == {"fixed", "maxpressure", "sotl", "soc", "soc2", "socm", "soc2m"}
    assert {p["name"] for p in specs["fixed"]["params"]} == {"cycle_s", "offset_we_s", "offset_ns_s"}
    numeric = [p for s in specs.values() for p in s["params"] if "choices" not in p]
    options = [p for s in specs.values() for p in s["params"] if "choices" in p]
    assert all(p["minimum"] <= p["default"] <= p["maximum"] for p in numeric)
    assert all(p["default"] in p["choices"] for p in options)
    assert {p["name"] for p in specs["soc2m"]["params"]} >= {"window", "horizon", "t_crit_s"}
    assert {p["name"] for p in specs["sotl"]["params"]} >= {"platoon_count"}


def test_fixed_offsets_make_a_green_wave():
    scenario = Scenario(grid=(1, 3), controller="fixed", duration_s=60,
                        controller_params={"cycle_s": 60, "offset_we_s": 30})
    sim = Simulation(scenario)
    assert sim.controller.initial_actions().tolist() == [0, 1, 0]  # offset 0, 30, 60 ≡ 0


def test_maxpressure_serves_the_loaded_approach():
    scenario = Scenario(grid=(1, 1), q=0, controller="maxpressure", duration_s=120)
    sim = Simulation(scenario)
    lane = 2 * 1 + 0  # eastbound lane of row 0 (west approach)
    stop = sim.network.arrays.appr_stop[4 * 0 + EASTBOUND]
    for k in range(8):
        sim.place_vehicle(lane, stop - 1 - k, 0, vel=0)
    assert sim.world.sig.action[0] == 0  # starts with NS green
    sim.step(1)
    dec = sim.world.dec
    assert dec.decided[0] and dec.chosen[0] == 1
    assert dec.cost_lo[0, 1] == -8 and dec.cost_lo[0, 0] == 0
    assert sim.world.sig.action[0] == 1 and sim.world.sig.setup_left[0] > 0
    sim.step(60)
    assert sim.vehicles()["pos"].size < 8  # the queue is being served
