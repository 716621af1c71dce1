"""A real uvicorn server killed with SIGKILL mid-sweep and started again: the job finishes,
every run is stored exactly once, none is redone, and the numbers equal an uninterrupted job."""

from __future__ import annotations

import pytest
import sqlite3
import time

import httpx

SWEEP = {"scenario": {"grid": [8, 8], "duration_s": 21600, "controller": "fixed"},
         "vary": {"q": [300, 540]}, "runs": 3}          # 6 runs of about 2 s each


def wait(url, job_id, until, timeout=120.0):
    deadline = time.monotonic() + timeout
    while time.monotonic() < deadline:
        job = httpx.get(f"{url}/api/jobs/{job_id}", timeout=5).json()
        if until(job):
            return job
        time.sleep(0.1)
    raise AssertionError(f"job {job_id} did not get there: {job}")


def stored_runs(db):
    with sqlite3.connect(db) as conn:
        return conn.execute("SELECT job_id, key, id, created_at FROM run ORDER BY id").fetchall()


def measures(url, job_id):
    res = httpx.get(f"{url}/api/jobs/{job_id}/results", params={"format": "csv"}, timeout=10).text
    lines = res.strip().splitlines()
    header = lines[0].split(",")
    drop = {header.index("wall_s"), header.index("job_id")}
    return sorted(",".join(v for i, v in enumerate(line.split(",")) if i not in drop) for line in lines[1:])


@pytest.mark.slow
def test_sigkill_mid_sweep_then_restart_finishes_every_run_once(live_server, tmp_path):
    db = tmp_path / "live.db"
    server = live_server(SOCSIM_WORKERS=2, SOCSIM_MAX_GRID=8)
    job_id = httpx.post(f"{server.url}/api/jobs", json=SWEEP, timeout=10).json()["id"]
    wait(server.url, job_id, lambda j: j["done_runs"] >= 1, timeout=90)
    server.kill()

    before = stored_runs(db)
    assert 1 <= len(before) < 6, "the kill must land mid-job"
    with sqlite3.connect(db) as conn:
        assert conn.execute("SELECT status FROM job WHERE id = ?", (job_id,)).fetchone()[0] == "running"

    server = live_server(SOCSIM_WORKERS=2, SOCSIM_MAX_GRID=8)
    job = wait(server.url, job_id, lambda j: j["status"] != "queued" and j["status"] != "running")
    assert job["status"] == "done" and job["done_runs"] == job["total_runs"] == 6, job

    after = stored_runs(db)
    assert len(after) == 6 and len({key for _, key, _, _ in after}) == 6
    assert after[:len(before)] == before, "the runs finished before the kill are untouched"
    log = server.log.name
    server.stop()
    text = open(log).read()
    assert f"job {job_id}: resuming, {len(before)} of 6 runs stored already, {6 - len(before)} to do" in text
    assert "stored already; the duplicate" not in text

    # an uninterrupted job of the same sweep gives the same numbers, run by run
    server = live_server(SOCSIM_WORKERS=2, SOCSIM_MAX_GRID=8)
    again = httpx.post(f"{server.url}/api/jobs", json=SWEEP, timeout=10).json()["id"]
    wait(server.url, again, lambda j: j["status"] == "done")
    assert measures(server.url, again) == measures(server.url, job_id)


def test_a_database_of_revision_0001_upgrades_and_its_interrupted_job_resumes(tmp_path):
    """A job written by the 0001 schema (the raw request as its scenario, no plan) left running
    with one run stored: the service migrates the database at start, plans the job again from
    its row and finishes exactly its runs, the stored one untouched; the migration also goes
    back down."""
    import json

    import sqlalchemy as sa
    from alembic import command
    from fastapi.testclient import TestClient

    from app.db import alembic_config, make_engine, migrate
    from app.jobs import DatabaseStore
    from app.lab.sweep import plan_runs
    from app.main import create_app
    from core.config import Scenario
    from core.run import run_one
    from tests.app.conftest import make_settings, serial_executor, wait_status

    settings = make_settings(tmp_path)
    engine = make_engine(settings.database_url)
    migrate(engine, "0001")
    raw, vary = {"grid": [1, 1], "duration_s": 300}, {"q": [180, 540]}
    specs = plan_runs(Scenario.from_dict(raw), vary, 2)
    with engine.begin() as conn:
        assert "plan" not in {c["name"] for c in sa.inspect(conn).get_columns("job")}
        conn.execute(sa.text(
            "INSERT INTO job (scenario, vary, runs, status, points, total_runs, done_runs, cancel_requested, "
            "created_at, started_at, updated_at) VALUES (:scenario, :vary, 2, 'running', 2, 4, 0, 0, "
            "'2026-12-13 12:00:00', '2026-12-13 12:00:01', '2026-12-13 12:00:01')"),
            {"scenario": json.dumps(raw), "vary": json.dumps(vary)})
    DatabaseStore(engine, 1).add(run_one(specs[0]))
    before = stored_runs(tmp_path / "socsim.db")

    with TestClient(create_app(settings, make_executor=serial_executor)) as client:
        job = wait_status(client, 1)
        assert job["status"] == "done" and job["done_runs"] == job["total_runs"] == 4, job
        assert job["scenario"] == raw  # the row as 0001 wrote it
    after = stored_runs(tmp_path / "socsim.db")
    assert sorted(key for _, key, _, _ in after) == sorted(s.key for s in specs)
    assert after[0] == before[0]
    with engine.connect() as conn:
        assert conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar() == "0003"
        assert "plan" in {c["name"] for c in sa.inspect(conn).get_columns("job")}

    cfg = alembic_config(engine)
    with engine.begin() as conn:
        cfg.attributes["connection"] = conn
        command.downgrade(cfg, "0001")
    with engine.connect() as conn:
        assert "plan" not in {c["name"] for c in sa.inspect(conn).get_columns("job")}
        assert conn.exec_driver_sql("SELECT count(*) FROM run").scalar() == 4
    migrate(engine)
    engine.dispose()
