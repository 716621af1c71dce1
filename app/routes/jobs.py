"""``/api/jobs``: submit, list, read, follow, cancel; results as JSON or CSV; the figure."""

from __future__ import annotations

from typing import Annotated, Literal, Optional

import anyio

from fastapi import APIRouter, Path, Query, Request, Response, status
from fastapi.responses import PlainTextResponse, StreamingResponse

from app.services import events, results
from app.services import jobs
from app.deps import EngineDep, ManagerDep, SessionDep, SettingsDep, TokenDep
from app.errors import ERROR_RESPONSES, FieldError
from app.models import JobCreate, JobPublic, JobsPublic, JobStatus, ResultsPublic

router = APIRouter(prefix="/jobs", tags=["jobs"])

JobId = Annotated[int, Path(ge=1, le=2**62, description="job id")]


def _responses(*codes: int) -> dict:
    return {c: ERROR_RESPONSES[c] for c in codes}


@router.post("", status_code=status.HTTP_202_ACCEPTED, response_model=JobPublic, dependencies=[TokenDep],
             summary="Submit a job: one scenario, or a sweep over `vary`, `runs` times each",
             responses=_responses(400, 401, 413, 422, 429))
def create_job(body: JobCreate, session: SessionDep, settings: SettingsDep, manager: ManagerDep,
               response: Response) -> JobPublic:
    job = jobs.create_job(session, body, settings, manager)
    response.headers["Location"] = f"/api/jobs/{job.id}"
    return job


@router.get("", response_model=JobsPublic, summary="Jobs, newest first, paged", responses=_responses(422))
def list_jobs(session: SessionDep, manager: ManagerDep, offset: Annotated[int, Query(ge=0, le=2**62)] = 0,
              limit: Annotated[int, Query(ge=1, le=200)] = 50,
              status_: Annotated[Optional[JobStatus], Query(alias="status")] = None) -> JobsPublic:
    return jobs.list_jobs(session, offset, limit, status_, manager)


@router.get("/{job_id}", response_model=JobPublic, summary="One job: status, progress, timestamps, error",
            responses=_responses(404, 422))
async def get_job(job_id: JobId, engine: EngineDep, manager: ManagerDep) -> JobPublic:
    # The route clients poll: one hop to a worker thread (a SessionDep would cost two more,
    # to open and to close the session), the query and its serialization done there.
    return await anyio.to_thread.run_sync(jobs.read_job, engine, job_id, manager)


@router.delete("/{job_id}", status_code=status.HTTP_202_ACCEPTED, response_model=JobPublic,
               dependencies=[TokenDep], summary="Cancel a queued or running job",
               responses=_responses(401, 404, 409, 422))
def cancel_job(job_id: JobId, session: SessionDep, manager: ManagerDep) -> JobPublic:
    return jobs.cancel_job(session, job_id, manager)


@router.post("/{job_id}/resume", status_code=status.HTTP_202_ACCEPTED, response_model=JobPublic,
             dependencies=[TokenDep], summary="Resume a failed or cancelled job: its stored runs stay, the rest run",
             responses=_responses(401, 404, 409, 422, 429))
def resume_job(job_id: JobId, session: SessionDep, settings: SettingsDep, manager: ManagerDep) -> JobPublic:
    return jobs.resume_job(session, job_id, settings, manager)


@router.get("/{job_id}/events", summary="Progress as Server-Sent Events (`progress`, then `end`)",
            response_class=StreamingResponse, responses={
                200: {"content": {"text/event-stream": {"example":
                                                        'id: 1\nevent: progress\ndata: {"id": 1, "status": '
                                                        '"running", "done_runs": 2, "total_runs": 6, ...}\n\n'}},
                      "description": "an event whenever the job changes; the stream ends with `end`"},
                **_responses(404, 422, 429)})
async def job_events(job_id: JobId, request: Request, engine: EngineDep, manager: ManagerDep) -> StreamingResponse:
    await anyio.to_thread.run_sync(events.get_job_exists, engine, job_id)
    slots: events.StreamSlots = request.app.state.streams
    if not slots.acquire():
        raise FieldError(["path", "job_id"], f"{slots.open} event streams are open, the limit max_event_streams = "
                                             f"{slots.limit} (SOCSIM_MAX_EVENT_STREAMS); poll GET /api/jobs/{job_id} "
                                             "or try again later", 429, "limit_exceeded")
    return _SlotStream(events.job_events(engine, job_id, request.is_disconnected, slots=slots, manager=manager), slots.release,
                       media_type="text/event-stream",
                       headers={"Cache-Control": "no-cache", "X-Accel-Buffering": "no"})


class _SlotStream(StreamingResponse):
    """A stream that gives its slot back however it ends (finished, client gone, cancelled)."""

    def __init__(self, content, release, **kwargs):
        super().__init__(content, **kwargs)
        self._release = release

    async def __call__(self, scope, receive, send) -> None:
        try:
            await super().__call__(scope, receive, send)
        finally:
            release, self._release = self._release, (lambda: None)
            release()


@router.get("/{job_id}/results", response_model=ResultsPublic,
            summary="Per point: mean and 95 % CI of every measure; `?format=csv` for one row per run",
            responses={200: {"content": {"text/csv": {"example": "job_id,key,point,rep,seed,q,avg_delay_s,...\n"}}},
                       **_responses(404, 422)})
def job_results(job_id: JobId, session: SessionDep, engine: EngineDep,
                format: Annotated[Literal["json", "csv"], Query()] = "json"):
    if format == "csv":
        return PlainTextResponse(results.job_results_csv(engine, session, job_id), media_type="text/csv",
                                 headers={"Content-Disposition": f'attachment; filename="job-{job_id}.csv"'})
    return results.job_results(engine, session, job_id)


@router.get("/{job_id}/figure.png",
            summary="The runner's plot: average delay against q or slow_fraction, a line per controller, 95 % CI",
            description="For a job that varies exactly one of `q`, `slow_fraction` (and optionally `controller`); "
                        "409 otherwise, or while no run has finished.",
            response_class=Response,
            responses={200: {"content": {"image/png": {}}, "description": "PNG"}, **_responses(404, 409, 422, 503)})
def job_figure(job_id: JobId, session: SessionDep, engine: EngineDep) -> Response:
    return Response(results.job_figure(engine, session, job_id), media_type="image/png")
