"""Every bad scenario value is refused with a message naming the field and the limit."""

import pytest

from core.config import ConfigError, Scenario


@pytest.mark.parametrize(
    "fields, field, words",
    [
        ({"q": -1}, "q", "between 0 and 3600"),
        ({"q": 4000}, "q", "between 0 and 3600"),
        ({"q": float("nan")}, "q", "between 0 and 3600"),
        ({"q": "fast"}, "q", "must be a number"),
        ({"slow_fraction": 1.5}, "slow_fraction", "between 0 and 1"),
        ({"slow_fraction": -0.1}, "slow_fraction", "between 0 and 1"),
        ({"p_fast": 2}, "p_fast", "between 0 and 1"),
        ({"grid": (0, 4)}, "grid", "between 1 and 64"),
        ({"grid": "4by4"}, "grid", "ROWSxCOLS"),
        ({"grid": "²x²"}, "grid", "ASCII digits"),          # str.isdigit() would take these
        ({"grid": "٤x٤"}, "grid", "ASCII digits"),
        ({"grid": "9" * 5000 + "x1"}, "grid", "ASCII digits"),
        ({"grid": (4,)}, "grid", "two integers"),
        ({"link_cells": 2}, "link_cells", "between 3 and 1000"),
        ({"duration_s": 0}, "duration_s", "between 1 and"),
        ({"duration_s": -60}, "duration_s", "between 1 and"),
        ({"duration_s": 10.5}, "duration_s", "integer"),
        ({"seed": -1}, "seed", "between 0 and"),
        ({"v_max": 0}, "v_max", "between 1 and 5"),
        ({"setup_time_s": 61}, "setup_time_s", "between 0 and 60"),
        ({"min_green_s": 0}, "min_green_s", "between 1 and 600"),
        ({"detection": "radar"}, "detection", "rvd, vsn"),
        ({"controller": "nope"}, "controller", "unknown controller"),
        ({"controller_params": {"cycle_s": 8}}, "controller_params.cycle_s", "at least"),
        ({"controller_params": {"bogus": 1}}, "controller_params.bogus", "unknown parameter"),
        ({"controller": "maxpressure", "controller_params": {"slot_s": 0}}, "controller_params.slot_s",
         "between 1 and 600"),
        ({"record_decisions": "yes"}, "record_decisions", "true or false"),
        ({"v_max": 1, "p_slow": 1.0}, "p_slow", "never move"),
        ({"controller_params": {"cycle_s": float("inf")}}, "controller_params.cycle_s", "between 4 and 600"),
        ({"controller_params": {"cycle_s": 30.5}}, "controller_params.cycle_s", "integer"),
        ({"record_decisions": True, "grid": (32, 32)}, "record_decisions", "exceeds"),
    ],
)
def test_bad_value_is_refused_naming_field(fields, field, words):
    with pytest.raises(ConfigError) as info:
        Scenario(**fields)
    assert info.value.field == field
    assert str(info.value).startswith(f"{field}:")
    assert words in str(info.value)


def test_unknown_field_is_refused_by_name():
    with pytest.raises(ConfigError) as info:
        Scenario.from_dict({"q": 100, "speed": 3})
    assert info.value.field == "speed"


def test_defaults_are_the_papers_experiment_and_round_trip():
    s = Scenario()
    assert (s.grid, s.link_cells, s.q, s.slow_fraction, s.p_fast, s.p_slow, s.v_max, s.duration_s) == \
        ((4, 4), 40, 540.0, 0.2, 0.2, 0.8, 2, 10800)
    assert (s.setup_time_s, s.min_green_s) == (5, 5)
    assert Scenario.from_dict(s.to_dict()) == s
    assert Scenario(grid="3x5").grid == (3, 5)
    with pytest.raises(TypeError):
        s.controller_params["cycle_s"] = 10


def test_replace_validates():
    with pytest.raises(ConfigError):
        Scenario().replace(q=-3)
    assert Scenario().replace(controller="maxpressure").controller_params == {"slot_s": 10, "upstream": "front_run",
                                                                          "variant": "varaiya"}


UNEVEN = {"kind": "grid", "rows": 2, "cols": 3, "we_links": [10, 25, 8, 30], "ns_links": [12, 20, 6]}


def test_a_grid_network_spec_is_read_into_the_grid_fields_and_keeps_the_grids_run_key():
    from core.run import scenario_key

    plain = Scenario(network={"kind": "grid", "rows": 2, "cols": 3, "link_cells": 20, "stages": "lead-lefts"},
                     controller="fixed")
    assert (plain.grid, plain.link_cells, plain.stages, plain.network) == ((2, 3), 20, "lead-lefts", None)
    old = Scenario(grid=(2, 3), link_cells=20, stages="lead-lefts", controller="fixed")
    assert plain == old and scenario_key(plain.to_dict()) == scenario_key(old.to_dict())
    assert Scenario(network={"kind": "grid", "we_links": [40] * 5, "ns_links": [40] * 5}).network is None


def test_uneven_blocks_stay_in_the_network_field_and_name_their_own_run():
    from core.run import scenario_key

    s = Scenario(network=UNEVEN, controller="soc2m", q=400)
    assert s.grid == (2, 3) and s.link_cells == 30 and s.shortest_link == 6
    assert s.to_dict()["network"] == {"kind": "grid", "we_links": [10, 25, 8, 30], "ns_links": [12, 20, 6]}
    assert Scenario.from_dict(s.to_dict()) == s and hash(s) == hash(Scenario.from_dict(s.to_dict()))
    assert s.replace(q=500).network == s.network
    assert scenario_key(s.to_dict()) != scenario_key(Scenario(grid=(2, 3), link_cells=30, controller="soc2m",
                                                              q=400).to_dict())
    assert Scenario.from_stored(Scenario(grid=(2, 3)).to_dict() | {"network": None}).network is None
    with pytest.raises(TypeError):
        s.network["we_links"] = (1, 2, 3, 4)


@pytest.mark.parametrize("network, field, words", [
    (5, "network", "an object with a 'kind'"),
    ({"kind": "sumo"}, "network.kind", "must be one of grid"),
    ({"kind": "grid", "lanes": 2}, "network.lanes", "unknown key"),
    ({**UNEVEN, "we_links": [10, 25, 8]}, "network.we_links", "4 link lengths"),
    ({**UNEVEN, "ns_links": [12, 2, 6]}, "network.ns_links[1]", "between 3 and 1000 cells"),
    ({**UNEVEN, "link_cells": 40}, "network.link_cells", "the longest of we_links and ns_links is 30"),
    ({**UNEVEN, "rows": 0}, "grid", "between 1 and 64"),
])
def test_a_bad_network_spec_is_refused_naming_the_key(network, field, words):
    with pytest.raises(ConfigError) as err:
        Scenario(network=network)
    assert err.value.field == field and words in str(err.value), str(err.value)


def test_a_network_spec_and_a_field_that_disagree_are_refused_and_its_links_bound_the_pockets():
    with pytest.raises(ConfigError, match=r"network.rows: says '2x3', but the scenario's grid is '3x3'"):
        Scenario(grid=(3, 3), network={"kind": "grid", "rows": 2, "cols": 3})
    with pytest.raises(ConfigError, match="at most the shortest link − 2 = 4"):
        Scenario(network=UNEVEN, pocket_cells=6, turn_left=0.2)
    with pytest.raises(ConfigError, match="keep_clear: 'room' needs links of at least 4 cells"):
        Scenario(network={**UNEVEN, "ns_links": [12, 20, 3]}, keep_clear="room")
