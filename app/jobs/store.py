"""The runner's result store over the database: one ``run`` row per finished run."""

from __future__ import annotations

import logging

import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlalchemy.exc import IntegrityError
from sqlmodel import Session, select

from app.models import Job, Run, utcnow
from core.run import json_plain

log = logging.getLogger("socsim.jobs")


class DatabaseStore:
    """The runner's ``ResultStore`` for one job: rows of the ``run`` table, unique on
    ``(job_id, key)``, each committed (with the job's ``done_runs``) the moment the runner
    hands it over. ``done_keys`` is what makes a restarted job skip every run it already has."""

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
