"""Job execution: the database result store, the Dask executor and the job manager.

The sweep itself is :func:`app.lab.sweep.run_sweep`; this module only wires it to the
service:

* :class:`DatabaseStore` is the runner's ``ResultStore`` over the ``run`` table: one row per
  finished run, unique on ``(job_id, key)``, committed (with the job's ``done_runs``) the
  moment the runner hands it over. ``done_keys`` is what makes a restarted job skip every run
  it already has.
* :class:`DaskExecutor` is the runner's ``Executor`` interface over a Dask distributed cluster
  (``SOCSIM_DASK_SCHEDULER``); otherwise a job's runs go to the runner's
  :class:`~app.lab.executors.ProcessExecutor` (spawned workers, numba's disk cache), its
  workers niced so that the API stays responsive while every core simulates.
* :class:`JobManager` is one dispatcher thread plus one thread per running job. It never runs
  simulation code itself (the event loop never does either): it claims queued jobs up to
  ``max_concurrent_jobs``, calls ``run_sweep`` with the store and an executor, and turns the
  outcome into the job's status. Cancelling sets the job's stop flag (checked by the runner
  between results and by the runs between chunks) and closes its executor with
  ``cancel=True``, which stops the workers at once. At start-up, jobs left ``running`` by a
  crash go back to the queue.
"""

from __future__ import annotations

import functools
import inspect
import logging
import threading
import traceback
import uuid
from typing import Any, Callable, Iterable, Iterator, Optional

import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, select

import core
from app.models import FINISHED, Job, JobStatus, Run, utcnow
from app.settings import Settings
from app.worker import niced, warm
from core.config import Scenario
from app.lab.executors import Executor, ProcessExecutor
from app.lab.sweep import plan_runs, run_sweep
from core.run import RunCancelled, RunFailed, json_plain

log = logging.getLogger("socsim.jobs")

# -- result store ----------------------------------------------------------------------------
class DatabaseStore:
    """The runner's ``ResultStore`` for one job: rows of the ``run`` table."""

    def __init__(self, engine: Engine, job_id: int):
        self.engine = engine
        self.job_id = job_id

    def done_keys(self) -> set[str]:
        with Session(self.engine) as session:
            return set(session.exec(select(Run.key).where(Run.job_id == self.job_id)).all())

    def add(self, row: dict) -> None:
        """Insert the run and update the job's count in one transaction; durable on return.

        A row whose key is already stored is ignored (the runner never hands one over twice,
        but a run is never stored twice even if it did)."""
        row = json_plain(dict(row))
        with Session(self.engine) as session:
            session.add(Run(job_id=self.job_id, key=str(row["key"]), point=int(row["point"]),
                            rep=int(row["rep"]), row=row))
            try:
                session.flush()
            except IntegrityError:
                session.rollback()
                log.warning("job %s: run %s was stored already; the duplicate is dropped", self.job_id, row["key"])
                return
            count = sa.select(sa.func.count()).select_from(Run).where(Run.job_id == self.job_id).scalar_subquery()
            session.exec(sa.update(Job).where(Job.id == self.job_id)
                         .values(done_runs=count, updated_at=utcnow()))
            session.commit()

    def rows(self) -> list[dict]:
        with Session(self.engine) as session:
            runs = session.exec(select(Run).where(Run.job_id == self.job_id)
                                .order_by(Run.point, Run.rep, Run.key)).all()
            return [r.row for r in runs]


# -- executors -------------------------------------------------------------------------------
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


def executor_factory(settings: Settings) -> Callable[[int], Executor]:
    """``factory(n_runs)`` → the executor for a job with that many runs left to do."""

    def make(n_runs: int) -> Executor:
        if settings.dask_scheduler:
            return DaskExecutor(settings.dask_scheduler)
        return NicedExecutor(ProcessExecutor(workers=max(1, min(settings.workers, n_runs))))

    make.local = not settings.dask_scheduler  # its workers share this machine's numba cache
    return make


# -- job manager -----------------------------------------------------------------------------
def plan_job(job: Job):
    """The job's runs, planned again from its stored scenario, vary and runs (deterministic)."""
    return plan_runs(Scenario.from_dict(job.scenario), job.vary, job.runs)


class _Active:
    def __init__(self, job_id: int):
        self.job_id = job_id
        self.stop = threading.Event()
        self.executor: Optional[Executor] = None
        self.thread: Optional[threading.Thread] = None
        self.lock = threading.Lock()


class JobManager:
    """Pulls queued jobs, runs up to ``max_concurrent_jobs`` at once, records the outcome."""

    def __init__(self, engine: Engine, settings: Settings,
                 make_executor: Optional[Callable[[int], Executor]] = None):
        self.engine = engine
        self.settings = settings
        self.make_executor = make_executor or executor_factory(settings)
        self._active: dict[int, _Active] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._shutdown = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._warmed: set[tuple[str, str]] = set()

    # -- lifecycle -------------------------------------------------------------------------
    def start(self) -> None:
        self.recover()
        self._thread = threading.Thread(target=self._loop, name="socsim-jobs", daemon=True)
        self._thread.start()

    def stop(self, timeout: float = 10.0) -> None:
        """Stop the dispatcher; running jobs are interrupted and go back to the queue."""
        self._shutdown.set()
        self._wake.set()
        with self._lock:
            active = list(self._active.values())
        for act in active:
            self._interrupt(act, wait=True)
        for act in active:
            if act.thread is not None and act.thread.ident is not None:
                act.thread.join(timeout)
        if self._thread is not None:
            self._thread.join(timeout)

    def recover(self) -> int:
        """Jobs a crash left ``running`` go back to the queue (or to ``cancelled`` if asked)."""
        with Session(self.engine) as session:
            now = utcnow()
            session.exec(sa.update(Job).where(Job.status == JobStatus.running, Job.cancel_requested == sa.true())
                         .values(status=JobStatus.cancelled, finished_at=now, updated_at=now))
            result = session.exec(sa.update(Job).where(Job.status == JobStatus.running)
                                  .values(status=JobStatus.queued, updated_at=now))
            session.commit()
            return result.rowcount or 0

    def wake(self) -> None:
        self._wake.set()

    def running_ids(self) -> list[int]:
        with self._lock:
            return list(self._active)

    # -- cancel ----------------------------------------------------------------------------
    def cancel(self, job_id: int) -> None:
        """Stop a running job of this process now (the caller has set its flag in the DB)."""
        with self._lock:
            act = self._active.get(job_id)
        if act is not None:
            self._interrupt(act)
        self._wake.set()

    def _interrupt(self, act: _Active, wait: bool = False) -> None:
        """Set the job's stop flag and close its executor with ``cancel=True`` (which stops
        its workers); in the background unless ``wait``, so a DELETE answers at once."""
        act.stop.set()
        with act.lock:
            executor = act.executor
        if executor is None:
            return

        def close() -> None:
            try:
                executor.close(cancel=True)
            except Exception:
                log.debug("closing the executor of job %s failed", act.job_id, exc_info=True)

        if wait:
            close()
        else:
            threading.Thread(target=close, name=f"socsim-cancel-{act.job_id}", daemon=True).start()

    # -- dispatcher ------------------------------------------------------------------------
    def _loop(self) -> None:
        while not self._shutdown.is_set():
            try:
                self._check_cancels()
                self._claim()
            except Exception:  # the database may be briefly unavailable; never die
                log.exception("job dispatcher")
            self._wake.wait(self.settings.poll_s)
            self._wake.clear()

    def _check_cancels(self) -> None:
        """Cancel flags set through the database (another process, or a missed call)."""
        ids = self.running_ids()
        if not ids:
            return
        with Session(self.engine) as session:
            flagged = session.exec(select(Job.id).where(Job.id.in_(ids), Job.cancel_requested == sa.true())).all()
        for job_id in flagged:
            self.cancel(job_id)

    def _claim(self) -> None:
        while not self._shutdown.is_set():
            with self._lock:
                if len(self._active) >= self.settings.max_concurrent_jobs:
                    return
            with Session(self.engine) as session:
                job_id = session.exec(select(Job.id).where(Job.status == JobStatus.queued)
                                      .order_by(Job.id).limit(1)).first()
                if job_id is None:
                    return
                now = utcnow()
                claimed = session.exec(
                    sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.queued)
                    .values(status=JobStatus.running, started_at=sa.func.coalesce(Job.started_at, now),
                            updated_at=now)).rowcount
                session.commit()
            if not claimed:
                continue
            act = _Active(job_id)
            act.thread = threading.Thread(target=self._execute, args=(act,), name=f"socsim-job-{job_id}",
                                          daemon=True)
            with self._lock:
                self._active[job_id] = act
            act.thread.start()

    # -- one job ---------------------------------------------------------------------------
    def _execute(self, act: _Active) -> None:
        job_id = act.job_id
        status, error = JobStatus.failed, None
        try:
            with Session(self.engine) as session:
                job = session.get(Job, job_id)
            store = DatabaseStore(self.engine, job_id)
            specs = plan_job(job)
            keys = {s.key for s in specs}
            stored = store.done_keys()
            if stored - keys:  # run keys hash the scenario *and* the version: another socsim wrote them
                raise RuntimeError(f"{len(stored - keys)} stored runs of this job do not belong to its plan "
                                   f"under socsim {core.__version__} (the job was started by another version); "
                                   "resubmit it instead of resuming it")
            left = len(specs) - len(stored & keys)
            if left < len(specs):
                log.info("job %s: resuming, %d of %d runs stored already, %d to do", job_id,
                         len(specs) - left, len(specs), left)
            else:
                log.info("job %s: starting %d runs", job_id, len(specs))
            if left > 0 and not act.stop.is_set():
                executor = self.make_executor(left)
                with act.lock:
                    act.executor = executor
                try:
                    self._warm_kernels(executor, specs)
                    run_sweep(specs, store, executor=executor, progress=False, should_stop=act.stop.is_set)
                finally:
                    with act.lock:
                        act.executor = None
                    executor.close(cancel=act.stop.is_set())
            if act.stop.is_set() and len(store.done_keys()) < len(specs):
                status = JobStatus.cancelled
            else:
                status = JobStatus.done
        except RunFailed as err:
            if act.stop.is_set():
                status = JobStatus.cancelled
            else:
                error = str(err)  # names the run: key, point and values, rep, seed, and the cause
                log.error("job %s: %s", job_id, error)
        except RunCancelled:
            status = JobStatus.cancelled
        except Exception as err:  # the executor died, the database went away, …
            if act.stop.is_set():
                status = JobStatus.cancelled
            else:
                error = f"{type(err).__name__}: {err}"
                log.error("job %s failed:\n%s", job_id, traceback.format_exc())
        finally:
            if self._shutdown.is_set() and status == JobStatus.cancelled:
                status = JobStatus.queued  # interrupted by shut-down, not by a user: resume later
            try:
                self._finish(job_id, status, error)
            finally:
                with self._lock:
                    self._active.pop(job_id, None)
                self._wake.set()

    def _warm_kernels(self, executor: Executor, specs) -> None:
        """Kernels not yet used by this server are loaded (or compiled, once) by one worker of
        the job's own pool before the sweep starts, so that its workers never compile the same
        kernel side by side, and the API process itself never compiles anything."""
        if not getattr(self.make_executor, "local", False) or executor.in_process:
            return
        pairs = {(s.scenario["controller"], s.scenario["detection"]) for s in specs} - self._warmed
        if pairs:
            for _ in executor.map_unordered(warm, [sorted(pairs)]):
                pass
            self._warmed |= pairs

    def _finish(self, job_id: int, status: JobStatus, error: Optional[str]) -> None:
        with Session(self.engine) as session:
            job = session.get(Job, job_id)
            if job is None:
                return
            if status == JobStatus.queued and job.cancel_requested:
                status = JobStatus.cancelled
            now = utcnow()
            job.status = status
            job.error = error
            job.updated_at = now
            job.finished_at = now if status in FINISHED else None
            session.add(job)
            session.commit()
