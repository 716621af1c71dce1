"""Errors the services raise and the FastAPI-style bodies they become.

Validation and limit errors answer ``{"detail": [{"loc": [...], "msg": ..., "type": ...}]}``,
the shape FastAPI gives its own 422s, so a client reads the offending field from ``loc``
whichever layer refused it; ``ConfigError.field`` (``q``, ``controller_params.cycle_s``,
``vary.q``) is mapped into ``loc`` under the body part it came from. Every ``loc`` and ``msg``
goes out through :mod:`app.safety`: a short, UTF-8-encodable excerpt of what was sent, never
the value itself (FastAPI's own 422s are rewritten the same way, without their ``input``).
"""

from __future__ import annotations

from typing import Any, Mapping, Optional, Sequence

from fastapi import Request
from fastapi.exceptions import RequestValidationError
from fastapi.responses import JSONResponse

from app.safety import clean_loc, clean_msg
from core.config import ConfigError, Scenario
from core.controllers import registry


class FieldError(Exception):
    """A request refused because of a field: 422 (invalid) or 413/429 (over a limit).
    ``more``: further ``(loc, msg)`` of the same request, reported in the same answer."""

    def __init__(self, loc: list, msg: str, status_code: int = 422, kind: str = "value_error",
                 more: Sequence[tuple[list, str]] = ()):
        self.loc = loc
        self.msg = msg
        self.status_code = status_code
        self.kind = kind
        self.more = list(more)
        super().__init__(f"{'.'.join(map(str, loc))}: {msg}")


class NotFound(Exception):
    def __init__(self, what: str):
        self.what = what


class Conflict(Exception):
    def __init__(self, message: str):
        self.message = message


class Unavailable(Exception):
    def __init__(self, message: str):
        self.message = message


def config_loc(err: ConfigError, vary: Optional[dict] = None) -> list:
    """Where in the body a :class:`ConfigError` points: ``["body", "scenario", "q"]`` …"""
    parts = str(err.field).split(".")
    if parts[0] == "vary":
        return ["body", *parts]
    if parts[0] in ("runs", "scenario"):
        return ["body", *parts]
    if vary and parts[0] in vary:
        return ["body", "vary", *parts]
    return ["body", "scenario", *parts]


def from_config_error(err: ConfigError, vary: Optional[dict] = None) -> FieldError:
    return FieldError(config_loc(err, vary), str(err))


def parse_scenario(data: Any, prefix: tuple = ()) -> Scenario:
    """``Scenario.from_dict(data)``, or one 422 that names every bad field at once: each field is
    checked alone against the defaults (``controller_params`` with its controller), so that a
    user sees all of them; a rule between fields (a braking probability against v_max, the
    decision history's size) is reported from the whole when every field passes alone.
    ``prefix``: where the scenario sits in the body (``("compare",)``)."""
    try:
        return Scenario.from_dict(data)
    except ConfigError as first:
        errors = _each_field_error(data) if isinstance(data, Mapping) else []
        errors = errors or [first]

        def loc(err: ConfigError) -> list:
            return ["body", *prefix, *str(err.field).split(".")] if prefix else config_loc(err)

        raise FieldError(loc(errors[0]), str(errors[0]),
                         more=[(loc(e), str(e)) for e in errors[1:]]) from None


NETWORK_FIELDS = ("grid", "link_cells", "stages", "pocket_cells")


def _each_field_error(data: Mapping) -> list[ConfigError]:
    errors = []
    for key, value in data.items():
        single = {key: value}
        if key == "network":   # a network spec is read with the grid fields it completes
            single.update({k: data[k] for k in NETWORK_FIELDS if k in data})
        if key == "controller_params":
            controller = data.get("controller", Scenario.controller)
            if controller not in registry.names():
                continue  # the controller's own error says it
            single["controller"] = controller
        try:
            Scenario.from_dict(single)
        except ConfigError as err:
            if key != "network" or str(err.field).startswith("network"):   # else the field's own check says it
                errors.append(err)
    return errors


def error_body(loc: list, msg: str, kind: str, more: Sequence[tuple[list, str]] = ()) -> dict:
    """The ``{"detail": [{"loc", "msg", "type"}, …]}`` body of the refused fields, made safe."""
    return {"detail": [{"loc": clean_loc(at), "msg": clean_msg(text), "type": clean_msg(kind, 60)}
                       for at, text in [(loc, msg), *more][:20]]}


async def field_error_handler(_request: Request, exc: FieldError) -> JSONResponse:
    return JSONResponse(error_body(exc.loc, exc.msg, exc.kind, exc.more), status_code=exc.status_code)


async def validation_error_handler(_request: Request, exc: RequestValidationError) -> JSONResponse:
    """FastAPI's 422 in its own shape, each error's ``loc`` and ``msg`` made safe; the ``input``
    and ``ctx`` it would echo (the whole offending value) are left out."""
    detail = [{"loc": clean_loc(e.get("loc", ())), "msg": clean_msg(e.get("msg", "")),
               "type": clean_msg(e.get("type", "value_error"), 60)} for e in exc.errors()[:20]]
    return JSONResponse({"detail": detail}, status_code=422)


async def not_found_handler(_request: Request, exc: NotFound) -> JSONResponse:
    return JSONResponse({"detail": clean_msg(f"{exc.what} not found")}, status_code=404)


async def conflict_handler(_request: Request, exc: Conflict) -> JSONResponse:
    return JSONResponse({"detail": clean_msg(exc.message)}, status_code=409)


async def unavailable_handler(_request: Request, exc: Unavailable) -> JSONResponse:
    return JSONResponse({"detail": exc.message}, status_code=503)


HANDLERS = {FieldError: field_error_handler, RequestValidationError: validation_error_handler,
            NotFound: not_found_handler, Conflict: conflict_handler, Unavailable: unavailable_handler}

ERROR_RESPONSES = {
    400: {"description": "the body could not be parsed (not UTF-8 JSON)"},
    401: {"description": "missing or wrong bearer token (only when SOCSIM_API_TOKEN is set)"},
    404: {"description": "no such job"},
    409: {"description": "the job is not in a state for this: cancelling a finished job, resuming one that is "
                         "not failed or cancelled"},
    413: {"description": "the body (SOCSIM_MAX_BODY_BYTES) or the job (SOCSIM_MAX_RUNS_PER_JOB) is larger than "
                         "this service's limit; the message names the setting"},
    422: {"description": "invalid input; `loc` names the field"},
    429: {"description": "too many jobs waiting (SOCSIM_MAX_QUEUED_JOBS), live sessions running "
                         "(SOCSIM_MAX_LIVE_SESSIONS) or event streams open (SOCSIM_MAX_EVENT_STREAMS)"},
    503: {"description": "not available on this installation"},
}
