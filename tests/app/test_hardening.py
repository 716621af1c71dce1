"""The service under failures, against live uvicorn servers (issue 15, deliverables 3 and 4):
a cap on event streams, runs that survive a dead worker, a failed job resumed by a request,
one server per job on a shared database (and a take-over once its server is gone). The rows of
the issue's table are in ``test_hostile_input.py``."""

from __future__ import annotations

import os
import signal
import time

import httpx
import pytest

from tests.app.conftest import finished, log_text, pool_workers, stored_keys, wait_job

TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
SWEEP = {"scenario": {"grid": [8, 8], "duration_s": 21600, "controller": "fixed"},
         "vary": {"q": [300, 540]}, "runs": 3}                 # 6 runs of about 2 s each
LONG = {"scenario": {"grid": [16, 16], "duration_s": 21600}, "runs": 4}   # ~5 s a run


# -- deliverable 3: a cap on event streams -----------------------------------------------
def test_event_streams_are_capped_and_a_closed_one_frees_its_place(live_server):
    server = live_server(SOCSIM_MAX_EVENT_STREAMS=3, SOCSIM_WORKERS=1, SOCSIM_MAX_DURATION_S=21600)
    job = httpx.post(server.url + "/api/jobs", json=LONG, timeout=30).json()["id"]
    with httpx.Client(timeout=30) as client:
        streams = [client.stream("GET", f"{server.url}/api/jobs/{job}/events") for _ in range(3)]
        opened = [s.__enter__() for s in streams]
        assert [r.status_code for r in opened] == [200] * 3
        refused = httpx.get(f"{server.url}/api/jobs/{job}/events", timeout=10)
        assert refused.status_code == 429
        assert "SOCSIM_MAX_EVENT_STREAMS" in refused.json()["detail"][0]["msg"]
        streams[0].__exit__(None, None, None)
        deadline = time.monotonic() + 10
        while True:   # the server notices the closed stream at its next poll
            with httpx.stream("GET", f"{server.url}/api/jobs/{job}/events", timeout=10) as again:
                if again.status_code == 200:
                    break
            assert time.monotonic() < deadline, "the closed stream's place was not freed"
            time.sleep(0.2)
        for s in streams[1:]:
            s.__exit__(None, None, None)
    httpx.delete(f"{server.url}/api/jobs/{job}", timeout=10)


# -- deliverable 4: workers that die with their server; a job that survives a dead worker ---
@pytest.mark.slow
def test_after_sigkill_of_one_worker_the_job_ends_done_with_every_run_once(live_server, tmp_path):
    server = live_server(SOCSIM_WORKERS=2, SOCSIM_MAX_GRID=8)
    job = httpx.post(server.url + "/api/jobs", json=SWEEP, timeout=30).json()["id"]
    wait_job(server.url, job, lambda j: j["done_runs"] >= 1, timeout=90)
    victim = pool_workers(server.proc.pid)[0]
    os.kill(victim, signal.SIGKILL)
    done = wait_job(server.url, job, finished)
    assert done["status"] == "done" and done["done_runs"] == done["total_runs"] == 6, done
    keys = stored_keys(tmp_path / "live.db", job)
    assert len(keys) == 6 and len(set(keys)) == 6
    text = log_text(server)
    assert "a worker process died: the pool is built again" in text and "the duplicate is dropped" not in text


@pytest.mark.slow
def test_a_job_failed_by_a_dead_worker_is_resumed_by_a_request(live_server, tmp_path):
    server = live_server(SOCSIM_WORKERS=2, SOCSIM_MAX_GRID=8, SOCSIM_RUN_RETRIES=0, SOCSIM_API_TOKEN=TOKEN)
    job = httpx.post(server.url + "/api/jobs", json=SWEEP, headers=AUTH, timeout=30).json()["id"]
    wait_job(server.url, job, lambda j: j["done_runs"] >= 1, timeout=90)
    os.kill(pool_workers(server.proc.pid)[0], signal.SIGKILL)
    failed = wait_job(server.url, job, finished)
    assert failed["status"] == "failed" and "WorkerLost" in failed["error"] and "its worker process died" \
        in failed["error"], failed
    before = stored_keys(tmp_path / "live.db", job)
    assert httpx.post(f"{server.url}/api/jobs/{job}/resume", timeout=10).status_code == 401
    r = httpx.post(f"{server.url}/api/jobs/{job}/resume", headers=AUTH, timeout=10)
    assert r.status_code == 202 and r.json()["status"] in ("queued", "running") and r.json()["error"] is None
    done = wait_job(server.url, job, finished)
    assert done["status"] == "done" and done["done_runs"] == 6, done
    keys = stored_keys(tmp_path / "live.db", job)
    assert len(keys) == len(set(keys)) == 6 and set(before) <= set(keys)
    again = httpx.post(f"{server.url}/api/jobs/{job}/resume", headers=AUTH, timeout=10)
    assert again.status_code == 409 and "only a failed or cancelled job" in again.json()["detail"]


@pytest.mark.slow
def test_a_second_server_on_the_database_leaves_a_running_job_alone_and_takes_it_over_once_its_server_is_gone(
        tmp_path):
    from tests.app.conftest import LiveServer

    env = dict(SOCSIM_WORKERS=1, SOCSIM_MAX_GRID=8, SOCSIM_LEASE_S=3)
    first = LiveServer(tmp_path, **env).start()
    second = None
    try:
        job = httpx.post(first.url + "/api/jobs", json={**SWEEP, "runs": 6}, timeout=30).json()["id"]
        wait_job(first.url, job, lambda j: j["done_runs"] >= 1, timeout=90)
        second = LiveServer(tmp_path, **env).start()         # the same database file
        time.sleep(4)                                         # longer than a lease: it was renewed
        assert f"job {job}:" not in log_text(second), "the second server ran the first one's job"
        first.kill()                                          # the first server and its pool
        assert len(stored_keys(tmp_path / "live.db", job)) < 12, "the kill must land mid-job"
        done = wait_job(second.url, job, finished, timeout=180)
        assert done["status"] == "done" and done["done_runs"] == 12, done
        keys = stored_keys(tmp_path / "live.db", job)
        assert len(keys) == len(set(keys)) == 12
        text = log_text(second)
        assert f"job {job}: resuming" in text and "the duplicate is dropped" not in text
    finally:
        first.stop()
        if second is not None:
            second.stop()


