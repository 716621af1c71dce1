"""Registry and the two baseline controllers."""

from core.config import Scenario
from core.controllers import registry
from core.network import EASTBOUND
from core.simulation import Simulation


def test_registry_lists_controllers_with_parameters():
    specs = {s["name"]: s for s in registry.describe_all()}
    assert set(specs) == {"fixed", "maxpressure", "sotl", "soc", "soc2", "socm", "soc2m"}
    assert {p["name"] for p in specs["fixed"]["params"]} == {"cycle_s", "offset_we_s", "offset_ns_s", "program"}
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


def test_fixed_time_runs_each_signals_own_program_with_program_network():
    """``program = network``: each signal's program from its description (stage order, greens
    with the transition included, offset), here WE for 20 s then NS for 40 s, shifted by 7 s; the
    default stays the equal greens of ``cycle_s`` (the grid builder's own program is those)."""
    from dataclasses import replace

    from core.network import Network
    from core.network.builders import grid
    from core.network.description import Program

    d = grid(1, 1, 20)
    signal = d.signals[0]
    d = replace(d, signals=(replace(signal, program=Program(("WE", "NS"), (20, 40), 7)),))
    net = replace(Network.from_description(d), rows=1, cols=1)
    sc = Scenario(grid=(1, 1), link_cells=20, q=0, controller="fixed", duration_s=240,
                  controller_params={"program": "network"})
    sim = Simulation(sc, network=net)
    requested = []
    for _ in range(240):
        sim.step(1)
        requested.append(int(sim.world.dec.chosen[0]))
    # second t is t = 1 … 240; the program's second u = (t - 7) mod 60: WE (action 1) for u < 20, NS after
    want = [1 if (t - 7) % 60 < 20 else 0 for t in range(0, 240)]
    assert requested == want
    default = Simulation(sc.replace(controller_params={}), network=net.copy())
    assert default.controller.initial_actions().tolist() == [0]          # equal greens, offset 0: NS first
    grid_net = Network.grid(1, 1, 20)                                    # the builder's program: the equal greens
    a = Simulation(sc.replace(controller_params={"program": "network"}), network=grid_net.copy())
    b = Simulation(sc.replace(controller_params={}), network=grid_net.copy())
    assert (a.controller.make_state().end == b.controller.make_state().end).all()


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
