"""Jobs: submission with its limits (validated and planned once), reading, listing, cancel."""

from __future__ import annotations

import math
from typing import Optional

import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from app.db import lock_queue
from app.errors import Conflict, FieldError, NotFound, from_config_error, parse_scenario
from app.jobs import JobManager
from app.jobs.plan import plan_record
from app.lab.sweep import plan_runs
from app.safety import excerpt, screen_grid
from app.models import FINISHED, Job, JobCreate, JobPublic, JobsPublic, JobStatus, utcnow
from app.settings import Settings
from core.config import ConfigError
from core.run import json_plain


def public(job: Job, manager: Optional[JobManager] = None) -> JobPublic:
    """The job's public view; ``detail`` from the manager that runs it (what it waits for)."""
    return JobPublic.of(job, manager.detail(job.id) if manager is not None and job.id is not None else None)


# -- submission ------------------------------------------------------------------------------
def _limit_loc(field: str, vary: Optional[dict]) -> list:
    return ["body", "vary", field] if vary and field in vary else ["body", "scenario", field]


def check_limits(scenario: dict, settings: Settings, vary: Optional[dict]) -> None:
    """A point's scenario against the service's grid and duration limits."""
    if scenario.get("record_decisions"):
        raise FieldError(_limit_loc("record_decisions", vary),
                         "record_decisions: the service keeps measures only; record decisions with the "
                         "command line (socsim run --decisions FILE)")
    rows, cols = scenario["grid"]
    if max(rows, cols) > settings.max_grid:
        raise FieldError(_limit_loc("grid", vary),
                         f"grid: {rows}x{cols} is larger than this service's limit max_grid = "
                         f"{settings.max_grid} (SOCSIM_MAX_GRID) rows and columns", 422, "limit_exceeded")
    if scenario["duration_s"] > settings.max_duration_s:
        raise FieldError(_limit_loc("duration_s", vary),
                         f"duration_s: {scenario['duration_s']} s is longer than this service's limit "
                         f"max_duration_s = {settings.max_duration_s} s (SOCSIM_MAX_DURATION_S)", 422,
                         "limit_exceeded")


def check_run_count(runs: int, settings: Settings) -> None:
    """A job's points × runs against the service's ``max_runs_per_job``: 413 naming the setting."""
    if runs > settings.max_runs_per_job:
        raise FieldError(["body", "runs"],
                         f"runs: the job has {excerpt(runs)} runs (points × runs), more than this service's limit "
                         f"max_runs_per_job = {settings.max_runs_per_job} (SOCSIM_MAX_RUNS_PER_JOB)", 413,
                         "limit_exceeded")


def plan(body: JobCreate, settings: Settings):
    """Validate a submission completely (scenario, vary, runs, limits) and plan its runs:
    ``(base, specs, points)``. The run count is checked before planning, so that a huge
    product of ``vary`` is refused without being built."""
    bad_grid = screen_grid(body.scenario, body.vary)
    if bad_grid is not None:
        raise FieldError(*bad_grid)
    base = parse_scenario(body.scenario)
    check_limits(base.to_dict(), settings, None)
    check_run_count(body.runs * math.prod(len(values) for values in (body.vary or {}).values()), settings)
    try:
        specs = plan_runs(base, body.vary or None, body.runs)
    except ConfigError as err:
        raise from_config_error(err, body.vary) from None
    seen = set()
    for spec in specs:
        if spec.point not in seen:
            seen.add(spec.point)
            check_limits(spec.scenario, settings, body.vary)
    return base, specs, len(seen)


def take_queue_place(session: Session, settings: Settings, loc: list) -> None:
    """Lock the queue (:func:`app.db.lock_queue`) and check that it has room; the caller's
    write and commit follow under the lock, so concurrent submissions never exceed the limit."""
    lock_queue(session)
    queued = session.exec(select(sa.func.count()).select_from(Job).where(Job.status == JobStatus.queued)).one()
    if queued >= settings.max_queued_jobs:
        session.rollback()
        raise FieldError(loc, f"{queued} jobs are waiting already, the limit max_queued_jobs = "
                              f"{settings.max_queued_jobs} (SOCSIM_MAX_QUEUED_JOBS); try again later",
                         429, "limit_exceeded")


def create_job(session: Session, body: JobCreate, settings: Settings, manager: Optional[JobManager]) -> JobPublic:
    """Validate and plan the submission once; the row keeps the normalised scenario and the plan."""
    base, specs, points = plan(body, settings)
    scenario = json_plain(base.to_dict())
    job = Job(scenario=scenario, vary=json_plain(body.vary) if body.vary else None, runs=body.runs,
              points=points, total_runs=len(specs), plan=plan_record(scenario, specs))
    take_queue_place(session, settings, ["body"])
    session.add(job)
    session.commit()
    session.refresh(job)
    if manager is not None:
        manager.wake()
    return public(job, manager)


def resume_job(session: Session, job_id: int, settings: Settings, manager: Optional[JobManager]) -> JobPublic:
    """A failed or cancelled job back in the queue (within ``max_queued_jobs``): its stored
    runs stay and are skipped, the others run. 409 for a job queued, running or done."""
    job = job_row(session, job_id)
    resumable = (JobStatus.failed, JobStatus.cancelled)
    if job.status not in resumable:
        raise Conflict(f"job {job_id} is {JobStatus(job.status).value}; only a failed or cancelled job can be resumed")
    take_queue_place(session, settings, ["path", "job_id"])
    resumed = session.exec(sa.update(Job).where(Job.id == job_id, Job.status.in_(resumable))
                           .values(status=JobStatus.queued, error=None, cancel_requested=False, finished_at=None,
                                   lease_owner=None, lease_expires=None, updated_at=utcnow())).rowcount
    session.commit()
    if not resumed:   # resumed by another request meanwhile
        session.refresh(job)
        raise Conflict(f"job {job_id} is {JobStatus(job.status).value}; only a failed or cancelled job can be resumed")
    if manager is not None:
        manager.wake()
    session.refresh(job)
    return public(job, manager)


# -- reading ---------------------------------------------------------------------------------
def job_row(session: Session, job_id: int) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise NotFound(f"job {job_id}")
    return job


def get_job(session: Session, job_id: int, manager: Optional[JobManager] = None) -> JobPublic:
    return public(job_row(session, job_id), manager)


def read_job(engine: Engine, job_id: int, manager: Optional[JobManager] = None) -> JobPublic:
    """:func:`get_job` with its own short session (the polled route)."""
    with Session(engine) as session:
        return get_job(session, job_id, manager)


def list_jobs(session: Session, offset: int, limit: int, status: Optional[JobStatus] = None,
              manager: Optional[JobManager] = None) -> JobsPublic:
    query = select(Job)
    count = select(sa.func.count()).select_from(Job)
    if status is not None:
        query = query.where(Job.status == status)
        count = count.where(Job.status == status)
    jobs = session.exec(query.order_by(Job.id.desc()).offset(offset).limit(limit)).all()
    return JobsPublic(data=[public(j, manager) for j in jobs], count=session.exec(count).one(),
                      offset=offset, limit=limit)


def cancel_job(session: Session, job_id: int, manager: Optional[JobManager]) -> JobPublic:
    """Queued: cancelled at once. Running: flagged, and its workers stopped within seconds."""
    job = job_row(session, job_id)
    if job.status in FINISHED:
        raise Conflict(f"job {job_id} is {job.status.value if hasattr(job.status, 'value') else job.status} "
                       "already; nothing to cancel")
    now = utcnow()
    # One statement each, conditional on the status, so a job finishing meanwhile stays finished.
    session.exec(sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.queued)
                 .values(status=JobStatus.cancelled, cancel_requested=True, finished_at=now, updated_at=now))
    session.exec(sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.running)
                 .values(cancel_requested=True, updated_at=now))
    session.commit()
    if manager is not None:
        manager.cancel(job_id)
    session.refresh(job)
    return public(job, manager)
