"""The plan a job row keeps (app.jobs.plan): the runs rebuilt from it are exactly the runs
planned at submission, with nothing validated again; and the package's lazy exports."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

from app.jobs.plan import job_specs, keys_digest, plan_matches, plan_record
from app.lab.sweep import plan_runs
from core.config import Scenario

REPO = Path(__file__).resolve().parents[3]

SWEEPS = [
    ({"grid": [1, 1], "duration_s": 300}, None, 3),
    ({"grid": [2, 2], "duration_s": 600, "q": 180}, {"q": [180, 540], "slow_fraction": [0, 0.5]}, 2),
    # a varied controller resets controller_params to each controller's defaults
    ({"grid": "2x2", "controller": "soc2m", "controller_params": {"window": "queue"}},
     {"controller": ["fixed", "soc2m", "maxpressure"]}, 2),
    ({"controller": "fixed"}, {"controller_params": [{"cycle_s": 30}, {"cycle_s": 90}], "grid": [[1, 1], [2, 3]]}, 1),
]


@pytest.mark.parametrize("raw, vary, runs", SWEEPS)
def test_the_runs_rebuilt_from_the_stored_plan_are_the_planned_runs(raw, vary, runs, monkeypatch):
    base = Scenario.from_dict(raw)
    specs = plan_runs(base, vary, runs)
    scenario = base.to_dict()
    # what the database hands back: the JSON of the row
    stored = json.loads(json.dumps({"scenario": scenario, "plan": plan_record(scenario, specs)}))
    assert len(stored["plan"]["points"]) == len({s.point for s in specs})

    def no_validation(*_args, **_kwargs):
        raise AssertionError("rebuilding a stored plan validated a scenario again")

    monkeypatch.setattr(Scenario, "from_dict", no_validation)
    monkeypatch.setattr("app.lab.sweep.plan_runs", no_validation)
    rebuilt = job_specs(stored["scenario"], vary, runs, stored["plan"])
    assert [(s.point, s.rep, s.values, s.scenario, s.key) for s in rebuilt] == \
        [(s.point, s.rep, s.values, s.scenario, s.key) for s in specs]
    assert plan_matches(stored["plan"], rebuilt)


def test_a_row_without_a_plan_is_planned_again_from_its_raw_scenario():
    raw, vary, runs = {"grid": [1, 1], "duration_s": 300}, {"q": [180, 540]}, 2
    specs = job_specs(raw, vary, runs, None)
    assert [s.key for s in specs] == [s.key for s in plan_runs(Scenario.from_dict(raw), vary, runs)]
    assert plan_matches(None, specs)


def test_a_plan_made_by_another_version_does_not_match():
    base = Scenario(grid=(1, 1), duration_s=300)
    specs = plan_runs(base, {"q": [180, 540]}, 2)
    record = plan_record(base.to_dict(), specs)
    assert record["digest"] == keys_digest(specs) and record["version"]
    other = dict(record, digest=keys_digest(specs[::-1]))  # the same runs in another order, or other keys
    assert not plan_matches(other, job_specs(base.to_dict(), None, 2, record))


def test_the_package_exports_load_lazily_and_a_worker_imports_no_service_code():
    import app.jobs

    for name in app.jobs.__all__:
        assert getattr(app.jobs, name).__module__.startswith("app.jobs."), name
    assert set(app.jobs.__all__) <= set(dir(app.jobs))
    with pytest.raises(AttributeError):
        app.jobs.nothing_of_that_name  # noqa: B018
    # a spawned worker unpickling app.jobs.worker.niced imports neither the database nor the web stack
    code = ("import sys, app.jobs.worker; heavy = [m for m in ('sqlmodel', 'sqlalchemy', 'fastapi', 'app.models', "
            "'app.jobs.manager') if m in sys.modules]; print(heavy); sys.exit(bool(heavy))")
    out = subprocess.run([sys.executable, "-c", code], cwd=REPO, capture_output=True, text=True)
    assert out.returncode == 0, out.stdout + out.stderr
