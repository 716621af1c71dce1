"""The web service: wiring and lifespan.

``uvicorn app.main:app`` (what ``make run`` / ``socsim serve`` start) builds the app from
:class:`~app.settings.Settings`; at start-up the database is migrated to the latest Alembic
revision, jobs whose server is gone go back to the queue, and the job manager starts. Several
servers may share a database: a running job's lease (:mod:`app.jobs.lease`) keeps it on one.
The kernels are compiled ahead in a process of their own (:mod:`app.kernels`, ``SOCSIM_WARMUP``),
started first: live sessions and jobs that need kernels it is still compiling wait for them and
say so, ``/api/health`` reports its progress.
Every HTTP request passes :class:`~app.guard.RequestGuard` first (the token and the body size,
before any body is read).
"""

from __future__ import annotations

import gc
import logging
from contextlib import asynccontextmanager
from typing import Callable, Optional

from fastapi import FastAPI
from fastapi.middleware.cors import CORSMiddleware
from fastapi.staticfiles import StaticFiles

import core
from app.db import make_engine, migrate
from app.errors import HANDLERS
from app.guard import RequestGuard
from app.jobs import JobManager
from app.kernels import KernelWarmup
from app.live import LiveManager
from app.resources import require_static_dir
from app.routes import controllers, health, jobs, live, network
from app.services.events import StreamSlots
from app.settings import Settings, get_settings

log = logging.getLogger("socsim")
STATIC = require_static_dir()   # static/ in a checkout, app/static in an installed wheel (app/resources.py)

DESCRIPTION = """Run simulations of self-organizing traffic signal control (Płaczek's interval-model
agents) as jobs: one scenario, or a sweep over any scenario fields with replications, executed by
worker processes (or a Dask cluster), each finished run stored at once. Results come back as means
with 95 % confidence intervals per point, as CSV rows per run, and as a figure.

When `SOCSIM_API_TOKEN` is set, `POST` and `DELETE` need `Authorization: Bearer <token>`,
and `WS /api/live/{id}` the token as its first message `{"cmd": "auth", "token": …}` (or
`?token=`); without it the socket closes with code 4401. A body larger than
`SOCSIM_MAX_BODY_BYTES` is refused (413) before it is read, and without the token a mutating
request is refused (401) from its headers alone."""


def _configure_logging() -> None:
    if not log.handlers:
        handler = logging.StreamHandler()
        handler.setFormatter(logging.Formatter("%(asctime)s %(levelname)s %(name)s: %(message)s"))
        log.addHandler(handler)
        log.setLevel(logging.INFO)


def create_app(settings: Optional[Settings] = None, make_executor: Optional[Callable] = None,
               run_jobs: bool = True, kernels: Optional[KernelWarmup] = None) -> FastAPI:
    """The FastAPI app. ``make_executor(n_runs)`` replaces the local pool / Dask (tests);
    ``run_jobs=False`` leaves jobs queued (a read-only replica, schema tests); ``kernels``
    replaces the warm-up the settings describe (tests)."""
    settings = settings or get_settings()
    _configure_logging()

    @asynccontextmanager
    async def lifespan(app: FastAPI):
        # first: the compile it starts takes minutes on a fresh machine, in a process of its own
        warmup = kernels or KernelWarmup(settings.warmup, warm_fn=settings.warmup_function)
        app.state.kernels = warmup.start()
        engine = make_engine(settings.database_url)
        migrate(engine)
        app.state.engine = engine
        manager = JobManager(engine, settings, make_executor, kernels=warmup) if run_jobs else None
        app.state.manager = manager
        if manager is not None:
            recovered = manager.recover()
            if recovered:
                log.info("%d interrupted job(s) back in the queue", recovered)
            manager.start()
        app.state.live = LiveManager(settings.max_live_sessions, idle_s=settings.live_idle_s,
                                     connect_grace_s=settings.live_connect_grace_s, fps=settings.live_fps,
                                     kernels=warmup)
        viser_view = None
        if settings.viser_port:
            from app.live.viser_view import start_viser
            viser_view = start_viser(settings, app.state.live)
        app.state.viser = viser_view
        # Everything imported so far (numba, SQLAlchemy, pydantic: ~10^5 objects) lives as long
        # as the process; moved out of the collector's sight, a full collection no longer stalls
        # every request in flight for ~50 ms.
        gc.collect()
        gc.freeze()
        try:
            yield
        finally:
            if viser_view is not None:
                viser_view.stop()
            app.state.live.stop()
            if manager is not None:
                manager.stop()
            warmup.stop()
            engine.dispose()

    app = FastAPI(title="socsim", version=core.__version__, description=DESCRIPTION, lifespan=lifespan,
                  openapi_tags=[{"name": "jobs", "description": "simulation jobs and their results"},
                                {"name": "controllers", "description": "the signal controllers"},
                                {"name": "live", "description": "live sessions streamed over WebSocket"},
                                {"name": "health", "description": "liveness and the kernels' warm-up"},
                                {"name": "network", "description": "network descriptions (docs/network.md)"}])
    app.state.settings = settings
    app.state.streams = StreamSlots(settings.max_event_streams)
    for exc, handler in HANDLERS.items():
        app.add_exception_handler(exc, handler)
    app.add_middleware(RequestGuard, settings=settings)   # inside CORS, so that its 401s and 413s carry CORS headers
    if settings.cors_origins:
        app.add_middleware(CORSMiddleware, allow_origins=settings.cors_origins, allow_methods=["*"],
                           allow_headers=["Authorization", "Content-Type"])
    for module in (health, controllers, jobs, live, network):
        app.include_router(module.router, prefix="/api")
    app.mount("/", StaticFiles(directory=STATIC, html=True), name="static")
    return app


app = create_app()
