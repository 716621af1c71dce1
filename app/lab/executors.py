"""Where runs execute: in this process or in a pool of spawned worker processes.

Two methods (:meth:`Executor.map_unordered`, :meth:`Executor.close`); the web service plugs
in its own pool or a Dask cluster behind the same interface (:mod:`app.jobs`). Workers load
the compiled kernels from the numba cache (``core/__init__.py``).
"""

from __future__ import annotations

import abc
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from typing import Callable, Iterable, Iterator, Optional

from core.params import ConfigError
from core.run import RunCancelled, RunSpec, run_one

__all__ = ["Executor", "SerialExecutor", "ProcessExecutor", "default_workers", "execute"]


def execute(spec: RunSpec, should_stop: Optional[Callable[[], bool]] = None) -> tuple:
    """What executors run: ``("ok", row)`` or ``("error", key, exception, traceback text)``.

    Failures come back as values so that :func:`run_sweep` knows *which* run failed, whatever
    the executor; an exception that would not survive pickling is replaced by a RuntimeError
    carrying its text. :class:`RunCancelled` propagates.
    """
    try:
        return ("ok", run_one(spec, should_stop))
    except RunCancelled:
        raise
    except Exception as exc:  # noqa: BLE001 — reported to the caller as RunFailed
        text = traceback.format_exc()
        try:
            pickle.loads(pickle.dumps(exc))
            portable: BaseException = exc
        except Exception:  # noqa: BLE001
            portable = RuntimeError(f"{type(exc).__name__}: {exc}")
        return ("error", spec.key, portable, text)


class Executor(abc.ABC):
    """Where runs execute. Two methods; the service plugs in its own pool or Dask.

    ``in_process`` is True for executors that call ``fn`` in the calling process (so a
    non-picklable ``should_stop`` may be passed into the runs).
    """

    in_process: bool = False

    @abc.abstractmethod
    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        """Yield ``fn(item)`` for every item as each finishes (any order). An exception raised by
        ``fn`` is re-raised while iterating. After ``close(cancel=True)`` the iteration ends."""

    @abc.abstractmethod
    def close(self, cancel: bool = False) -> None:
        """Release the executor. ``cancel=True``: drop pending items and stop running ones as
        soon as possible. Closing twice is harmless."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(cancel=exc_type is not None)


class SerialExecutor(Executor):
    """Runs every item in the calling process, one after the other."""

    in_process = True

    def __init__(self) -> None:
        self._cancelled = threading.Event()

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        for item in items:
            if self._cancelled.is_set():
                return
            yield fn(item)

    def close(self, cancel: bool = False) -> None:
        if cancel:
            self._cancelled.set()


def default_workers() -> int:
    """Cores this process may use (its CPU affinity where the OS reports one), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


PARENT_POLL_S = 0.5      # how often a worker looks whether its parent is still there
PR_SET_PDEATHSIG = 1     # linux/prctl.h


def end_with_parent(parent_pid: int) -> None:
    """Make this worker process end with its parent, whatever ends the parent (SIGKILL too):

    - on Linux the kernel kills it (``PR_SET_PDEATHSIG``) when the parent's thread that
      started it ends;
    - everywhere, a watcher thread ends it once its parent is no longer ``parent_pid`` (it was
      re-parented: the parent died), also in the middle of a run.
    """
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:   # the parent died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="socsim-parent-watch", daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent_pid:
            os._exit(1)


def _worker_init(parent_pid: int) -> None:
    # Ctrl-C goes to the whole process group; the parent decides what to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    end_with_parent(parent_pid)


class ProcessExecutor(Executor):
    """A pool of ``workers`` spawned processes (default: every core, :func:`default_workers`).

    ``spawn`` (not fork): a fresh interpreter per worker, safe with threads and numba, the same
    on every OS; workers load the compiled kernels from the numba cache. At most
    ``2 × workers`` items are submitted at a time, so a cancel has little to drop.
    ``close(cancel=True)`` — also from another thread while one iterates — terminates the
    workers, which stops running items at once.
    """

    #: what each worker runs first, given the parent's pid (a subclass may run more)
    worker_init = staticmethod(_worker_init)

    def __init__(self, workers: Optional[int] = None):
        if workers is None:
            workers = default_workers()
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError("workers", f"must be an integer >= 1 (got {workers!r})")
        self.workers = workers
        self._pool: Optional[ProcessPoolExecutor] = None
        self._cancelled = threading.Event()
        self._lock = threading.Lock()

    def _get_pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._cancelled.is_set():
                raise RuntimeError(f"{type(self).__name__}: closed")
            if self._pool is None:
                self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                                 mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=type(self).worker_init, initargs=(os.getpid(),))
            return self._pool

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        pool = self._get_pool()
        source = iter(items)
        in_flight: set = set()
        window = 2 * self.workers

        def fill() -> None:
            while len(in_flight) < window and not self._cancelled.is_set():
                try:
                    item = next(source)
                except StopIteration:
                    return
                in_flight.add(pool.submit(fn, item))

        fill()
        while in_flight:
            done, _ = wait(in_flight, timeout=0.2, return_when=FIRST_COMPLETED)
            if self._cancelled.is_set():
                return
            for future in done:
                in_flight.discard(future)
                yield future.result()
                if self._cancelled.is_set():
                    return
            fill()

    def close(self, cancel: bool = False) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
            if cancel:
                self._cancelled.set()
        if pool is None:
            return
        if not cancel:
            pool.shutdown(wait=True)
            return
        terminate = getattr(pool, "terminate_workers", None)  # Python ≥ 3.14
        if terminate is not None:
            terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            return
        # Before 3.14 the pool offers no way to stop a running item: terminate its processes.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        manager = getattr(pool, "_executor_manager_thread", None)
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            if proc.is_alive():
                proc.terminate()
        for proc in processes:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
        # The pool's manager thread notices the dead workers, fails the pending futures and
        # reaps the processes too; wait for it, so that nothing of the pool outlives close().
        if manager is not None and manager is not threading.current_thread():
            manager.join(timeout=10)


