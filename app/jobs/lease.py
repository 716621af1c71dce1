"""Job leases: which server runs a job, so that two servers on one database never both run it.

A server's job manager claims a queued job by setting ``status = running`` together with its
lease (``lease_owner``: this manager's :func:`owner_id`, ``lease_expires``: now +
``SOCSIM_LEASE_S``) in one conditional ``UPDATE``; it renews the leases of the jobs it runs every
third of that time. A running job whose lease is *stale* — run out, never set (a row from
before migration 0003), or held by a process of this host that no longer exists (a server
killed and started again takes its jobs back at once) — goes back to the queue
(:func:`requeue_stale`), again by a conditional ``UPDATE``, so that of two servers looking at
once only one takes it. A manager that finds it no longer holds a job's lease (it stalled for
longer than the lease) stops running it and leaves its row alone.
"""

from __future__ import annotations

import logging
import os
import secrets
import socket
import time
from typing import Iterable, Optional

import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlmodel import Session, select

from app.models import Job, JobStatus, utcnow

log = logging.getLogger("socsim.jobs")
HOST = socket.gethostname()


def owner_id() -> str:
    """``host:pid:nonce``: unique to one job manager."""
    return f"{HOST}:{os.getpid()}:{secrets.token_hex(4)}"


def _process_exists(pid: int) -> bool:
    try:
        os.kill(pid, 0)
    except ProcessLookupError:
        return False
    except (PermissionError, OSError):
        return True
    return True


def stale(owner: Optional[str], expires: Optional[float], me: str, now: float) -> bool:
    """Whether a running job's lease no longer protects it (see the module's text)."""
    if owner == me:
        return False
    if owner is None or expires is None or expires < now:
        return True
    host, _, rest = owner.partition(":")
    pid = rest.partition(":")[0]
    return host == HOST and pid.isdigit() and int(pid) != os.getpid() and not _process_exists(int(pid))


def requeue_stale(engine: Engine, me: str) -> int:
    """Running jobs with a stale lease back to the queue (those asked to cancel: cancelled);
    the number re-queued."""
    now = time.time()
    with Session(engine) as session:
        rows = session.exec(select(Job.id, Job.lease_owner, Job.lease_expires, Job.cancel_requested)
                            .where(Job.status == JobStatus.running)).all()
        requeued = 0
        for job_id, owner, expires, cancel in rows:
            if not stale(owner, expires, me, now):
                continue
            held = Job.lease_owner.is_(None) if owner is None else Job.lease_owner == owner
            values = dict(lease_owner=None, lease_expires=None, updated_at=utcnow())
            if cancel:
                values.update(status=JobStatus.cancelled, finished_at=utcnow())
            else:
                values.update(status=JobStatus.queued)
            done = session.exec(sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.running, held)
                                .values(**values)).rowcount
            if done and not cancel:
                requeued += 1
                if owner is not None:
                    log.info("job %s: the lease of %s is stale; back in the queue", job_id, owner)
        session.commit()
        return requeued


def claim(session: Session, job_id: int, me: str, lease_s: float) -> bool:
    """Take a queued job with this manager's lease; False if another took it first."""
    now = utcnow()
    return bool(session.exec(
        sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.queued)
        .values(status=JobStatus.running, started_at=sa.func.coalesce(Job.started_at, now), updated_at=now,
                lease_owner=me, lease_expires=time.time() + lease_s)).rowcount)


def renew(engine: Engine, job_ids: Iterable[int], me: str, lease_s: float) -> set[int]:
    """Extend the leases of these jobs; the ids whose lease this manager no longer holds."""
    ids = list(job_ids)
    if not ids:
        return set()
    with Session(engine) as session:
        session.exec(sa.update(Job).where(Job.id.in_(ids), Job.lease_owner == me, Job.status == JobStatus.running)
                     .values(lease_expires=time.time() + lease_s))
        held = set(session.exec(select(Job.id).where(Job.id.in_(ids), Job.lease_owner == me,
                                                     Job.status == JobStatus.running)).all())
        session.commit()
    return set(ids) - held
