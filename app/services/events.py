"""A job's progress as a Server-Sent Events stream; the cap on open streams.

At most ``SOCSIM_MAX_EVENT_STREAMS`` streams are open at once (:class:`StreamSlots`; one more
is refused with 429), and streams following the same job share their reads of its row: one
query per job and poll period, however many clients follow it.
"""

from __future__ import annotations

import asyncio
import json
import time
from typing import AsyncIterator, Optional

import anyio
from sqlalchemy.engine import Engine
from sqlmodel import Session

from app.services.jobs import job_row, public
from app.models import FINISHED, Job



# -- progress stream -------------------------------------------------------------------------
def _snapshot(engine: Engine, job_id: int, manager=None) -> Optional[dict]:
    with Session(engine) as session:
        job = session.get(Job, job_id)
        return None if job is None else public(job, manager).model_dump(mode="json")


class StreamSlots:
    """The open event streams of one app, at most ``limit``, and their shared job snapshots.
    Used on the event loop only (no lock needed)."""

    def __init__(self, limit: int):
        self.limit = limit
        self.open = 0
        self._snaps: dict[int, tuple[float, Optional[dict]]] = {}
        self._locks: dict[int, asyncio.Lock] = {}

    def acquire(self) -> bool:
        if self.open >= self.limit:
            return False
        self.open += 1
        return True

    def release(self) -> None:
        self.open = max(0, self.open - 1)
        if self.open == 0:
            self._snaps.clear()
            self._locks.clear()

    async def snapshot(self, engine: Engine, job_id: int, max_age: float, manager=None) -> Optional[dict]:
        """The job as JSON, read at most once per ``max_age`` seconds for all its streams."""
        hit = self._snaps.get(job_id)
        if hit is not None and time.monotonic() - hit[0] < max_age:
            return hit[1]
        lock = self._locks.setdefault(job_id, asyncio.Lock())
        async with lock:
            hit = self._snaps.get(job_id)
            if hit is not None and time.monotonic() - hit[0] < max_age:
                return hit[1]
            snap = await anyio.to_thread.run_sync(_snapshot, engine, job_id, manager)
            if len(self._snaps) > 2 * self.limit + 16:
                self._snaps.clear()
            self._snaps[job_id] = (time.monotonic(), snap)
            return snap


async def job_events(engine: Engine, job_id: int, is_disconnected, poll_s: float = 0.5,
                     heartbeat_s: float = 15.0, slots: Optional[StreamSlots] = None,
                     manager=None) -> AsyncIterator[str]:
    """Server-Sent Events: ``progress`` whenever the job changes, ``end`` once it has finished."""
    last = None
    quiet = 0.0
    n = 0
    while True:
        if slots is not None:
            snap = await slots.snapshot(engine, job_id, poll_s / 2, manager)
        else:
            snap = await anyio.to_thread.run_sync(_snapshot, engine, job_id, manager)
        if snap is None:
            yield "event: error\ndata: {\"detail\": \"job not found\"}\n\n"
            return
        key = (snap["status"], snap["done_runs"], snap["cancel_requested"], snap["error"], snap["detail"])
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
