"""The job manager: one dispatcher thread plus one thread per running job.

It never runs simulation code itself (the event loop never does either): it claims queued
jobs up to ``max_concurrent_jobs``, rebuilds each one's runs from the plan stored at
submission (:mod:`app.jobs.plan`), calls :func:`app.lab.sweep.run_sweep` with the job's
:class:`~app.jobs.store.DatabaseStore` and an executor (:mod:`app.jobs.executors`), and turns
the outcome into the job's status. Cancelling sets the job's stop flag (checked by the runner
between results and by the runs between chunks) and closes its executor with
``cancel=True``, which stops the workers at once. Jobs left ``running`` by a server that is
gone (a crash; its lease stale, :mod:`app.jobs.lease`) go back to the queue and resume, at
start-up and while the server runs: runs already stored are skipped. A job this manager runs
holds its lease, renewed as it runs, so a second server on the same database leaves it alone.
A job whose kernels the service's warm-up (:mod:`app.kernels`) is still compiling waits for them
before its workers start (they would compile the same kernels beside it); meanwhile its public
status carries a ``detail`` saying so (:meth:`JobManager.detail`, computed when read, not stored).
"""

from __future__ import annotations

import logging
import threading
import time
import traceback
from typing import Callable, Optional

import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlmodel import Session, select

import core
from app.jobs import lease
from app.jobs.executors import executor_factory
from app.jobs.plan import job_specs, plan_matches
from app.jobs.store import DatabaseStore
from app.jobs.worker import warm
from app.lab.executors import Executor
from app.lab.sweep import run_sweep
from app.models import FINISHED, Job, JobStatus, utcnow
from app.settings import Settings
from core.run import RunCancelled, RunFailed

log = logging.getLogger("socsim.jobs")


class _Active:
    def __init__(self, job_id: int):
        self.job_id = job_id
        self.stop = threading.Event()
        self.lost = False          # another server holds its lease now: leave its row alone
        self.executor: Optional[Executor] = None
        self.thread: Optional[threading.Thread] = None
        self.lock = threading.Lock()


class JobManager:
    """Pulls queued jobs, runs up to ``max_concurrent_jobs`` at once, records the outcome."""

    def __init__(self, engine: Engine, settings: Settings,
                 make_executor: Optional[Callable[[int], Executor]] = None, kernels=None):
        self.engine = engine
        self.kernels = kernels     # app.kernels.KernelWarmup: jobs wait for the kernels it compiles
        self._waiting: dict[int, list] = {}   # job id → the (controller, detection) pairs it waits for
        self.settings = settings
        self.make_executor = make_executor or executor_factory(settings)
        self._active: dict[int, _Active] = {}
        self._lock = threading.Lock()
        self._wake = threading.Event()
        self._shutdown = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._warmed: set[tuple[str, str]] = set()
        self.owner = lease.owner_id()
        self._renewed = 0.0
        self._recovered = 0.0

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
        """Jobs ``running`` under a stale lease (their server is gone) go back to the queue (or
        to ``cancelled`` if asked); those another live server runs stay as they are."""
        self._recovered = time.monotonic()
        return lease.requeue_stale(self.engine, self.owner)

    def wake(self) -> None:
        self._wake.set()

    def running_ids(self) -> list[int]:
        with self._lock:
            return list(self._active)

    def detail(self, job_id: int) -> Optional[str]:
        """What job ``job_id`` waits for now, if it waits for its kernels (None otherwise)."""
        with self._lock:
            pairs = self._waiting.get(job_id)
        waiting = self.kernels.waiting_for(pairs) if pairs and self.kernels is not None else None
        if waiting is None:
            return None
        left = f", about {round(waiting['eta_s'])} s left" if isinstance(waiting.get("eta_s"), (int, float)) else ""
        now = waiting.get("compiling")
        what = waiting["controller"] if now in (None, waiting["controller"]) else f"{now}, then {waiting['controller']}"
        return f"waiting for compilation: the kernels of {what} are compiling{left}"

    def _await_kernels(self, act: _Active, specs) -> None:
        """Wait (the job stays ``running``, its lease renewed) while the warm-up still compiles
        kernels of the job's runs, so that its workers load them instead of compiling them too."""
        if self.kernels is None:
            return
        pairs = sorted({(s.scenario["controller"], s.scenario["detection"]) for s in specs})
        if self.kernels.waiting_for(pairs) is None:
            return
        log.info("job %s: waits for the kernels of %s", act.job_id, ", ".join(sorted({c for c, _ in pairs})))
        with self._lock:
            self._waiting[act.job_id] = pairs
        try:
            self.kernels.wait(pairs, stop=lambda: act.stop.is_set() or self._shutdown.is_set())
        finally:
            with self._lock:
                self._waiting.pop(act.job_id, None)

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
                self._keep_leases()
                self._check_cancels()
                self._claim()
            except Exception:  # the database may be briefly unavailable; never die
                log.exception("job dispatcher")
            self._wake.wait(self.settings.poll_s)
            self._wake.clear()

    def _keep_leases(self) -> None:
        """Every third of ``lease_s``: renew the leases of this manager's jobs (a job whose lease
        another server holds now is stopped here), and take back jobs whose server is gone."""
        now = time.monotonic()
        third = self.settings.lease_s / 3
        if now - self._renewed >= third:
            self._renewed = now
            for job_id in lease.renew(self.engine, self.running_ids(), self.owner, self.settings.lease_s):
                with self._lock:
                    act = self._active.get(job_id)
                if act is not None and not act.stop.is_set():
                    log.warning("job %s: another server holds its lease now; stopped here", job_id)
                    act.lost = True
                    self._interrupt(act)
        if now - self._recovered >= third:
            self.recover()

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
                claimed = lease.claim(session, job_id, self.owner, self.settings.lease_s)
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
            specs = job_specs(job.scenario, job.vary, job.runs, job.plan)
            if not plan_matches(job.plan, specs):  # run keys hash the version: planned by another socsim
                log.warning("job %s: planned under socsim %s, its runs are planned again under %s", job_id,
                            job.plan.get("version"), core.__version__)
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
            if left > 0:
                self._await_kernels(act, specs)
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
                if not act.lost:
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
        """The job's outcome, written only while this manager holds its lease; the lease ends."""
        with Session(self.engine) as session:
            job = session.get(Job, job_id)
            if job is None:
                return
            if status == JobStatus.queued and job.cancel_requested:
                status = JobStatus.cancelled
            now = utcnow()
            session.exec(sa.update(Job).where(Job.id == job_id, Job.lease_owner == self.owner)
                         .values(status=status, error=error, updated_at=now,
                                 finished_at=now if status in FINISHED else None,
                                 lease_owner=None, lease_expires=None))
            session.commit()
