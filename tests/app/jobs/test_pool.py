"""The service's pool (app.jobs.pool.ServicePool): a worker that dies loses only what it ran —
the pool is built again and the lost items run again, each at most ``retries`` more times —
and every result is handed over exactly once."""

from __future__ import annotations

import os
import signal
from pathlib import Path

import pytest

from app.jobs.pool import ServicePool, WorkerLost


def die_once(item):
    """Kill this worker the first time ``item`` (a path, a value) is seen; else its square."""
    marker, value = item
    if value == 3 and not Path(marker).exists():
        Path(marker).write_text("died")
        os.kill(os.getpid(), signal.SIGKILL)
    return value * value


def die_always(item):
    _, value = item
    if value == 3:
        os.kill(os.getpid(), signal.SIGKILL)
    return value * value


def test_a_dead_worker_is_replaced_and_every_result_comes_once(tmp_path):
    marker = str(tmp_path / "died")
    with ServicePool(workers=2, retries=2) as pool:
        results = list(pool.map_unordered(die_once, [(marker, v) for v in range(8)]))
    assert sorted(results) == [v * v for v in range(8)]
    assert pool.rebuilds == 1 and Path(marker).exists()


def test_an_item_whose_worker_always_dies_fails_naming_it_after_its_retries():
    pool = ServicePool(workers=1, retries=1)
    with pytest.raises(WorkerLost, match="its worker process died 2 times"):
        list(pool.map_unordered(die_always, [(None, v) for v in range(5)]))
    pool.close(cancel=True)
