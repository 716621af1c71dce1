"""The service's local pool: workers that die with their server, runs that survive a dead worker.

:class:`ServicePool` is the runner's :class:`~app.lab.executors.ProcessExecutor` (spawned
workers, at most two items per worker submitted, ``close(cancel=True)`` terminates them) with
two differences:

- its workers start with :func:`app.jobs.worker.init_worker`, so they end when the server
  ends, however it ends (a SIGKILL included), instead of idling on with parent 1;
- a worker that dies (killed, out of memory) breaks the whole pool (Python's
  ``BrokenProcessPool``); the pool is built again and the items that were lost with it are
  submitted again, each at most ``retries`` more times. Results already handed over are never
  asked for again, so a run is stored exactly once (the store's unique key guards it too).
  An item lost more often than that raises :class:`WorkerLost`, naming it.
"""

from __future__ import annotations

import logging
from collections import deque
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from concurrent.futures.process import BrokenProcessPool
from typing import Any, Callable, Iterable, Iterator, Optional

from app.jobs.worker import init_worker
from app.lab.executors import ProcessExecutor

log = logging.getLogger("socsim.jobs")


class WorkerLost(RuntimeError):
    """An item whose worker process died more than ``retries + 1`` times."""


def describe(item: Any) -> str:
    """A run as the job's error names it (its key, point, values, rep, seed)."""
    if not all(hasattr(item, name) for name in ("key", "point", "values", "rep", "seed")):
        return type(item).__name__
    return f"run {item.key[:16]} (point {item.point} {item.values}, rep {item.rep}, seed {item.seed})"


class ServicePool(ProcessExecutor):
    worker_init = staticmethod(init_worker)   # background priority, and the end_with_parent rule

    def __init__(self, workers: Optional[int] = None, retries: int = 2,
                 on_retry: Optional[Callable[[int, int], None]] = None):
        super().__init__(workers)
        self.retries = retries
        self.on_retry = on_retry      # (items lost, times the pool was rebuilt) → None
        self.rebuilds = 0

    def _rebuild(self, broken: ProcessPoolExecutor) -> ProcessPoolExecutor:
        with self._lock:
            if self._pool is broken:
                self._pool = None
        broken.shutdown(wait=False, cancel_futures=True)
        self.rebuilds += 1
        return self._get_pool()

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        pool = self._get_pool()
        source = iter(items)
        again: deque = deque()           # (index, item) lost with a broken pool, to submit again
        lost: dict[int, int] = {}        # index → times lost
        in_flight: dict = {}             # future → (index, item, the pool it went to)
        window = 2 * self.workers
        counter = 0

        def fill() -> None:
            nonlocal counter, pool
            broken_at_submit = 0
            while len(in_flight) < window and not self._cancelled.is_set():
                if again:
                    index, item = again.popleft()
                else:
                    try:
                        item = next(source)
                    except StopIteration:
                        return
                    index, counter = counter, counter + 1
                try:
                    future = pool.submit(fn, item)
                except BrokenProcessPool:   # broken since the last look: its futures will say so too
                    again.appendleft((index, item))
                    broken_at_submit += 1
                    if broken_at_submit > 3:
                        raise WorkerLost("worker processes die as soon as they start") from None
                    pool = self._rebuild(pool)
                    continue
                except RuntimeError:        # shut down by close(cancel=True) from another thread
                    if self._cancelled.is_set():
                        return
                    raise
                in_flight[future] = (index, item, pool)

        fill()
        while in_flight:
            done, _ = wait(list(in_flight), timeout=0.2, return_when=FIRST_COMPLETED)
            if self._cancelled.is_set():
                return
            rebuild = False
            lost_now = 0
            for future in done:
                index, item, owner = in_flight.pop(future)
                try:
                    result = future.result()
                except BrokenProcessPool as err:
                    if self._cancelled.is_set():
                        return
                    lost[index] = lost.get(index, 0) + 1
                    if lost[index] > self.retries:
                        raise WorkerLost(f"{describe(item)}: its worker process died {lost[index]} times "
                                         f"(killed, or out of memory?): {err}") from None
                    again.append((index, item))
                    lost_now += 1
                    rebuild |= owner is pool
                    continue
                yield result
                if self._cancelled.is_set():
                    return
            if rebuild:
                pool = self._rebuild(pool)
                log.warning("a worker process died: the pool is built again (%d time(s)); %d lost item(s) "
                            "submitted again", self.rebuilds, lost_now)
                if self.on_retry is not None:
                    self.on_retry(lost_now, self.rebuilds)
            elif lost_now:
                log.warning("%d more item(s) lost with the old pool submitted again", lost_now)
            fill()
