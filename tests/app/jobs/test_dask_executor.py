"""The Dask path: a job run on a distributed LocalCluster gives the same numbers as the local
pool, through the same executor interface."""

from __future__ import annotations

import pytest
from fastapi.testclient import TestClient

from app.jobs import DaskExecutor, executor_factory
from app.main import create_app
from tests.app.conftest import make_settings, wait_status

distributed = pytest.importorskip("distributed")

SWEEP = {"scenario": {"grid": [2, 2], "duration_s": 900, "controller": "maxpressure"},
         "vary": {"q": [200, 500]}, "runs": 2}


def _rows(client, job_id):
    text = client.get(f"/api/jobs/{job_id}/results", params={"format": "csv"}).text.strip().splitlines()
    header = text[0].split(",")
    drop = {header.index("wall_s"), header.index("job_id")}
    return sorted(",".join(v for i, v in enumerate(line.split(",")) if i not in drop) for line in text[1:])


@pytest.fixture(scope="module")
def cluster():
    with distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None,
                                  scheduler_port=0, silence_logs=40) as cl:
        yield cl


def test_dask_executor_yields_every_result_and_reraises(cluster):
    ex = DaskExecutor(cluster.scheduler_address)
    try:
        assert sorted(ex.map_unordered(abs, [-3, 1, -2])) == [1, 2, 3]
        with pytest.raises(ZeroDivisionError):
            list(ex.map_unordered(lambda x: 1 / x, [1, 0]))
    finally:
        ex.close()


def test_dask_job_matches_the_local_pool(cluster, tmp_path):
    dask_settings = make_settings(tmp_path / "d", dask_scheduler=cluster.scheduler_address)
    (tmp_path / "d").mkdir()
    with TestClient(create_app(dask_settings, make_executor=executor_factory(dask_settings))) as client:
        job = client.post("/api/jobs", json=SWEEP).json()
        assert wait_status(client, job["id"], timeout=120)["status"] == "done"
        on_dask = _rows(client, job["id"])
    local_settings = make_settings(tmp_path / "l", workers=2)
    (tmp_path / "l").mkdir()
    with TestClient(create_app(local_settings, make_executor=executor_factory(local_settings))) as client:
        job = client.post("/api/jobs", json=SWEEP).json()
        assert wait_status(client, job["id"], timeout=120)["status"] == "done"
        local = _rows(client, job["id"])
    assert len(on_dask) == 4 and on_dask == local


def test_cancel_on_dask_returns_within_seconds(cluster, tmp_path):
    settings = make_settings(tmp_path, dask_scheduler=cluster.scheduler_address, max_grid=16, max_duration_s=21600)
    slow = {"scenario": {"grid": [16, 16], "duration_s": 10800}, "vary": {"q": [300, 540]}}
    with TestClient(create_app(settings, make_executor=executor_factory(settings))) as client:
        job = client.post("/api/jobs", json=slow).json()
        wait_status(client, job["id"], ("running",))
        client.delete(f"/api/jobs/{job['id']}")
        assert wait_status(client, job["id"], timeout=5)["status"] == "cancelled"


def test_cancel_stops_a_run_already_executing_on_a_worker(cluster):
    """Dask cannot interrupt a task; the run must see the executor's stop event between its
    chunks and end, instead of computing to the end of its 3 h."""
    import threading
    import time

    from core.config import Scenario
    from app.lab.executors import execute as _execute
    from app.lab.sweep import plan_runs

    # two days on 16 x 16 at q = 540: about 45 s of computing alone, against a 10 s stop window
    (spec,) = plan_runs(Scenario(grid=(16, 16), duration_s=172800, q=540), None, 1)
    watch = distributed.Client(cluster.scheduler_address, set_as_default=False)

    def executing():
        return sum(watch.run(lambda dask_worker: dask_worker.state.executing_count).values())

    idle_by = time.monotonic() + 120  # runs cancelled by an earlier test may still be compiling
    while executing() > 0:
        assert time.monotonic() < idle_by, "the cluster never became idle before the test"
        time.sleep(0.2)
    # every worker loads the kernels first, so that the run below is stepping (and checking
    # its stop event between chunks) by the time it is cancelled, not compiling
    warmed = [watch.submit(_warm, workers=[w], pure=False) for w in watch.scheduler_info()["workers"]]
    watch.gather(warmed)
    ex = DaskExecutor(cluster.scheduler_address)  # it closes its own client
    outcome = []
    consumer = threading.Thread(target=lambda: outcome.append(_drain(ex, _execute, spec)), daemon=True)
    consumer.start()

    deadline = time.monotonic() + 60
    while executing() == 0:
        assert not outcome, f"the run ended before it was seen executing: {outcome[0]!r}"
        assert time.monotonic() < deadline, "the run never started on a worker"
        time.sleep(0.1)
    ex.close(cancel=True)
    consumer.join(10)
    assert outcome and not isinstance(outcome[0], list), f"the run was not cancelled: {outcome!r}"
    stopped_by = time.monotonic() + 10
    try:
        while executing() > 0:
            assert time.monotonic() < stopped_by, "the cancelled run is still executing on its worker"
            time.sleep(0.1)
    finally:
        watch.close()


def _warm():
    from core.config import Scenario
    from core.simulation import Simulation

    Simulation(Scenario(grid=(1, 1), duration_s=2)).run()


def _drain(ex, fn, spec):
    try:
        return list(ex.map_unordered(fn, [spec]))
    except BaseException as exc:  # cancelled futures raise here; the test watches the worker
        return exc
