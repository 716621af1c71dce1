"""``socsim network``: the grid and the synthetic networks written as descriptions, a file
checked (a bad one refused with the element named, exit 2), the schema printed."""

from __future__ import annotations

import json

import pytest

from app.cli import main
from core.network.builders import grid
from core.network.synthetic import FIXTURES
from core.network.validate import load


def test_the_grid_written_is_the_builders_and_checks(tmp_path, capsys):
    path = tmp_path / "g.json"
    assert main(["network", "grid", "--grid", "2x3", "--stages", "lead-lefts", "--pocket-cells", "8", "--q", "360",
                 "--turn-left", "0.2", "--out", str(path)]) == 0
    want = grid(2, 3, 40, "lead-lefts", 8, q=360, turn_left=0.2)
    assert load(json.loads(path.read_text())) == want
    capsys.readouterr()
    assert main(["network", "check", str(path), "--json"]) == 0
    info = json.loads(capsys.readouterr().out)
    assert info["content_hash"] == want.content_hash() and info["junctions"] == {"signal": 6}
    assert info["connections"] == 72 and info["sources"] == 10
    assert info["runs"] is True and info["stages"] == "lead-lefts" and info["lanes"] == 10 + 24   # entries, pockets


def test_check_says_which_element_keeps_a_network_from_running(tmp_path, capsys):
    path = tmp_path / "five.json"
    path.write_text(FIXTURES["five_arm"]().to_json())
    assert main(["network", "check", str(path)]) == 0
    out = capsys.readouterr().out
    assert "a valid network description" in out
    assert ("runs: not yet: network.connections[2] 'in-F0_0>F-out7_0': a second straight movement from lane "
            "'in-F0_0'") in out


@pytest.mark.parametrize("name", sorted(FIXTURES))
def test_every_example_is_printed_as_its_description(name, capsys):
    assert main(["network", "example", name]) == 0
    assert load(json.loads(capsys.readouterr().out)) == FIXTURES[name]()


def test_a_bad_file_exits_2_with_the_element_named(tmp_path, capsys):
    data = grid(1, 1, 10).to_dict()
    data["signals"][0]["stages"][1]["green"].append("ghost")
    path = tmp_path / "bad.json"
    path.write_text(json.dumps(data))
    with pytest.raises(SystemExit) as out:
        main(["network", "check", str(path)])
    assert out.value.code == 2
    err = capsys.readouterr().err
    assert "network.signals[0] 'S0'.stages[1] 'WE'.green" in err and "no connection 'ghost'" in err
    path.write_text("{")
    with pytest.raises(SystemExit):
        main(["network", "check", str(path)])
    assert "is not JSON" in capsys.readouterr().err


def test_the_schema_is_printed(capsys):
    assert main(["network", "schema"]) == 0
    schema = json.loads(capsys.readouterr().out)
    assert schema["title"] == "socsim network description" and "junction" in schema["$defs"]
