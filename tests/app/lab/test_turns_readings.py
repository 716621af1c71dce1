"""The turns design's readings paired seed by seed (app/lab/turns_readings.py)."""

from pathlib import Path

from app.lab.turns_readings import BASE, DESIGN, SINGLE_READINGS, _rows, overview, pair_runs, readings_markdown

RESULTS = Path(__file__).resolve().parents[3] / "docs" / "results"


def _run(controller, q, seed, delay, *, locked=False, switches=100.0, pockets=0, values=None, stages="protected-lefts"):
    scenario = {"controller": controller, "q": q, "stages": stages, "detection": "rvd", "seed": seed}
    if pockets:
        scenario["pocket_cells"] = pockets
    return {"seed": seed, "point": 0, "rep": seed - 1, "values": values or {"q": q},
            "scenario": scenario,
            "measures": {"avg_delay_s": delay, "gridlock_s": 900 if locked else None,
                         "switches_per_intersection_h": switches}}


def test_runs_pair_by_design_point_and_seed_whatever_their_store_varied():
    base = [_run("soc", 60.0, s, 100.0 + s) for s in (1, 2, 3)] + [_run("soc", 120.0, 1, 500.0)]
    # the alternative store varied other fields (its ``values`` differ): the scenario decides
    alt = [_run("soc", 60.0, s, 50.0 + s, values={"controller": "soc", "q": 60.0}) for s in (1, 2, 3, 4)]
    alt.append(_run("soc", 60.0, 1, 10.0, pockets=8))     # another design point: no twin
    pairs = pair_runs(base, alt)
    assert [(b["seed"], a["seed"]) for b, a in pairs] == [(1, 1), (2, 2), (3, 3)]
    assert all(b["values"] == a["values"] == {"stages": "protected-lefts", "detection": "rvd",
                                              "controller": "soc", "pocket_cells": 0, "q": 60.0} for b, a in pairs)


def test_the_overview_counts_locks_and_significant_points():
    base, alt = [], []
    for s in range(1, 6):
        base += [_run("soc", 60.0, s, 1000.0 + s, locked=True, switches=10.0), _run("soc", 120.0, s, 200.0 + s)]
        alt += [_run("soc", 60.0, s, 100.0 + 2 * s, switches=30.0), _run("soc", 120.0, s, 200.0 + s + (1 if s % 2 else -1))]
    (row,) = overview(pair_runs(base, alt))
    assert (row["controller"], row["points"], row["runs"]) == ("soc", 2, 10)
    assert (row["locked_base"], row["locked_alt"]) == (5, 0)
    assert (row["switches_base"], row["switches_alt"]) == ((10 + 100) / 2, (30 + 100) / 2)
    assert (row["better"], row["worse"]) == (1, 0)   # q = 60 far better; q = 120 a wash


def test_the_committed_tables_pair_every_run_of_the_design():
    design = _rows(RESULTS / DESIGN)
    pairs = pair_runs(_rows(RESULTS / BASE), design)
    assert len(pairs) == len(design) == 8640
    text = (RESULTS / "turns-readings.md").read_text()
    assert text == readings_markdown(RESULTS)      # the committed tables are the stores' tables
    assert f"{len(pairs)} paired runs." in text
    for name, reading, value in SINGLE_READINGS:
        assert f"### `{reading} = {value}` (`{name}`" in text
