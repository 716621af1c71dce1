"""Stored rows name the readings they ran with (app/lab/complete_stores.py, issue 28): every
committed turns store's scenarios are complete, so that ``Scenario.from_dict`` of a row runs the
row's run whatever the defaults rule says, and completing a row never changes its key."""

import json
from pathlib import Path

import pytest

from app.lab.complete_stores import complete_row, complete_store
from core.config import Scenario
from core.controllers import registry
from core.run import scenario_key

RESULTS = Path(__file__).resolve().parents[3] / "docs" / "results"
TURNS_STORES = sorted(RESULTS.glob("turns*-runs.jsonl"))


def _old_row():
    """A soc run of the turns design as stored before keep_clear and empty_stage existed."""
    scenario = Scenario(controller="soc", turn_left=0.2, turn_right=0.1, stages="lead-lefts", keep_clear="cell",
                        controller_params={"empty_stage": "hold"}).to_dict()
    del scenario["keep_clear"], scenario["pocket_cells"], scenario["controller_params"]["empty_stage"]
    return {"key": scenario_key(scenario, "0.2.0"), "version": "0.2.0", "scenario": scenario, "measures": {"x": 1}}


def test_a_row_is_completed_with_the_values_its_key_names():
    row = _old_row()
    done = complete_row(row)
    assert done["key"] == row["key"] and done["measures"] == row["measures"]
    assert done["scenario"]["keep_clear"] == "cell" and done["scenario"]["pocket_cells"] == 0
    assert done["scenario"]["controller_params"]["empty_stage"] == "hold"
    assert Scenario.from_dict(done["scenario"]) == Scenario.from_stored(row["scenario"])
    assert complete_row(done) == done


def test_a_row_whose_key_names_another_run_is_refused():
    row = _old_row()
    row["key"] = scenario_key({**row["scenario"], "q": 1.0}, "0.2.0")
    with pytest.raises(ValueError, match="another key"):
        complete_row(row)


def test_complete_store_keeps_headers_and_order(tmp_path):
    path = tmp_path / "runs.jsonl"
    rows = [{"_header": {"command": "x"}}, _old_row()]
    path.write_text("".join(json.dumps(r, separators=(",", ":")) + "\n" for r in rows))
    assert complete_store(path) == 1
    lines = [json.loads(line) for line in path.read_text().splitlines()]
    assert lines[0] == rows[0] and lines[1] == complete_row(rows[1])
    assert complete_store(path) == 0


def test_every_committed_turns_row_names_its_readings():
    assert len(TURNS_STORES) >= 5
    for path in TURNS_STORES:
        for line in path.read_text().splitlines():
            row = json.loads(line)
            if "_header" in row:
                continue
            sc = row["scenario"]
            assert "keep_clear" in sc and "pocket_cells" in sc, path.name
            declared = {p.name for p in registry.get(sc["controller"]).params}
            # fixed time's plan source (issue 29) is no reading; absent it is "equal", the key-neutral value
            declared -= {"program"} - set(sc["controller_params"])
            assert declared <= set(sc["controller_params"]), (path.name, sc["controller"])
            assert scenario_key(sc, row["version"]) == row["key"], path.name
