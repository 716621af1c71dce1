"""The one defaults rule (core/readings.py, issue 28; docs/model.md, "The defaults rule"): the
paper's readings on the paper's network, the physical ones beyond it; a value set always wins;
the scenario records the values used, so run keys never depend on the rule."""

import pytest

from core.config import KEY_NEUTRAL, KEY_NEUTRAL_PARAMS, ConfigError, Scenario, paper_readings
from core.controllers import registry
from core.readings import FIELD_DEFAULTS, PAPER_NETWORK, physical_defaults
from core.run import scenario_key

PAPER = {"keep_clear": "cell", "empty_stage": "hold", "pocket_queues": "apart", "variant": "varaiya"}
PHYSICAL = {"keep_clear": "room", "empty_stage": "leave", "pocket_queues": "coupled", "variant": "capacity"}
LEAVING = [{"turn_left": 0.2}, {"turn_right": 0.1}, {"stages": "protected-lefts"}, {"stages": "lead-lefts"},
           {"turn_left": 0.2, "pocket_cells": 8}]


def _readings(scenario: Scenario) -> dict:
    """The rule's readings a scenario holds (those its controller declares)."""
    out = {"keep_clear": scenario.keep_clear}
    out.update({k: v for k, v in scenario.controller_params.items() if k in PAPER})
    return out


def _expected(controller: str, values: dict) -> dict:
    declared = {p.name for p in registry.get(controller).params}
    return {k: v for k, v in values.items() if k == "keep_clear" or k in declared}


@pytest.mark.parametrize("controller", registry.names())
def test_the_papers_network_keeps_the_papers_readings_and_run_keys(controller):
    """On the paper's network the defaults rule keeps every run key. The one default changed on
    purpose since (issue 27: the agents' ``in_min_green = skip``, no reading of the rule) makes
    the default run a new run; with ``decide`` it is the run stored before."""
    scenario = Scenario(controller=controller)
    assert not physical_defaults(scenario)
    assert _readings(scenario) == _expected(controller, PAPER)
    assert paper_readings(scenario) == scenario
    agent = "in_min_green" in scenario.controller_params
    if agent:
        assert scenario.controller_params["in_min_green"] == "skip"
        default_key = scenario_key(scenario.to_dict())
        scenario = Scenario(controller=controller, controller_params={"in_min_green": "decide"})
    data = scenario.to_dict()
    before = {k: v for k, v in data.items() if k not in KEY_NEUTRAL}   # a run stored before these fields existed
    before["controller_params"] = {k: v for k, v in data["controller_params"].items() if k not in KEY_NEUTRAL_PARAMS}
    assert scenario_key(data) == scenario_key(before)
    if agent:
        assert default_key != scenario_key(before)


@pytest.mark.parametrize("fields", LEAVING)
@pytest.mark.parametrize("controller", registry.names())
def test_beyond_the_papers_network_the_readings_are_the_physical_ones(controller, fields):
    scenario = Scenario(controller=controller, **fields)
    assert physical_defaults(scenario)
    assert _readings(scenario) == _expected(controller, PHYSICAL)
    # recorded: a stored copy rebuilds the same scenario under the same key, whatever the rule says later
    again = Scenario.from_dict(scenario.to_dict())
    assert again == scenario and scenario_key(again.to_dict()) == scenario_key(scenario.to_dict())
    paper = paper_readings(scenario)
    assert _readings(paper) == _expected(controller, PAPER)
    assert scenario_key(paper.to_dict()) != scenario_key(scenario.to_dict())


def test_the_rule_reads_only_the_papers_network_fields():
    assert set(PAPER_NETWORK) == {"turn_left", "turn_right", "stages", "pocket_cells"}
    assert set(FIELD_DEFAULTS) == {"keep_clear"}
    for fields in ({"grid": (2, 3)}, {"q": 720}, {"link_cells": 20}, {"detection": "vsn"}, {"entry": "drop"}):
        assert not physical_defaults(Scenario(**fields)), fields


def test_a_value_set_explicitly_always_wins():
    turns = {"turn_left": 0.2, "turn_right": 0.1, "stages": "protected-lefts"}
    assert Scenario(keep_clear="cell", **turns).keep_clear == "cell"
    assert Scenario(keep_clear="room").keep_clear == "room"
    soc = Scenario(controller="soc", controller_params={"empty_stage": "hold"}, **turns)
    assert soc.controller_params["empty_stage"] == "hold"
    assert Scenario(controller="socm", controller_params={"empty_stage": "leave"}).controller_params[
        "empty_stage"] == "leave"
    mp = Scenario(controller="maxpressure", controller_params={"variant": "varaiya"}, pocket_cells=8, turn_left=0.2)
    assert mp.controller_params["variant"] == "varaiya"


def test_replace_decides_again_what_the_rule_decided_and_keeps_what_was_set():
    base = Scenario(controller="soc2m")
    turned = base.replace(turn_left=0.2, pocket_cells=8)
    assert turned.keep_clear == "room" and turned.controller_params["pocket_queues"] == "coupled"
    back = turned.replace(turn_left=0.0, pocket_cells=0)
    assert back == base and back.keep_clear == "cell" and back.controller_params["pocket_queues"] == "apart"
    pinned = Scenario(controller="soc2m", keep_clear="cell", controller_params={"pocket_queues": "apart"})
    kept = pinned.replace(turn_left=0.2, pocket_cells=8)
    assert kept.keep_clear == "cell" and kept.controller_params["pocket_queues"] == "apart"
    other = turned.replace(controller="maxpressure")   # a new controller: its parameters by the rule
    assert other.controller_params["variant"] == "capacity"
    # a round trip through to_dict makes every value a set one (it is what a stored run holds)
    stored = Scenario.from_dict(turned.to_dict()).replace(turn_left=0.0, pocket_cells=0)
    assert stored.keep_clear == "room"


def test_a_stored_row_without_a_reading_runs_the_reading_it_had_then():
    """``from_stored``: a field or parameter the stored dict lacks takes its key-neutral value
    (the run its key names); ``from_dict`` (a new scenario) takes the rule's."""
    data = Scenario(controller="soc", turn_left=0.2, turn_right=0.1, stages="lead-lefts").to_dict()
    del data["keep_clear"]
    del data["controller_params"]["empty_stage"]
    stored = Scenario.from_stored(data)
    assert stored.keep_clear == "cell" and stored.controller_params["empty_stage"] == "hold"
    assert scenario_key(stored.to_dict()) == scenario_key(data)
    new = Scenario.from_dict(data)
    assert new.keep_clear == "room" and new.controller_params["empty_stage"] == "leave"


def test_the_rules_room_on_short_links_is_refused_with_the_way_out():
    with pytest.raises(ConfigError) as err:
        Scenario(turn_left=0.2, link_cells=3)
    assert err.value.field == "keep_clear" and "default beyond the paper's network" in str(err.value)
    assert Scenario(turn_left=0.2, link_cells=3, keep_clear="cell").keep_clear == "cell"
    with pytest.raises(ConfigError) as err:
        Scenario(keep_clear="room", link_cells=3)
    assert "default" not in str(err.value)


def test_every_ruled_choice_is_key_neutral_at_its_papers_default():
    """A reading the rule decides must leave the run keys of the paper's network alone: its
    paper default is its key-neutral value."""
    for name in registry.names():
        for p in registry.get(name).params:
            if getattr(p, "physical", None) is not None:
                assert KEY_NEUTRAL_PARAMS.get(p.name) == p.default, (name, p.name)
                assert p.physical in p.choices and p.physical != p.default
    for name, (paper, _) in FIELD_DEFAULTS.items():
        assert KEY_NEUTRAL[name] == paper


def test_a_network_that_leaves_the_papers_network_takes_the_physical_readings():
    """A network given beside a scenario whose own fields are the paper's (turn shares 0, as a
    network with turns of its own asks): the one-way pair (three-approach signals, its own turn
    ratios) leaves the paper's network, so every reading left to the rule takes its physical
    value, and the scenario says so. Under the paper's readings max-pressure locked this
    network (3 086 s of 3 600 at q = 300, docs/model.md); under the physical ones it does not.
    A reading set explicitly stays; the paper's grid given as a network keeps the paper's."""
    from core.network import Network, synthetic
    from core.simulation import Simulation

    net = Network.from_description(synthetic.FIXTURES["one_way_pair"]())
    sim = Simulation(Scenario(q=300, controller="maxpressure", duration_s=3600, seed=3), network=net)
    assert sim.scenario.keep_clear == "room" and sim.scenario.controller_params["variant"] == "capacity"
    assert sim.run().measures["gridlock_s"] is None
    kept = Simulation(Scenario(q=300, controller="maxpressure", keep_clear="cell", duration_s=60,
                               controller_params={"variant": "varaiya"}), network=net).scenario
    assert kept.keep_clear == "cell" and kept.controller_params["variant"] == "varaiya"
    agent = Simulation(Scenario(q=300, controller="socm", duration_s=60), network=net).scenario
    assert agent.controller_params["empty_stage"] == "leave" and agent.keep_clear == "room"
    # no room after the joined junctions' 3-cell inner link: the cell rule stays
    joined = Network.from_description(synthetic.FIXTURES["joined_signal"]())
    assert Simulation(Scenario(q=300, controller="maxpressure", duration_s=60), network=joined).scenario.keep_clear \
        == "cell"
    grid = Simulation(Scenario(grid=(2, 2), controller="maxpressure", duration_s=60), network=Network.grid(2, 2))
    assert grid.scenario.keep_clear == "cell" and grid.scenario.controller_params["variant"] == "varaiya"
