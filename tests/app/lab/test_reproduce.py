"""`socsim reproduce` and `socsim sweep` end to end on tiny designs; the claim verdicts on
constructed data whose answer is known."""

import csv
import json
import math

import pytest

from app.cli import main
from app.lab.claims import evaluate_claims
from app.lab.reproduce import CSV_COLUMNS
from app.lab.designs import PAPER_FIGURES

VERDICTS = {"supported", "not supported", "mixed", "mixed (inconclusive: nothing significant)", "not evaluated"}


def _csv(path):
    lines = path.read_text().splitlines()
    comments = [line for line in lines if line.startswith("#")]
    rows = list(csv.DictReader(line for line in lines if not line.startswith("#")))
    return comments, rows


def _claim_rows(text):
    """The rows of the claims table (the tables after "## Criteria" are the behaviour tables)."""
    head = text.split("## Criteria")[0]
    return [line for line in head.splitlines() if line.startswith("| ") and line[2].isdigit()]


def test_reproduce_all_writes_csv_png_and_summary(tmp_path, capsys):
    out = tmp_path / "results"
    args = ["reproduce", "--figure", "all", "--runs", "2", "--hours", "0.05", "--grid", "1x1", "--out", str(out),
            "--workers", "1", "--no-progress"]
    assert main(args) == 0
    command = "socsim " + " ".join(args)
    for number, fig in PAPER_FIGURES.items():
        comments, rows = _csv(out / f"fig{number}.csv")
        assert list(rows[0]) == CSV_COLUMNS
        assert len(rows) == fig.n_points
        assert {r["controller"] for r in rows} == set(fig.controllers)
        assert all(r["n"] == "2" and r["seeds"] == "1 2" and r["figure"] == str(number) for r in rows)
        assert all(float(r["ci95_lo_s"]) <= float(r["mean_delay_s"]) <= float(r["ci95_hi_s"]) for r in rows)
        text = "\n".join(comments)
        assert f"command: {command}" in text and "runs per point: 2; hours per run: 0.05" in text
        png = (out / f"fig{number}.png").read_bytes()
        assert png[:8] == b"\x89PNG\r\n\x1a\n"
        import matplotlib.image

        image = matplotlib.image.imread(out / f"fig{number}.png")
        assert image.ndim == 3 and image.shape[0] > 300 and image.shape[1] > 500
        first = json.loads((out / f"fig{number}-runs.jsonl").read_text().splitlines()[0])
        assert first["_header"]["command"] == command and first["_header"]["runs_per_point"] == 2
    summary = (out / "summary.md").read_text()
    assert f"command: {command}" in summary and "runs per point: 2; hours per run: 0.05" in summary
    claims = _claim_rows(summary)
    assert len(claims) == 4 and [c.split("|")[1].strip() for c in claims] == ["1", "2", "3", "4"]
    assert all(c.split("|")[4].strip().strip("*") in VERDICTS for c in claims)
    assert "State of the art" in summary and "## Criteria" in summary
    assert "## How the controllers behave" in summary and "| q [veh/h] | sotl | soc |" in summary
    assert "summary:" in capsys.readouterr().out

    # run again: everything is stored, nothing is redone or duplicated
    lines = {n: len((out / f"fig{n}-runs.jsonl").read_text().splitlines()) for n in PAPER_FIGURES}
    assert main(args) == 0
    for n in PAPER_FIGURES:
        assert len((out / f"fig{n}-runs.jsonl").read_text().splitlines()) == lines[n] + 1  # one more header


def test_reproduce_one_figure_summarizes_what_is_there(tmp_path):
    out = tmp_path / "results"
    assert main(["reproduce", "--figure", "8", "--runs", "1", "--hours", "0.02", "--grid", "1x1", "--out", str(out),
                 "--workers", "1", "--no-progress"]) == 0
    assert sorted(p.name for p in out.iterdir()) == ["fig8-runs.jsonl", "fig8.csv", "fig8.png", "summary.md"]
    _, rows = _csv(out / "fig8.csv")
    assert all(r["n"] == "1" and r["ci95_lo_s"] == "" for r in rows)  # one run: no interval
    verdicts = [c.split("|")[4].strip().strip("*") for c in _claim_rows((out / "summary.md").read_text())]
    assert verdicts[1:] == ["not evaluated", "not evaluated", "not evaluated"]  # Figs. 5, 6 missing


def test_reproduce_refuses_bad_input(capsys, tmp_path):
    out = tmp_path / "unused"
    with pytest.raises(SystemExit) as err:
        main(["reproduce", "--figure", "5", "--runs", "0", "--out", str(out)])
    assert err.value.code == 2 and "runs: must be an integer between 1" in capsys.readouterr().err
    assert not out.exists()  # nothing written on a refused request
    with pytest.raises(SystemExit):
        main(["reproduce", "--figure", "9"])


def test_sweep_command_stores_rows_and_prints_points_and_paired_differences(tmp_path, capsys):
    out = tmp_path / "sweep.jsonl"
    args = ["sweep", "--grid", "1x1", "--hours", "0.05", "--vary", "q=150,300", "--vary", "controller=soc,soc2",
            "--runs", "3", "--out", str(out), "--workers", "1", "--no-progress", "--json"]
    assert main(args) == 0
    result = json.loads(capsys.readouterr().out)
    assert [p["values"] for p in result["points"]] == [{"q": q, "controller": c} for q in (150.0, 300.0)
                                                       for c in ("soc", "soc2")]
    assert all(p["n"] == 3 and p["seeds"] == [1, 2, 3] for p in result["points"])
    assert [(d["group"], d["a"], d["b"]) for d in result["paired_differences"]] == [
        ({"q": 150.0}, "soc", "soc2"), ({"q": 300.0}, "soc", "soc2")]
    assert result["runs_per_point"] == 3 and result["command"].startswith("socsim sweep")
    lines = out.read_text().splitlines()
    assert len(lines) == 1 + 12 and json.loads(lines[0])["_header"]["command"] == result["command"]
    with pytest.raises(SystemExit) as err:
        main(["sweep", "--vary", "colour=red", "--out", str(out)])
    assert err.value.code == 2 and "vary.colour: unknown field" in capsys.readouterr().err


# -- claims on constructed data -----------------------------------------------------------


def _rows(figure, delay, runs=6):
    """Rows of a figure whose delay is delay(controller, x) plus seed noise shared by all points
    (common random numbers) and a little noise of its own."""
    design = PAPER_FIGURES[figure]
    rows = []
    point = 0
    for x in design.axis_values:
        for c in design.controllers:
            for rep in range(runs):
                seed = 1 + rep
                shared = 5.0 * math.sin(seed * 1.7)
                own = 0.3 * math.sin(seed * 3.1 + point)
                scenario = dict(design.fixed, **{design.axis: x}, controller=c, seed=seed)
                rows.append({"key": f"{figure}-{point}-{rep}", "point": point, "rep": rep, "seed": seed,
                             "values": {design.axis: x, "controller": c}, "scenario": scenario,
                             "measures": {"avg_delay_s": delay(c, x) + shared + own}})
            point += 1
    return rows


def _as_paper(c, x):
    """The paper's story: interval methods below sotl/soc; soc2 best at low q, soc2m best at high q
    (60 % below the state of the art at 720) and flat in f."""
    if x <= 1.0:  # an f axis: everyone grows with f but soc2m
        return {"sotl": 120, "soc": 110, "soc2": 100, "socm": 90, "soc2m": 60}[c] + (0 if c == "soc2m" else 80 * x)
    if x < 400:
        return {"sotl": 60, "soc": 50, "soc2": 20, "socm": 30, "soc2m": 35}[c] + x / 10
    return {"sotl": 300, "soc": 250, "soc2": 200, "socm": 150, "soc2m": 60}[c] + x / 10


def _against_paper(c, x):
    return {"sotl": 20, "soc": 30, "soc2": 90, "socm": 80, "soc2m": 100}[c] + (300 * x if x <= 1.0 else x / 10)


def test_claims_are_supported_on_data_that_shows_them():
    claims = evaluate_claims({n: _rows(n, _as_paper) for n in PAPER_FIGURES})
    assert [c.verdict for c in claims] == ["supported"] * 4, [c.numbers for c in claims]
    assert "52 of 52" in claims[0].numbers


def test_claims_are_not_supported_on_data_that_contradicts_them():
    claims = evaluate_claims({n: _rows(n, _against_paper) for n in PAPER_FIGURES})
    assert [c.verdict for c in claims] == ["not supported"] * 4, [c.numbers for c in claims]
