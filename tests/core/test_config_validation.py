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
