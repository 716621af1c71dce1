"""The job manager: cancel within seconds, a failing run fails its job (and only its job),
restart recovery, a store that never keeps a run twice."""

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
