"""Where a job's runs execute: the local pool (niced) or a Dask cluster.

Both are the runner's :class:`~app.lab.executors.Executor` interface. Without
``SOCSIM_DASK_SCHEDULER`` a job's runs go to a :class:`~app.jobs.pool.ServicePool` (spawned
workers, numba's disk cache) whose workers run at background priority and end with the server
(:mod:`app.jobs.worker`), so that the API stays responsive while every core simulates; a run
lost with a dead worker is run again (``SOCSIM_RUN_RETRIES``).
"""

from __future__ import annotations

import functools
import inspect
import logging
import threading
import uuid
from typing import TYPE_CHECKING, Any, Callable, Iterable, Iterator

from app.jobs.pool import ServicePool
from app.jobs.worker import niced
from app.lab.executors import Executor

if TYPE_CHECKING:
    from app.settings import Settings

log = logging.getLogger("socsim.jobs")


class DaskExecutor(Executor):
    """The runner's ``Executor`` interface over a Dask distributed scheduler.

    ``map_unordered`` submits every item with ``Client.map`` and yields results as they finish
    (``as_completed``); a failed task re-raises its exception. ``close(cancel=True)`` cancels
    the tasks not yet finished and stops those already running on a worker: a function that
    takes ``should_stop`` (the runner's runs do) gets one that reads a distributed ``Event``
    of this executor between chunks, and cancelling sets it. (Dask cannot interrupt a
    running task; without the event the run would go on computing to its end.)"""

    def __init__(self, address: str, client=None):
        from distributed import Client

        self.address = address
        self._own_client = client is None
        self.client = client if client is not None else Client(address, set_as_default=False)
        self._futures: list = []
        self._lock = threading.Lock()
        self._stop_event = f"socsim-stop-{uuid.uuid4().hex}"

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        from distributed import as_completed

        items = list(items)
        if not items:
            return
        if "should_stop" in inspect.signature(fn).parameters:
            fn = functools.partial(_until_event, fn, self._stop_event)
        futures = self.client.map(fn, items, pure=False)
        with self._lock:
            self._futures.extend(futures)
        for future in as_completed(futures, loop=self.client.loop):
            yield future.result()

    def close(self, cancel: bool = False) -> None:
        with self._lock:
            futures, self._futures = self._futures, []
        if cancel and futures:
            try:
                from distributed import Event

                Event(self._stop_event, client=self.client).set()  # running tasks stop at their next chunk
                self.client.cancel(futures, force=True)
            except Exception:  # the scheduler may be gone already
                log.debug("dask cancel failed", exc_info=True)
        if self._own_client:
            try:
                self.client.close()
            except Exception:
                log.debug("dask client close failed", exc_info=True)


def _until_event(fn: Callable, event_name: str, item: Any) -> Any:
    """Runs on a Dask worker: ``fn(item)`` stopping when the executor's event is set."""
    from distributed import Event

    event = Event(event_name)
    return fn(item, should_stop=event.is_set)


class NicedExecutor(Executor):
    """Wraps a local executor so that its worker processes run at a lower priority."""

    def __init__(self, inner: Executor):
        self.inner = inner
        self.in_process = inner.in_process

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        return self.inner.map_unordered(functools.partial(niced, fn), items)

    def close(self, cancel: bool = False) -> None:
        self.inner.close(cancel=cancel)


def executor_factory(settings: "Settings") -> Callable[[int], Executor]:
    """``factory(n_runs)`` → the executor for a job with that many runs left to do."""

    def make(n_runs: int) -> Executor:
        if settings.dask_scheduler:
            return DaskExecutor(settings.dask_scheduler)
        return NicedExecutor(ServicePool(workers=max(1, min(settings.workers, n_runs)),
                                         retries=settings.run_retries))

    make.local = not settings.dask_scheduler  # its workers share this machine's numba cache
    return make
