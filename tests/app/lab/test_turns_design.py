"""The turns experiment's design and files (app/lab/turns.py; the committed runs reproduce:
tests/app/lab/test_committed_results.py)."""

import csv

from app.lab.turns import POCKET_CELLS, TURNS_Q, TURNS_STAGES, plan_turns, reproduce_turns
from core.controllers import registry


def test_the_design_covers_every_controller_stage_set_and_detection_on_shared_seeds():
    specs = plan_turns(2, grid=(2, 2), duration_s=60)
    points = {}
    for s in specs:
        points.setdefault(s.point, s)
        assert s.scenario["turn_left"] == 0.2 and s.scenario["turn_right"] == 0.1
        assert s.scenario["seed"] == 1 + s.rep
    detecting = [n for n in registry.names() if registry.get(n).uses_detection]
    blind = [n for n in registry.names() if not registry.get(n).uses_detection]
    pocketed = [n for n in registry.names() if registry.get(n).pockets]
    assert pocketed == registry.names()  # every controller runs pockets
    # the pocket variant: every controller under RVD, those that read detection under VSN too
    assert len(points) == len(TURNS_STAGES) * len(TURNS_Q) * 2 * (2 * len(detecting) + len(blind))
    for p in points.values():   # the pocket variant: the same demand and seeds, pockets on every approach
        assert p.scenario["pocket_cells"] == p.values.get("pocket_cells", 0) in (0, POCKET_CELLS)
    combos = {(p.values["stages"], p.values["detection"], p.values["controller"]) for p in points.values()
              if "pocket_cells" not in p.values}
    pocket_combos = {(p.values["stages"], p.values["detection"], p.values["controller"]) for p in points.values()
                     if "pocket_cells" in p.values}
    for stages in TURNS_STAGES:
        for name in blind:   # fixed time and max-pressure read no detection: one run each
            for found in (combos, pocket_combos):
                assert (stages, "rvd", name) in found and (stages, "vsn", name) not in found
        for name in detecting:
            assert {(stages, "rvd", name), (stages, "vsn", name)} <= combos & pocket_combos
    assert len({s.key for s in specs}) == len(specs)


def test_a_small_run_writes_csv_png_and_summary_and_resumes(tmp_path):
    paths = reproduce_turns(1, 60 / 3600, tmp_path, grid=(1, 1), workers=1, progress=False, command="test")
    rows = list(csv.reader(line for line in open(paths["csv"]) if not line.startswith("#")))
    assert rows[0][:5] == ["stages", "detection", "controller", "pocket_cells", "q_veh_h"]
    assert len(rows) - 1 == len({s.point for s in plan_turns(1, grid=(1, 1), duration_s=60)})
    assert open(paths["png"], "rb").read(8) == b"\x89PNG\r\n\x1a\n"
    summary = open(paths["summary"]).read()
    assert "## lead-lefts, VSN" in summary and "| soc2m |" in summary
    assert f"| fixed, {POCKET_CELLS}-cell pockets |" in summary and f"| soc2m, {POCKET_CELLS}-cell pockets |" in summary
    def run_lines():
        return [line for line in (tmp_path / "turns-runs.jsonl").read_text().splitlines() if "_header" not in line]

    before = run_lines()
    reproduce_turns(1, 60 / 3600, tmp_path, grid=(1, 1), workers=1, progress=False, command="test")
    assert run_lines() == before   # resumed: nothing run again


def test_the_paper_readings_plan_the_committed_design_and_physical_the_defaults_rule():
    """``readings = physical`` (the default) leaves the readings to the defaults rule;
    ``paper`` sets every reading to the paper's: the run keys of the design committed before
    issue 28 (tests/app/lab/test_committed_results.py checks both against their stores), under
    other keys and file names."""
    import pytest

    from app.lab.turns import file_prefix
    from core.config import ConfigError

    paper = plan_turns(1, grid=(2, 2), duration_s=60, readings="paper")
    physical = plan_turns(1, grid=(2, 2), duration_s=60)
    assert [s.values for s in paper] == [s.values for s in physical]
    for s in paper:
        params = s.scenario["controller_params"]
        assert s.scenario["keep_clear"] == "cell"
        assert params.get("empty_stage", "hold") == "hold" and params.get("pocket_queues", "apart") == "apart"
        assert params.get("variant", "varaiya") == "varaiya"
    for s in physical:
        params = s.scenario["controller_params"]
        assert s.scenario["keep_clear"] == "room"
        assert params.get("empty_stage", "leave") == "leave" and params.get("pocket_queues", "coupled") == "coupled"
        assert params.get("variant", "capacity") == "capacity"
    assert not {s.key for s in paper} & {s.key for s in physical}
    assert (file_prefix("physical"), file_prefix("paper")) == ("turns", "turns-paper")
    with pytest.raises(ConfigError) as err:
        plan_turns(1, readings="literal")
    assert err.value.field == "readings"


def test_the_must_show_check_plans_both_parts_and_writes_its_verdicts(tmp_path):
    """app/lab/turns_check.py on a 1 × 1 grid for a minute: part A every controller under both
    readings, part B max-pressure's two variants; the CSV has a line per run and the summary
    its verdicts (conservation holds in every run)."""
    from app.lab.turns_check import LAYOUTS, MP_Q, VARIANTS, plan_check, run_check

    specs = plan_check(1, grid=(1, 1), check_hours=60 / 3600, mp_hours=60 / 3600)
    n_a = 2 * len(TURNS_STAGES) * len(LAYOUTS) * len(registry.names())
    assert len(specs) == n_a + len(TURNS_STAGES) * len(LAYOUTS) * len(MP_Q) * len(VARIANTS)
    assert len({s.key for s in specs}) == len(specs)
    paths = run_check(1, tmp_path, tmp_path / "runs.jsonl", grid=(1, 1), workers=1, progress=False,
                      command="test", check_hours=60 / 3600, mp_hours=60 / 3600)
    lines = list(csv.DictReader(open(paths["csv"])))
    assert len(lines) == len(specs) and all(line["conserved"] == "True" for line in lines)
    assert {line["readings"] for line in lines if line["part"] == "A"} == {"paper", "physical"}
    assert {line["variant"] for line in lines if line["part"] == "B"} == set(VARIANTS)
    text = open(paths["md"]).read()
    assert "every run conserves its vehicles (every run of A and B): **yes**" in text
    assert "## B. Max-pressure" in text and "| soc2m |" in text
