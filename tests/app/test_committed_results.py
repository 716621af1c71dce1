"""The results committed under docs/results/ are reproducible by the code as it is now.

A few runs of every figure's run store are run again from their stored scenario and must
give exactly the stored measures (the simulator is deterministic given the seed). This
keeps performance work honest: a kernel change that alters any result fails here, and the
committed figures stay the output of the current model.
"""

import json
from pathlib import Path

import pytest

from core.config import Scenario
from core.simulation import Simulation

RESULTS = Path(__file__).resolve().parents[2] / "docs" / "results"
FIGURES = (5, 6, 7, 8)


def _rows(figure):
    path = RESULTS / f"fig{figure}-runs.jsonl"
    assert path.exists(), f"{path} is missing: docs/results must hold the committed run stores"
    rows = []
    for line in path.read_text().splitlines():
        row = json.loads(line)
        if "_header" not in row:
            rows.append(row)
    return rows


def _sample(figure):
    """Two runs of a figure, first seed: its lowest x (q or f) with the first controller in
    alphabetical order and its highest x with the last (one cheap run, one costly)."""
    rows = [r for r in _rows(figure) if r["rep"] == 0]
    (axis,) = {k for r in rows for k in r["values"] if k != "controller"}
    xs = sorted({r["values"][axis] for r in rows})
    controllers = sorted({r["values"]["controller"] for r in rows})
    wanted = {(xs[0], controllers[0]), (xs[-1], controllers[-1])}
    return [r for r in rows if (r["values"][axis], r["values"]["controller"]) in wanted]


@pytest.mark.parametrize("figure", FIGURES)
def test_committed_runs_reproduce_exactly(figure):
    picks = _sample(figure)
    assert len(picks) == 2, f"fig{figure}-runs.jsonl lacks the first seed of its end points"
    for row in picks:
        result = Simulation(Scenario.from_dict(row["scenario"])).run().to_dict()
        for name in ("avg_delay_s", "vehicles_generated", "vehicles_completed", "switches_per_intersection_h",
                     "uncertain_decision_share"):
            assert result[name] == row["measures"][name], (figure, row["values"], row["seed"], name)
