"""The same code on PostgreSQL: migrations, a sweep job end to end, the unique run key, and a
real server on it — a SIGKILL mid-sweep resumed by the next server with every run once and the
numbers of an uninterrupted job, the queue's limit under 40 simultaneous submissions.

Runs when ``SOCSIM_TEST_POSTGRES_URL`` names a scratch database whose user may create schemas
(``postgresql+psycopg://user:pw@127.0.0.1/socsim_test``; extra ``postgres``); ``.ci/run`` sets
one up from Debian's packages. Each test gets a schema of its own (dropped after), so they may
run side by side. Skipped without the URL — except under CI (``CI`` set), where that fails."""

from __future__ import annotations

import os
import time
import uuid
from concurrent.futures import ThreadPoolExecutor
from urllib.parse import quote

import pytest

URL = os.environ.get("SOCSIM_TEST_POSTGRES_URL")
needs_pg = pytest.mark.skipif(not URL, reason="SOCSIM_TEST_POSTGRES_URL not set")


def test_ci_runs_the_postgres_tests_for_real():
    if os.environ.get("CI") and not URL:
        pytest.fail("CI is set but SOCSIM_TEST_POSTGRES_URL is not: .ci/run starts PostgreSQL and sets it")
    if not URL:
        pytest.skip("SOCSIM_TEST_POSTGRES_URL not set")


@pytest.fixture
def pg_url():
    """The scratch database with a fresh schema first on the search path."""
    import sqlalchemy as sa

    schema = f"t_{uuid.uuid4().hex[:12]}"
    url = URL + ("&" if "?" in URL else "?") + "options=" + quote(f"-csearch_path={schema}")
    engine = sa.create_engine(URL)
    with engine.begin() as conn:
        conn.exec_driver_sql(f"CREATE SCHEMA {schema}")
    try:
        yield url
    finally:
        with engine.begin() as conn:
            conn.exec_driver_sql(f"DROP SCHEMA {schema} CASCADE")
        engine.dispose()


@pytest.fixture
def pg_settings(tmp_path, pg_url):
    from tests.app.conftest import make_settings

    return make_settings(tmp_path, database_url=pg_url)


def query(url, sql, **params):
    import sqlalchemy as sa

    engine = sa.create_engine(url)
    try:
        with engine.connect() as conn:
            return conn.execute(sa.text(sql), params).fetchall()
    finally:
        engine.dispose()


@needs_pg
def test_a_sweep_runs_to_done_on_postgres_and_keeps_each_run_once(pg_settings):
    from fastapi.testclient import TestClient

    from app.jobs import DatabaseStore
    from app.main import create_app
    from tests.app.conftest import serial_executor, wait_status

    with TestClient(create_app(pg_settings, make_executor=serial_executor)) as client:
        body = {"scenario": {"grid": [1, 1], "duration_s": 300}, "vary": {"q": [180, 540]}, "runs": 2}
        job = client.post("/api/jobs", json=body).json()
        done = wait_status(client, job["id"])
        assert done["status"] == "done" and done["done_runs"] == 4 and done["finished_at"].endswith("Z")
        res = client.get(f"/api/jobs/{job['id']}/results").json()
        assert [p["n"] for p in res["points"]] == [2, 2]
        store = DatabaseStore(client.app.state.engine, job["id"])
        row = store.rows()[0]
        store.add(row)  # a duplicate is dropped by the unique (job_id, key)
        assert len(store.rows()) == 4
        assert client.get("/api/jobs").json()["count"] == 1
        r = client.post("/api/jobs", json={"scenario": {"q": -1}})
        assert r.status_code == 422 and client.get("/api/jobs").json()["count"] == 1


@needs_pg
def test_a_0001_database_upgrades_to_head_and_back_on_postgres(pg_settings):
    import sqlalchemy as sa
    from alembic import command

    from app.db import alembic_config, make_engine, migrate

    engine = make_engine(pg_settings.database_url)
    try:
        migrate(engine, "0001")
        with engine.begin() as conn:
            conn.execute(sa.text(
                "INSERT INTO job (scenario, vary, runs, status, points, total_runs, done_runs, cancel_requested, "
                "created_at, updated_at) VALUES ('{\"grid\": [1, 1]}', NULL, 1, 'queued', 1, 1, 0, false, now(), "
                "now())"))
        migrate(engine)
        with engine.connect() as conn:
            assert conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar() == "0003"
            assert conn.exec_driver_sql("SELECT plan FROM job").scalar() is None  # planned again when it runs
            assert conn.exec_driver_sql("SELECT lease_owner FROM job").scalar() is None
        cfg = alembic_config(engine)
        with engine.begin() as conn:
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "0001")
        with engine.connect() as conn:
            columns = {c["name"] for c in sa.inspect(conn).get_columns("job")}
            assert "plan" not in columns and "lease_owner" not in columns
            assert conn.exec_driver_sql("SELECT count(*) FROM job").scalar() == 1
        migrate(engine)
    finally:
        engine.dispose()


@needs_pg
@pytest.mark.slow
def test_a_real_server_on_postgres_killed_mid_sweep_resumes_with_every_run_once(pg_url, live_server):
    import httpx

    from tests.app.test_api_restart import SWEEP, measures, wait

    env = dict(SOCSIM_DATABASE_URL=pg_url, SOCSIM_WORKERS=2, SOCSIM_MAX_GRID=8)
    server = live_server(**env)
    job_id = httpx.post(f"{server.url}/api/jobs", json=SWEEP, timeout=10).json()["id"]
    wait(server.url, job_id, lambda j: j["done_runs"] >= 1, timeout=90)
    server.kill()
    runs = "SELECT key, id FROM run WHERE job_id = :job ORDER BY id"
    before = query(pg_url, runs, job=job_id)
    assert 1 <= len(before) < 6, "the kill must land mid-job"
    assert query(pg_url, "SELECT status FROM job WHERE id = :job", job=job_id)[0][0] == "running"

    server = live_server(**env)
    job = wait(server.url, job_id, lambda j: j["status"] not in ("queued", "running"))
    assert job["status"] == "done" and job["done_runs"] == job["total_runs"] == 6, job
    after = query(pg_url, runs, job=job_id)
    assert len(after) == 6 and len({key for key, _ in after}) == 6 and after[:len(before)] == before
    again = httpx.post(f"{server.url}/api/jobs", json=SWEEP, timeout=10).json()["id"]
    wait(server.url, again, lambda j: j["status"] == "done")
    assert measures(server.url, again) == measures(server.url, job_id)
    server.log.flush()
    text = open(server.log.name).read()
    assert f"job {job_id}: resuming, {len(before)} of 6 runs stored already" in text
    assert "the duplicate is dropped" not in text


@needs_pg
def test_40_simultaneous_submissions_fill_a_queue_of_5_exactly_on_postgres(pg_url, live_server):
    import httpx

    server = live_server(SOCSIM_DATABASE_URL=pg_url, SOCSIM_MAX_QUEUED_JOBS=5, SOCSIM_MAX_CONCURRENT_JOBS=1,
                         SOCSIM_WORKERS=1, SOCSIM_MAX_DURATION_S=21600)
    long = {"scenario": {"grid": [16, 16], "duration_s": 21600}, "runs": 4}
    first = httpx.post(f"{server.url}/api/jobs", json=long, timeout=30).json()["id"]
    deadline = time.monotonic() + 60
    while httpx.get(f"{server.url}/api/jobs/{first}", timeout=10).json()["status"] != "running":
        assert time.monotonic() < deadline
        time.sleep(0.1)

    def submit(_):
        return httpx.post(f"{server.url}/api/jobs", json={"scenario": {"grid": [1, 1], "duration_s": 60}},
                          timeout=60).status_code

    with ThreadPoolExecutor(40) as pool:
        codes = list(pool.map(submit, range(40)))
    assert sorted(codes) == [202] * 5 + [429] * 35, codes
    assert query(pg_url, "SELECT count(*) FROM job WHERE status = 'queued'")[0][0] == 5
    for (job_id,) in query(pg_url, "SELECT id FROM job"):
        httpx.delete(f"{server.url}/api/jobs/{job_id}", timeout=10)
