"""What-if changes on a running simulation (Simulation.set_demand, switch_controller)."""

import numpy as np
import pytest

from core.config import ConfigError, Scenario
from core.simulation import Simulation

BASE = Scenario(grid=(2, 2), duration_s=900, seed=3, link_cells=20)


def measures(sim):
    return sim.result().measures


def test_setting_the_same_demand_changes_nothing():
    a, b = Simulation(BASE), Simulation(BASE)
    a.step(300)
    b.step(300)
    b.set_demand(q=BASE.q, slow_fraction=BASE.slow_fraction)
    a.step(600)
    b.step(600)
    assert measures(a) == measures(b)


def test_more_demand_from_the_change_on_only():
    a, b = Simulation(BASE), Simulation(BASE)
    a.step(300)
    b.step(300)
    assert measures(a) == measures(b)
    b.set_demand(q=1800)
    assert b.scenario.q == 1800 and b.scenario.slow_fraction == BASE.slow_fraction
    a.step(600)
    b.step(600)
    assert measures(b)["vehicles_generated"] > measures(a)["vehicles_generated"] * 1.5


def test_demand_is_validated_with_the_scenario_limits():
    sim = Simulation(BASE)
    with pytest.raises(ConfigError, match="q: must be between 0 and 3600"):
        sim.set_demand(q=-1)
    with pytest.raises(ConfigError) as err:
        sim.set_demand(slow_fraction=1.5)
    assert err.value.field == "slow_fraction"
    assert sim.scenario == BASE


def test_switching_to_the_same_fixed_plan_keeps_traffic_and_signals():
    a, b = Simulation(BASE), Simulation(BASE)
    a.step(400)
    b.step(400)
    b.switch_controller("fixed")
    a.step(500)
    b.step(500)
    assert measures(a) == measures(b)
    np.testing.assert_array_equal(a.world.sig.action, b.world.sig.action)


@pytest.mark.parametrize("detection", ["rvd", "vsn"])
def test_switching_to_an_interval_agent_mid_run_keeps_the_state(detection):
    sim = Simulation(BASE)
    sim.step(300)
    before = measures(sim)
    switches = sim.world.sig.switches.copy()
    sim.switch_controller("soc2m", detection=detection)
    assert sim.scenario.controller == "soc2m" and sim.scenario.detection == detection
    assert sim.scenario.controller_params["t_crit_s"] == 120
    assert measures(sim) == before                      # nothing changes until the next step
    sim.step(600)
    after = measures(sim)
    assert after["vehicles_generated"] >= before["vehicles_generated"]
    assert (sim.world.sig.switches >= switches).all()
    assert sim.finished


def test_switch_validates_controller_and_params():
    sim = Simulation(BASE)
    with pytest.raises(ConfigError) as err:
        sim.switch_controller("nope")
    assert err.value.field == "controller"
    with pytest.raises(ConfigError) as err:
        sim.switch_controller("fixed", params={"cycle_s": 2})
    assert err.value.field == "controller_params.cycle_s"
    assert sim.scenario == BASE
