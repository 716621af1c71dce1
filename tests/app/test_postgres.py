"""The same code on PostgreSQL: migrations, a sweep job end to end, the unique run key.

Runs when ``SOCSIM_TEST_POSTGRES_URL`` names an empty scratch database
(``postgresql+psycopg://user:pw@127.0.0.1/socsim_test``; extra ``postgres``); skipped
otherwise (CI has no PostgreSQL server)."""

from __future__ import annotations

import os

import pytest

URL = os.environ.get("SOCSIM_TEST_POSTGRES_URL")
pytestmark = pytest.mark.skipif(not URL, reason="SOCSIM_TEST_POSTGRES_URL not set")


@pytest.fixture
def pg_settings(tmp_path):
    import sqlalchemy as sa

    from tests.app.conftest import make_settings

    engine = sa.create_engine(URL)
    with engine.begin() as conn:  # a scratch database: start from nothing
        conn.exec_driver_sql("DROP TABLE IF EXISTS run, job, alembic_version CASCADE")
    engine.dispose()
    return make_settings(tmp_path, database_url=URL)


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
            assert conn.exec_driver_sql("SELECT version_num FROM alembic_version").scalar() == "0002"
            assert conn.exec_driver_sql("SELECT plan FROM job").scalar() is None  # planned again when it runs
        cfg = alembic_config(engine)
        with engine.begin() as conn:
            cfg.attributes["connection"] = conn
            command.downgrade(cfg, "0001")
        with engine.connect() as conn:
            assert "plan" not in {c["name"] for c in sa.inspect(conn).get_columns("job")}
            assert conn.exec_driver_sql("SELECT count(*) FROM job").scalar() == 1
        migrate(engine)
    finally:
        engine.dispose()
