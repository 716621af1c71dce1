"""A job's progress as a Server-Sent Events stream."""

from __future__ import annotations

import asyncio
import json
from typing import AsyncIterator, Optional

import anyio
from sqlalchemy.engine import Engine
from sqlmodel import Session

from app.services.jobs import job_row
from app.models import FINISHED, Job, JobPublic



# -- progress stream -------------------------------------------------------------------------
def _snapshot(engine: Engine, job_id: int) -> Optional[dict]:
    with Session(engine) as session:
        job = session.get(Job, job_id)
        return None if job is None else JobPublic.of(job).model_dump(mode="json")


async def job_events(engine: Engine, job_id: int, is_disconnected, poll_s: float = 0.5,
                     heartbeat_s: float = 15.0) -> AsyncIterator[str]:
    """Server-Sent Events: ``progress`` whenever the job changes, ``end`` once it has finished."""
    last = None
    quiet = 0.0
    n = 0
    while True:
        snap = await anyio.to_thread.run_sync(_snapshot, engine, job_id)
        if snap is None:
            yield "event: error\ndata: {\"detail\": \"job not found\"}\n\n"
            return
        key = (snap["status"], snap["done_runs"], snap["cancel_requested"], snap["error"])
        if key != last:
            last, quiet, n = key, 0.0, n + 1
            finished = snap["status"] in {s.value for s in FINISHED}
            yield f"id: {n}\nevent: {'end' if finished else 'progress'}\ndata: {json.dumps(snap)}\n\n"
            if finished:
                return
        elif quiet >= heartbeat_s:
            quiet = 0.0
            yield ": keep-alive\n\n"
        if await is_disconnected():
            return
        await asyncio.sleep(poll_s)
        quiet += poll_s


def get_job_exists(engine: Engine, job_id: int) -> None:
    with Session(engine) as session:
        job_row(session, job_id)
