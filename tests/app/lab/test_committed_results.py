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

pytestmark = pytest.mark.slow  # 3 h runs of the committed design

RESULTS = Path(__file__).resolve().parents[3] / "docs" / "results"
FIGURES = (5, 6, 7, 8)
MEASURES = ("avg_delay_s", "vehicles_generated", "vehicles_completed", "switches_per_intersection_h",
            "uncertain_decision_share", "setup_share", "gridlock_s", "vehicles_not_generated")


def _rows(figure):
    return _store(f"fig{figure}-runs.jsonl")


def _store(name):
    path = RESULTS / name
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
        _reproduces(row)


def _reproduces(row):
    result = Simulation(Scenario.from_dict(row["scenario"])).run().to_dict()
    for name in MEASURES:
        assert result[name] == row["measures"][name], (row["values"], row["seed"], name)


def test_committed_design_has_the_papers_100_runs_per_point():
    from app.lab.designs import PAPER_FIGURES

    for figure in FIGURES:
        rows = _rows(figure)
        assert len(rows) == PAPER_FIGURES[figure].n_points * 100, figure
        assert {r["rep"] for r in rows} == set(range(100))


def test_every_reading_of_the_committed_ablation_reproduces():
    """One run per alternative reading (first seed, the highest q of Fig. 5, the first
    controller it concerns) from ablation-runs.jsonl, run again from its stored scenario."""
    from app.lab.ablation import READINGS
    from core.config import KEY_NEUTRAL   # fields a row stored before they existed lacks: their neutral value

    rows = _store("ablation-runs.jsonl")
    text = (RESULTS / "ablations.md").read_text()
    for reading in READINGS:
        assert f"`{reading.name}`" in text
        controller = reading.controllers[0]
        alt = reading.apply({"controller_params": {}})

        def is_alternative(row):
            sc = row["scenario"]
            return all(sc["controller_params"].get(k) == v for k, v in alt["controller_params"].items()) and \
                all(sc.get(k, KEY_NEUTRAL.get(k)) == v for k, v in alt.items() if k != "controller_params")

        picks = [r for r in rows if r["seed"] == 1 and r["scenario"]["controller"] == controller
                 and r["scenario"]["q"] == 720.0 and r["scenario"]["slow_fraction"] == 0.2 and is_alternative(r)]
        assert len(picks) == 1, reading.name
        _reproduces(picks[0])


def _reproduce_turns_sample(rows):
    """Rerun 15 runs of a turns design store to their stored measures (first seed, q = 360: the
    costly end): on the shared lane one of each predictive agent, SOTL and max-pressure under one
    detection and stage set each; with pockets fixed time and max-pressure under each stage set,
    SOTL and each agent under one detection and stage set each."""
    picks = [r for r in rows if r["rep"] == 0 and r["values"]["q"] == 360.0 and (
        (r["values"]["controller"], r["values"]["stages"], r["values"]["detection"]) in {
            ("soc2m", "lead-lefts", "rvd"), ("socm", "protected-lefts", "vsn"), ("soc", "lead-lefts", "vsn"),
            ("soc2", "protected-lefts", "rvd"), ("sotl", "lead-lefts", "rvd"),
            ("maxpressure", "protected-lefts", "rvd")}) and "pocket_cells" not in r["values"]]
    picks += [r for r in rows if r["rep"] == 0 and r["values"]["q"] == 360.0 and "pocket_cells" in r["values"] and (
        r["values"]["controller"] in ("fixed", "maxpressure") or (
            r["values"]["controller"], r["values"]["stages"], r["values"]["detection"]) in {
            ("sotl", "protected-lefts", "vsn"), ("soc", "protected-lefts", "rvd"), ("soc2", "lead-lefts", "vsn"),
            ("socm", "lead-lefts", "rvd"), ("soc2m", "protected-lefts", "rvd")})]
    assert len(picks) == 15
    for row in picks:
        _reproduces(row)


def test_the_committed_turns_experiment_is_complete_and_reproduces():
    """docs/results/turns-runs.jsonl holds the whole turns design under the defaults rule (issue
    28: keep_clear = room, empty_stage = leave, pocket_queues = coupled, max-pressure variant =
    capacity; 288 points × 30 runs, the pocket variant included), every run's stored scenario
    records those readings, and a run of each stage set (first seed, q = 360: the costly end),
    one of each predictive agent under one detection and stage set each, fixed time and
    max-pressure with pockets under each stage set, and SOTL and each agent with pockets under
    one detection and stage set each, reruns to its stored measures."""
    from app.lab.turns import TURNS_RUNS, plan_turns

    rows = _store("turns-runs.jsonl")
    keys = {s.key for s in plan_turns(TURNS_RUNS)}
    assert keys <= {r["key"] for r in rows}, "turns-runs.jsonl lacks runs of the design"
    design = [r for r in rows if r["key"] in keys]
    assert all(r["scenario"]["keep_clear"] == "room" for r in design)
    assert all(r["scenario"]["controller_params"].get("variant") == "capacity"
               for r in design if r["scenario"]["controller"] == "maxpressure")
    _reproduce_turns_sample(rows)


def test_the_committed_turns_experiment_under_the_paper_readings_is_complete_and_reproduces():
    """docs/results/turns-paper-runs.jsonl holds the whole turns design with the paper's readings
    set (``--readings paper``, the design as committed before issue 28: 288 points × 30 runs, the
    pocket variant included) and a run of each stage set (first seed, q = 360: the costly end),
    one of each predictive agent under one detection and stage set each, fixed time and
    max-pressure with pockets under each stage set, and SOTL and each agent with pockets under
    one detection and stage set each, reruns to its stored measures."""
    from app.lab.turns import TURNS_RUNS, plan_turns

    rows = _store("turns-paper-runs.jsonl")
    keys = {s.key for s in plan_turns(TURNS_RUNS, readings="paper")}
    assert keys <= {r["key"] for r in rows}, "turns-paper-runs.jsonl lacks runs of the design"
    _reproduce_turns_sample(rows)


def test_the_committed_empty_stage_leave_runs_are_complete_and_reproduce():
    """docs/results/turns-empty-stage-leave-runs.jsonl: SOC and SOC_M with the reading
    ``empty_stage = leave`` on the turns design (2 stage sets × RVD / VSN × shared lane /
    8-cell pockets × 6 q × 30 runs; docs/model.md, "Agents over m stages"); two runs rerun to
    their stored measures."""
    rows = _store("turns-empty-stage-leave-runs.jsonl")
    assert len(rows) == 2 * 2 * 2 * 2 * 6 * 30
    assert all(r["scenario"]["controller_params"]["empty_stage"] == "leave" for r in rows)
    assert {r["scenario"]["controller"] for r in rows} == {"soc", "socm"}
    picks = [r for r in rows if r["seed"] == 1 and r["scenario"]["q"] == 240.0 and (
        (r["scenario"]["controller"], r["scenario"]["stages"], r["scenario"]["detection"],
         r["scenario"]["pocket_cells"]) in {("soc", "protected-lefts", "rvd", 8), ("socm", "lead-lefts", "vsn", 0)})]
    assert len(picks) == 2
    for row in picks:
        _reproduces(row)


def test_the_committed_keep_clear_room_runs_are_complete_and_reproduce():
    """docs/results/turns-keep-clear-room-runs.jsonl: the turns design's fixed time, SOTL,
    SOC_2 and SOC_2M under RVD with keep_clear = room (2 stage sets × shared lane / 8-cell
    pockets × q = 180 … 360 × 30 runs; docs/model.md, "Why the grid locks"); two runs rerun to
    their stored measures."""
    rows = _store("turns-keep-clear-room-runs.jsonl")
    assert len(rows) == 4 * 2 * 2 * 4 * 30
    assert all(r["scenario"]["keep_clear"] == "room" for r in rows)
    picks = [r for r in rows if r["seed"] == 1 and r["scenario"]["q"] == 360.0 and (
        (r["scenario"]["controller"], r["scenario"]["stages"], r["scenario"]["pocket_cells"])
        in {("soc2m", "lead-lefts", 8), ("fixed", "protected-lefts", 0)})]
    assert len(picks) == 2
    for row in picks:
        _reproduces(row)


def test_the_committed_pocket_queues_coupled_runs_are_complete_and_reproduce():
    """docs/results/turns-pocket-queues-coupled-runs.jsonl: SOC_2, SOC_M and SOC_2M with the
    reading ``pocket_queues = coupled`` on the turns design's pocket variant (2 stage sets ×
    RVD / VSN × 6 q × the first 10 seeds; docs/model.md, "Turn pockets: the reading
    pocket_queues"), each paired with its paper-readings run in turns-paper-runs.jsonl
    (docs/results/turns-pocket-queues.md); two runs rerun to their stored measures."""
    from app.lab.paired import pair_rows

    rows = _store("turns-pocket-queues-coupled-runs.jsonl")
    assert len(rows) == 3 * 2 * 2 * 6 * 10
    assert all(r["scenario"]["controller_params"]["pocket_queues"] == "coupled" and r["scenario"]["pocket_cells"] == 8
               for r in rows)
    assert len(pair_rows(_store("turns-paper-runs.jsonl"), rows, "pocket_queues")) == len(rows)
    assert "`pocket_queues` = `coupled`" in (RESULTS / "turns-pocket-queues.md").read_text()
    picks = [r for r in rows if r["seed"] == 1 and (
        (r["scenario"]["controller"], r["scenario"]["stages"], r["scenario"]["detection"], r["scenario"]["q"])
        in {("soc2m", "lead-lefts", "rvd", 300.0), ("socm", "protected-lefts", "vsn", 120.0)})]
    assert len(picks) == 2
    for row in picks:
        _reproduces(row)


def test_socs_locks_with_pockets_under_protected_lefts_are_a_starved_stage():
    """The finding of issue 28's lock check (docs/model.md, "The turns experiment under the
    defaults rule"): SOC with 8-cell pockets under protected-lefts locks because one stage
    starves, not through a cycle of full links. Its first locked run at q = 180 (RVD) is run
    again past its lock: its signals still switch every 10 s at every intersection while some
    stage has been red for more than 1 000 s."""
    import numpy as np

    locked = sorted((r for r in _store("turns-runs.jsonl")
                     if r["scenario"]["controller"] == "soc" and r["scenario"]["stages"] == "protected-lefts"
                     and r["scenario"]["pocket_cells"] == 8 and r["scenario"]["detection"] == "rvd"
                     and r["scenario"]["q"] == 180.0 and r["measures"]["gridlock_s"] is not None),
                    key=lambda r: r["seed"])
    assert len(locked) >= 10
    row = locked[0]
    sim = Simulation(Scenario.from_stored(row["scenario"]))
    sim.step(int(row["measures"]["gridlock_s"]) + 1)
    signals = sim.signals()
    assert np.asarray(signals["red_time"]).max() > 1000
    before = np.asarray(signals["switches"]).copy()
    sim.step(60)
    assert (np.asarray(sim.signals()["switches"]) - before).min() >= 5


def test_the_papers_designs_are_stored_under_the_default_in_min_green():
    """Issue 27: ``in_min_green = skip`` is the default, so every agent run of Figs. 5–8 and of the
    ablation is stored as a ``skip`` run, and each store holds exactly the runs that ``socsim
    reproduce`` plans now (the ablation's base runs are the figures' too)."""
    from app.lab.ablation import plan_ablation
    from app.lab.designs import PAPER_FIGURES
    from core.controllers import registry

    def agent(row):
        return any(p.name == "in_min_green" for p in registry.get(row["scenario"]["controller"]).params)

    for figure in FIGURES:
        rows = _rows(figure)
        assert {s.key for s in PAPER_FIGURES[figure].plan(100)} == {r["key"] for r in rows}, figure
        assert all(r["scenario"]["controller_params"]["in_min_green"] == "skip" for r in rows if agent(r))
    rows = _store("ablation-runs.jsonl")
    planned = {s.key for by_figure in plan_ablation(20).values() for specs in by_figure.values() for s in specs}
    assert len(planned) == 15500 and planned == {r["key"] for r in rows}
    assert all(r["scenario"]["controller_params"]["in_min_green"] == "skip" for r in rows if agent(r))


def test_the_in_min_green_table_is_the_stores():
    """docs/results/in-min-green.md: its `skip` columns (decisions per run, uncertain share) are the
    committed stores' means, store by store and controller by controller."""
    import re

    text = (RESULTS / "in-min-green.md").read_text()
    rows = re.findall(r"^\| (fig\d|ablation) \| (\w+) \| (\d+) \| [\d,]+ \| ([\d,]+) \(\d+%\) \| [\d.]+ \| ([\d.]+) \|$",
                      text, re.M)
    assert len(rows) == 4 * 4 + 4, rows
    stores = {}
    for store, controller, n, decisions, share in rows:
        if store not in stores:
            stores[store] = _store(f"{store}-runs.jsonl")
        mine = [r["measures"] for r in stores[store] if r["scenario"]["controller"] == controller
                and r["scenario"]["controller_params"].get("in_min_green") == "skip"]
        assert len(mine) == int(n), (store, controller)
        assert f"{sum(m['decisions'] for m in mine) / len(mine):,.0f}" == decisions, (store, controller)
        mean_share = sum(m["uncertain_decision_share"] or 0.0 for m in mine) / len(mine)
        assert f"{mean_share:.3f}" == share, (store, controller)
