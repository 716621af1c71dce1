"""``socsim serve [--host H] [--port P] [--workers N]``: the web service under uvicorn.

The flags override the settings (``SOCSIM_HOST``, ``SOCSIM_PORT``, :mod:`app.settings`); every
other setting comes from the ``SOCSIM_*`` variables. ``--workers`` is uvicorn's: web server
processes, each importing ``app.main:app`` (an import string, so that each builds its own app).
It is not ``SOCSIM_WORKERS``, the simulation processes a running job uses.

Several server processes are safe for jobs (the database holds them; a job is claimed with a
lease, :mod:`app.jobs.lease`, so two processes never run the same one) but not for live
sessions: a session runs in the memory of the process that created it (:mod:`app.live.manager`),
so a WebSocket that another process accepts finds no session, and every process would bind the
viser port. ``--workers`` > 1 is therefore refused unless live sessions are off
(``SOCSIM_MAX_LIVE_SESSIONS=0``, ``SOCSIM_VISER_PORT=0``): an API-only service whose processes
share the jobs. The database is migrated once here, before the processes start, so that they do
not race to create the schema.
"""

from __future__ import annotations

import argparse
import os

from core.config import ConfigError

MAX_PORT = 65535


def port_number(text: str) -> int:
    """``--port``: an integer from 1 to 65535."""
    try:
        port = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer from 1 to {MAX_PORT} (got {text!r})") from None
    if not 1 <= port <= MAX_PORT:
        raise argparse.ArgumentTypeError(f"must be from 1 to {MAX_PORT} (got {port})")
    return port


def worker_count(text: str) -> int:
    """``--workers``: an integer >= 1."""
    try:
        workers = int(text)
    except ValueError:
        raise argparse.ArgumentTypeError(f"must be an integer >= 1 (got {text!r})") from None
    if workers < 1:
        raise argparse.ArgumentTypeError(f"must be >= 1 (got {workers})")
    return workers


def host_name(text: str) -> str:
    """``--host``: an address or host name to bind (not empty)."""
    if not text.strip():
        raise argparse.ArgumentTypeError("must be an address or host name to bind, e.g. 127.0.0.1 or 0.0.0.0 "
                                         "(got an empty string)")
    return text.strip()


def add_serve_parser(sub) -> argparse.ArgumentParser:
    serve = sub.add_parser(
        "serve", help="start the web service (uvicorn; default 127.0.0.1:8000, settings from SOCSIM_* variables)",
        description="The web service under uvicorn. --host and --port override SOCSIM_HOST and SOCSIM_PORT; "
                    "every other setting comes from the SOCSIM_* variables (app/settings.py).")
    serve.add_argument("--host", type=host_name, default=None,
                       help="address to bind (default SOCSIM_HOST, else 127.0.0.1, loopback only; 0.0.0.0 for "
                            "every interface)")
    serve.add_argument("--port", type=port_number, default=None,
                       help=f"port to bind, 1-{MAX_PORT} (default SOCSIM_PORT, else 8000)")
    serve.add_argument("--workers", type=worker_count, default=1,
                       help="web server processes, as uvicorn's --workers (default 1). More than 1 needs live "
                            "sessions off (SOCSIM_MAX_LIVE_SESSIONS=0 SOCSIM_VISER_PORT=0): a live session lives in "
                            "one process's memory. Not SOCSIM_WORKERS, the simulation processes per job")
    return serve


def multi_process_problems(settings) -> list[str]:
    """Why the service cannot run as several processes with these settings ([] when it can)."""
    problems = []
    if settings.max_live_sessions > 0:
        problems.append(f"live sessions are on (SOCSIM_MAX_LIVE_SESSIONS={settings.max_live_sessions}): a session "
                        "runs in the memory of the process that created it, so the dashboard's Live and Compare "
                        "tabs would fail whenever their WebSocket reached another process")
    if settings.viser_port:
        problems.append(f"the viser view is on (SOCSIM_VISER_PORT={settings.viser_port}): every process would "
                        "try to bind that port")
    return problems


def cmd_serve(args: argparse.Namespace) -> int:
    """The web service, configured by :class:`app.settings.Settings`, host and port overridden by
    the flags. A WebSocket message is read only up to what a command may be
    (app.live.connection.MAX_MESSAGE_CHARS, in UTF-8 bytes)."""
    import uvicorn

    from app.live.connection import MAX_MESSAGE_CHARS
    from app.settings import get_settings

    settings = get_settings()
    host = settings.host if args.host is None else args.host
    port = settings.port if args.port is None else args.port
    if args.workers > 1:
        problems = multi_process_problems(settings)
        if problems:
            raise ConfigError("--workers", f"{args.workers} server processes refused: " + "; ".join(problems)
                              + ". Serve with one process (the default; jobs still run on SOCSIM_WORKERS "
                                "simulation processes), or turn live sessions off for an API-only service of "
                                "several processes: SOCSIM_MAX_LIVE_SESSIONS=0 SOCSIM_VISER_PORT=0")
        from app.db import make_engine, migrate

        engine = make_engine(settings.database_url)
        try:
            migrate(engine)   # once, before the processes start: they would race to create the schema
        finally:
            engine.dispose()
    # The app's own settings (each process reads them from the environment) agree with the flags.
    os.environ["SOCSIM_HOST"] = host
    os.environ["SOCSIM_PORT"] = str(port)
    get_settings.cache_clear()
    uvicorn.run("app.main:app", host=host, port=port, workers=args.workers, ws_max_size=4 * MAX_MESSAGE_CHARS)
    return 0
