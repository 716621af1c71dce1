"""The lock census (app.lab.locks): a committed locked run is run again to its lock, which is
frozen and closed by a cycle of full links; the table counts it."""

import json
from pathlib import Path

from app.lab.locks import census_markdown, lock_state, locked_rows

RUNS = Path(__file__).resolve().parents[3] / "docs" / "results" / "turns-paper-runs.jsonl"


def _row(controller, stages, pockets, q, seed):
    for line in RUNS.read_text().splitlines():
        row = json.loads(line)
        v = row.get("values", {})
        if (v.get("controller"), v.get("stages"), v.get("pocket_cells", 0), v.get("q"), row.get("seed")) == \
                (controller, stages, pockets, q, seed):
            return row
    raise AssertionError("run not in the committed store")


def test_a_committed_lock_is_frozen_and_closed_by_a_cycle():
    row = _row("fixed", "lead-lefts", 8, 360.0, 12)   # fixed time locks at 3 188 s there
    assert row["measures"]["gridlock_s"] == 3188
    state = lock_state(row)
    assert state["frozen"] and state["cycles"]
    assert all(c["links"] >= 2 and c["kind"] in ("block", "box") for c in state["cycles"])
    assert state["held_at_lines"] == 0          # fixed time: no front waits for the signal alone
    text = census_markdown([state], "turns-paper-runs.jsonl", 1)
    assert "| lead-lefts | 8 | fixed | 1 | 1 |" in text


def test_locked_rows_takes_the_first_locked_runs_of_each_point():
    rows = [{"point": p, "rep": r, "measures": {"gridlock_s": None if (p + r) % 2 else 100}}
            for p in range(3) for r in range(4)]
    picked = locked_rows(rows, per_point=1)
    assert [(r["point"], r["rep"]) for r in picked] == [(0, 0), (1, 1), (2, 0)]
    assert len(locked_rows(rows, per_point=5)) == 6


def test_locked_rows_group_by_scenario_not_by_the_point_number_another_sweep_stored():
    """A design store may hold rows copied from another sweep, numbered by that sweep's points:
    the point is the scenario but its seed."""
    def row(point, seed, q, locked=True):
        return {"point": point, "rep": seed - 1, "seed": seed, "scenario": {"q": q, "seed": seed},
                "measures": {"gridlock_s": 100 if locked else None}}

    rows = [row(0, 1, 60.0), row(0, 2, 60.0), row(0, 1, 120.0), row(5, 3, 120.0), row(5, 1, 180.0, locked=False)]
    picked = locked_rows(rows, per_point=1)
    assert [(r["scenario"]["q"], r["seed"]) for r in picked] == [(60.0, 1), (120.0, 1)]


def test_the_census_command_refuses_a_missing_store_and_a_bad_count(tmp_path, capsys):
    import pytest

    from app.lab.locks import main

    for argv, text in ((["--runs", str(tmp_path / "none.jsonl")], "--runs: no run store"),
                       (["--per-point", "0"], "--per-point: must be >= 1")):
        with pytest.raises(SystemExit) as err:
            main(argv + ["--out", str(tmp_path / "out.md")])
        assert err.value.code == 2 and text in capsys.readouterr().err
    assert not (tmp_path / "out.md").exists() and not (tmp_path / "none.jsonl").exists()


def test_the_census_can_be_limited_to_runs_whose_scenario_matches(tmp_path, capsys):
    """``--where FIELD=VALUE`` keeps the runs whose scenario has that value, a number matching
    its stored float (``q=360``: fixed time with pockets under lead-lefts, every run locked; one
    analysed); a malformed clause or an unknown field is refused by name."""
    import pytest

    from app.lab.locks import main

    out = tmp_path / "census.md"
    assert main(["--runs", str(RUNS), "--out", str(out), "--workers", "1", "--per-point", "1",
                 "--where", "stages=lead-lefts", "--where", "pocket_cells=8", "--where", "controller=fixed",
                 "--where", "q=360"]) == 0
    text = out.read_text()
    assert "where `stages=lead-lefts, pocket_cells=8, controller=fixed, q=360`" in text
    assert "- 1 locked states" in text and "| lead-lefts | 8 | fixed | 1 |" in text
    for bad, said in ((["--where", "stages"], "must be FIELD=VALUE"), (["--where", "colour=red"], "'colour'")):
        with pytest.raises(SystemExit):
            main(["--runs", str(RUNS), "--out", str(out), *bad])
        assert said in capsys.readouterr().err
