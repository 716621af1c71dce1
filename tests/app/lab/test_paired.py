"""app/lab/paired.py: a reading's runs paired with the default's by run key, seed by seed."""

import json

import pytest

from app.lab.paired import main, pair_rows, paired_points
from core.config import ConfigError, Scenario
from core.run import scenario_key


def _row(scenario: Scenario, point: int, delay: float, locked=None) -> dict:
    d = scenario.to_dict()
    return {"key": scenario_key(d), "point": point, "rep": scenario.seed - 1, "seed": scenario.seed,
            "version": "0.2.0", "values": {"q": scenario.q}, "scenario": d,
            "measures": {"avg_delay_s": delay, "gridlock_s": locked}}


def _stores():
    base, alt = [], []
    for q in (120.0, 240.0):
        for seed in (1, 2, 3):
            sc = Scenario(q=q, seed=seed, controller="soc2m", pocket_cells=8, turn_left=0.2, stages="lead-lefts",
                          controller_params={"pocket_queues": "apart"})   # the base: the paper's reading, set
            base.append(_row(sc, int(q), 100.0 + seed + q, locked=3600 if (q, seed) == (240.0, 1) else None))
            if seed < 3 or q == 120.0:  # one run the reading lacks
                coupled = sc.replace(controller_params={**sc.controller_params, "pocket_queues": "coupled"})
                alt.append(_row(coupled, int(q), 90.0 + 2 * seed + q))
    for row in base:  # the base store was written before the parameter existed: its rows lack it
        row["scenario"]["controller_params"].pop("pocket_queues", None)
    return base, alt


def test_each_run_is_paired_with_its_default_twin_and_the_differences_are_per_seed():
    base, alt = _stores()
    pairs = pair_rows(base, alt, "pocket_queues")
    assert len(pairs) == len(alt) == 5
    assert all(b["seed"] == a["seed"] and b["scenario"]["q"] == a["scenario"]["q"] for b, a in pairs)
    points = paired_points(pairs)
    assert [p["values"]["q"] for p in points] == [120.0, 240.0] and [p["n"] for p in points] == [3, 2]
    # q = 120: differences (90 + 2s) − (100 + s) = s − 10 for s = 1, 2, 3
    assert points[0]["diff"]["mean"] == pytest.approx(-8.0) and points[0]["diff"]["sd"] == pytest.approx(1.0)
    assert (points[1]["locked_base"], points[1]["locked_alt"]) == (1, 0)


def test_an_unknown_parameter_is_refused_by_name():
    with pytest.raises(ConfigError, match="param"):
        pair_rows([], [], "pocket_cells")


def test_the_command_writes_the_table(tmp_path):
    base, alt = _stores()
    for name, rows in (("base.jsonl", base), ("alt.jsonl", alt)):
        (tmp_path / name).write_text("\n".join(json.dumps(r) for r in [{"_header": {}}] + rows) + "\n")
    out = tmp_path / "t.md"
    assert main(["--base", str(tmp_path / "base.jsonl"), "--alt", str(tmp_path / "alt.jsonl"), "--param",
                 "pocket_queues", "--out", str(out)]) == 0
    text = out.read_text()
    assert "`pocket_queues` = `coupled` against `apart`" in text
    assert "| 120.0 | 3 | 222 | 214 | -8 | -10 … -6 | 0 | 0 |" in text



@pytest.mark.parametrize("param, base, message", [
    ("pocket_cells", "base.jsonl", "--param: must be one of"),
    ("pocket_queues", "missing.jsonl", "--base: no run store at"),
])
def test_bad_arguments_are_refused_by_name_and_nothing_is_written(tmp_path, capsys, param, base, message):
    rows_base, rows_alt = _stores()
    for name, rows in (("base.jsonl", rows_base), ("alt.jsonl", rows_alt)):
        (tmp_path / name).write_text("\n".join(json.dumps(r) for r in rows) + "\n")
    with pytest.raises(SystemExit):
        main(["--base", str(tmp_path / base), "--alt", str(tmp_path / "alt.jsonl"), "--param", param,
              "--out", str(tmp_path / "t.md")])
    assert message in capsys.readouterr().err
    assert not (tmp_path / "t.md").exists()
