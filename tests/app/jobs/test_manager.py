"""The job manager: cancel within seconds, a failing run fails its job (and only its job),
restart recovery, a store that never keeps a run twice, the plan stored at submission run as it
was planned (and resumed with exactly its run keys)."""

from __future__ import annotations

import time

from fastapi.testclient import TestClient
from sqlmodel import Session, select

from app.db import make_engine, migrate
from app.jobs import DatabaseStore, JobManager, executor_factory
from app.main import create_app
from app.models import Job, JobStatus, Run
from tests.app.conftest import make_settings, serial_executor, wait_status

TINY = {"grid": [1, 1], "duration_s": 300}


def test_cancel_stops_a_running_job_within_seconds(tmp_path):
    settings = make_settings(tmp_path, workers=2, max_grid=16, max_duration_s=21600)
    slow = {"scenario": {"grid": [16, 16], "duration_s": 21600}, "vary": {"q": [300, 540]}}  # ~5 s a run
    with TestClient(create_app(settings, make_executor=executor_factory(settings))) as client:
        job = client.post("/api/jobs", json=slow).json()
        wait_status(client, job["id"], ("running",))
        time.sleep(1.5)  # workers started and simulating
        t0 = time.monotonic()
        r = client.delete(f"/api/jobs/{job['id']}")
        assert r.status_code == 202 and r.json()["cancel_requested"]
        done = wait_status(client, job["id"], timeout=10)
        latency = time.monotonic() - t0
        assert done["status"] == "cancelled" and done["done_runs"] == 0 and done["finished_at"]
        assert latency < 3.0, f"cancel took {latency:.1f} s"
        # the service goes on: the next job runs
        nxt = client.post("/api/jobs", json={"scenario": TINY}).json()
        assert wait_status(client, nxt["id"])["status"] == "done"


def test_a_failing_run_fails_its_job_with_the_error_and_the_service_stays_up(tmp_path, monkeypatch):
    from core.simulation import Simulation

    step = Simulation.step

    def crash_on_seed_2(self, n=1):  # a run that raises inside the simulation, as a bug would
        if self.scenario.seed == 2:
            raise ZeroDivisionError("simulated crash")
        return step(self, n)

    monkeypatch.setattr(Simulation, "step", crash_on_seed_2)
    with TestClient(create_app(make_settings(tmp_path, max_concurrent_jobs=1), make_executor=serial_executor)) as client:
        bad = client.post("/api/jobs", json={"scenario": TINY, "runs": 3}).json()
        failed = wait_status(client, bad["id"])
        assert failed["status"] == "failed" and failed["finished_at"], failed
        assert "rep 1, seed 2" in failed["error"] and "ZeroDivisionError: simulated crash" in failed["error"]
        assert failed["done_runs"] == 1
        assert client.get("/api/health").status_code == 200
        good = client.post("/api/jobs", json={"scenario": TINY}).json()  # seed 1 only
        assert wait_status(client, good["id"])["status"] == "done"
def test_recovery_requeues_running_jobs_and_cancels_flagged_ones(tmp_path):
    settings = make_settings(tmp_path)
    engine = make_engine(settings.database_url)
    migrate(engine)
    with Session(engine) as session:
        for status, flag in ((JobStatus.running, False), (JobStatus.running, True), (JobStatus.done, False)):
            session.add(Job(scenario=TINY, status=status, cancel_requested=flag, points=1, total_runs=1))
        session.commit()
    assert JobManager(engine, settings).recover() == 1
    with Session(engine) as session:
        assert [j.status for j in session.exec(select(Job).order_by(Job.id))] == ["queued", "cancelled", "done"]


def test_store_commits_each_run_once_and_counts_it(tmp_path):
    settings = make_settings(tmp_path)
    engine = make_engine(settings.database_url)
    migrate(engine)
    with Session(engine) as session:
        job = Job(scenario=TINY, points=1, total_runs=2)
        session.add(job)
        session.commit()
        job_id = job.id
    store = DatabaseStore(engine, job_id)
    row = {"key": "k1", "point": 0, "rep": 0, "measures": {"avg_delay_s": float("nan"), "x": 1.0}}
    store.add(row)
    store.add(row)  # a duplicate is dropped, not stored twice
    assert store.done_keys() == {"k1"}
    assert store.rows()[0]["measures"] == {"avg_delay_s": None, "x": 1.0}  # NaN is not JSON
    with Session(make_engine(settings.database_url)) as other:  # durable: another connection sees it
        assert other.get(Job, job_id).done_runs == 1
        assert len(other.exec(select(Run)).all()) == 1


def test_alembic_migrates_an_empty_database_to_head_idempotently(tmp_path):
    import sqlalchemy as sa

    engine = make_engine(f"sqlite:///{tmp_path / 'm.db'}")
    migrate(engine)
    migrate(engine)
    insp = sa.inspect(engine)
    assert {"job", "run", "alembic_version"} <= set(insp.get_table_names())
    assert any(set(u["column_names"]) == {"job_id", "key"} for u in insp.get_unique_constraints("run"))
    with engine.connect() as conn:
        assert conn.exec_driver_sql("PRAGMA journal_mode").scalar() == "wal"


def test_jobs_beyond_max_concurrent_jobs_wait_in_order(tmp_path):
    import threading

    from app.lab.executors import SerialExecutor

    release = threading.Event()

    class Gated(SerialExecutor):
        def map_unordered(self, fn, items):
            release.wait(30)
            yield from super().map_unordered(fn, items)

    settings = make_settings(tmp_path, max_concurrent_jobs=2)
    with TestClient(create_app(settings, make_executor=lambda n: Gated())) as client:
        ids = [client.post("/api/jobs", json={"scenario": TINY}).json()["id"] for _ in range(3)]
        wait_status(client, ids[1], ("running",))
        time.sleep(0.3)
        assert [client.get(f"/api/jobs/{i}").json()["status"] for i in ids] == ["running", "running", "queued"]
        release.set()
        assert [wait_status(client, i)["status"] for i in ids] == ["done"] * 3


def test_a_job_whose_stored_runs_are_not_in_its_plan_fails_instead_of_running_twice(tmp_path):
    settings = make_settings(tmp_path)
    engine = make_engine(settings.database_url)
    migrate(engine)
    with Session(engine) as session:
        job = Job(scenario=TINY, points=1, total_runs=1, status=JobStatus.running)
        session.add(job)
        session.commit()
        DatabaseStore(engine, job.id).add({"key": "written-by-another-version", "point": 0, "rep": 0,
                                           "measures": {}})
        job_id = job.id
    with TestClient(create_app(settings, make_executor=serial_executor)) as client:
        failed = wait_status(client, job_id)
        assert failed["status"] == "failed" and "another version" in failed["error"]
        assert failed["done_runs"] == 1


def test_a_job_row_keeps_the_normalised_scenario_and_the_plan_made_at_submission(tmp_path):
    from app.jobs.plan import keys_digest
    from app.lab.sweep import plan_runs
    from core.config import Scenario

    raw, vary = {"grid": "1x1", "duration_s": 300, "q": 180}, {"controller": ["fixed", "maxpressure"]}
    with TestClient(create_app(make_settings(tmp_path), run_jobs=False)) as client:
        public = client.post("/api/jobs", json={"scenario": raw, "vary": vary, "runs": 2}).json()
        with Session(client.app.state.engine) as session:
            job = session.get(Job, public["id"])
    normalised = Scenario.from_dict(raw).to_dict()
    assert job.scenario == public["scenario"] == normalised  # every field, grid a list, q a float
    assert public["scenario"]["q"] == 180.0 and public["scenario"]["link_cells"] == 40
    assert job.vary == public["vary"] == vary and job.runs == 2
    specs = plan_runs(Scenario.from_dict(raw), vary, 2)
    assert job.plan["digest"] == keys_digest(specs) and [p["values"] for p in job.plan["points"]] == [
        {"controller": "fixed"}, {"controller": "maxpressure"}]
    assert "plan" not in public  # internal: the public job is what it was


def test_the_manager_runs_the_plan_stored_at_submission_without_planning_again(tmp_path, monkeypatch):
    from app.lab.sweep import plan_runs
    from core.config import Scenario

    body = {"scenario": TINY, "vary": {"q": [180, 540]}, "runs": 2}
    planned = {s.key for s in plan_runs(Scenario.from_dict(TINY), body["vary"], 2)}

    def no_planning(*_args, **_kwargs):
        raise AssertionError("the manager planned a submitted job again")

    # the planner as anyone but the submission (app.services.jobs, bound at import) would reach it
    monkeypatch.setattr("app.lab.sweep.plan_runs", no_planning)
    with TestClient(create_app(make_settings(tmp_path), make_executor=serial_executor)) as client:
        job = client.post("/api/jobs", json=body).json()
        done = wait_status(client, job["id"])
        assert done["status"] == "done" and done["done_runs"] == 4, done
        with Session(client.app.state.engine) as session:
            assert set(session.exec(select(Run.key).where(Run.job_id == job["id"])).all()) == planned


def test_a_resumed_job_runs_exactly_the_run_keys_planned_at_submission(tmp_path, caplog):
    """Interrupted by a shut-down after its first run, the job resumes at the next start with the
    plan stored at submission: every planned key once, none else, the first run untouched."""
    import logging

    from app.lab.executors import SerialExecutor
    from app.lab.sweep import plan_runs
    from core.config import Scenario

    class FirstRunOnly(SerialExecutor):  # one run, then nothing until the shut-down cancels it
        def map_unordered(self, fn, items):
            items = iter(items)
            yield fn(next(items))
            self._cancelled.wait(30)

    settings = make_settings(tmp_path)
    body = {"scenario": TINY, "vary": {"q": [180, 540]}, "runs": 2}
    planned = [s.key for s in plan_runs(Scenario.from_dict(TINY), body["vary"], 2)]
    with TestClient(create_app(settings, make_executor=lambda n: FirstRunOnly())) as client:
        job_id = client.post("/api/jobs", json=body).json()["id"]
        first = wait_status(client, job_id, ("running",))
        deadline = time.monotonic() + 30
        while first["done_runs"] < 1:
            assert time.monotonic() < deadline, first
            time.sleep(0.05)
            first = client.get(f"/api/jobs/{job_id}").json()
    engine = make_engine(settings.database_url)
    with Session(engine) as session:
        assert session.get(Job, job_id).status == JobStatus.queued  # interrupted by the shut-down, not cancelled
        before = session.exec(select(Run.id, Run.key, Run.created_at).where(Run.job_id == job_id)).all()
    assert len(before) == 1 and before[0][1] in planned

    with caplog.at_level(logging.INFO, logger="socsim.jobs"):
        with TestClient(create_app(settings, make_executor=serial_executor)) as client:
            done = wait_status(client, job_id)
    assert done["status"] == "done" and done["done_runs"] == done["total_runs"] == 4, done
    assert f"job {job_id}: resuming, 1 of 4 runs stored already, 3 to do" in caplog.text
    assert "planned again" not in caplog.text and "duplicate" not in caplog.text
    with Session(engine) as session:
        after = session.exec(select(Run.id, Run.key, Run.created_at).where(Run.job_id == job_id)
                             .order_by(Run.id)).all()
    assert sorted(key for _, key, _ in after) == sorted(planned)
    assert after[0] == before[0]


def test_a_job_planned_by_another_version_with_no_run_yet_runs_under_this_one(tmp_path, caplog):
    """Run keys hash the version: a queued job planned under another socsim (another digest) has
    nothing to resume, so it runs this version's plan, and says so."""
    import logging

    from app.jobs.plan import job_specs, plan_record
    from core.config import Scenario

    settings = make_settings(tmp_path)
    engine = make_engine(settings.database_url)
    migrate(engine)
    scenario = Scenario.from_dict(TINY).to_dict()
    specs = job_specs(scenario, None, 2, None)
    old = dict(plan_record(scenario, specs), version="0.0.1", digest="0" * 64)
    with Session(engine) as session:
        job = Job(scenario=scenario, runs=2, points=1, total_runs=2, plan=old)
        session.add(job)
        session.commit()
        job_id = job.id
    with caplog.at_level(logging.INFO, logger="socsim.jobs"):
        with TestClient(create_app(settings, make_executor=serial_executor)) as client:
            done = wait_status(client, job_id)
    assert done["status"] == "done" and done["done_runs"] == 2, done
    assert f"job {job_id}: planned under socsim 0.0.1, its runs are planned again under" in caplog.text
    assert {row["key"] for row in DatabaseStore(engine, job_id).rows()} == {s.key for s in specs}
