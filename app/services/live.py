"""Live sessions: creation (one scenario, or two side by side with ``compare``) and their public view."""

from __future__ import annotations

from app.errors import FieldError, parse_scenario
from app.live import CommandError, LiveManager, LiveSession, SessionLimit, parse_speed
from app.models import LiveCreate, LivePublic
from app.safety import screen_grid
from app.services.jobs import check_limits
from app.settings import Settings
from core.config import ConfigError
from core.run import json_plain

COMPARE_FIELDS = ("controller", "controller_params", "detection")


def create_live(body: LiveCreate, settings: Settings, live: LiveManager) -> LiveSession:
    """Validate a live scenario (the job's rules and limits) and start its session."""
    bad_grid = screen_grid(body.scenario)
    if bad_grid is not None:
        raise FieldError(*bad_grid)
    base = parse_scenario(body.scenario)
    check_limits(base.to_dict(), settings, None)
    scenarios = [base]
    if body.compare is not None:
        for key in body.compare:
            if key not in COMPARE_FIELDS:
                raise FieldError(["body", "compare", str(key)],
                                 f"{key}: compare mode changes only {', '.join(COMPARE_FIELDS)}; both simulations "
                                 "share the seed, the demand and the network")
        try:
            scenarios.append(base.replace(**body.compare))
        except ConfigError as err:
            raise FieldError(["body", "compare", *str(err.field).split(".")], str(err)) from None
    try:
        speed = parse_speed(body.speed)
    except CommandError as err:
        raise FieldError(["body", "speed"], err.msg) from None
    try:
        return live.create(scenarios, speed=speed, paused=body.paused)
    except SessionLimit as err:
        raise FieldError(["body"], str(err), 429, "limit_exceeded") from None


def live_public(session: LiveSession) -> LivePublic:
    runs = list(session.runs)
    return LivePublic(id=session.id, ws=f"/api/live/{session.id}", compare=len(runs) == 2,
                      scenarios=[json_plain(r.sim.scenario.to_dict()) for r in runs], t=session.t,
                      clients=session.n_clients, speed=session.speed, paused=session.paused)
