"""Dependencies of the routes: settings, database session, job manager, bearer token."""

from __future__ import annotations

import secrets
from typing import Annotated, Iterator, Optional

from fastapi import Depends, HTTPException, Request, status
from fastapi.security import HTTPAuthorizationCredentials, HTTPBearer
from sqlalchemy.engine import Engine
from sqlmodel import Session

from app.jobs import JobManager
from app.settings import Settings


# The trivial dependencies are ``async def``: FastAPI runs a plain ``def`` dependency in a
# worker thread, a hop that would cost more than reading the attribute.
async def get_settings(request: Request) -> Settings:
    return request.app.state.settings


async def get_engine(request: Request) -> Engine:
    return request.app.state.engine


async def get_manager(request: Request) -> Optional[JobManager]:
    return getattr(request.app.state, "manager", None)


def get_session(request: Request) -> Iterator[Session]:
    with Session(request.app.state.engine, expire_on_commit=False) as session:
        yield session


SettingsDep = Annotated[Settings, Depends(get_settings)]
EngineDep = Annotated[Engine, Depends(get_engine)]
ManagerDep = Annotated[Optional[JobManager], Depends(get_manager)]
SessionDep = Annotated[Session, Depends(get_session)]

_bearer = HTTPBearer(auto_error=False, description="needed on mutating routes when SOCSIM_API_TOKEN is set")


def token_matches(settings: Settings, presented: object) -> bool:
    """Whether ``presented`` is the service's token (``SOCSIM_API_TOKEN``; any value when none is
    set). Constant-time; a value that is not text (or not encodable) never matches. The one
    comparison behind the bearer header of the routes and the live WebSocket's token."""
    if not settings.api_token:
        return True
    if not isinstance(presented, str):
        return False
    try:
        given = presented.encode()
    except UnicodeEncodeError:
        return False
    return secrets.compare_digest(given, settings.api_token.encode())


async def require_token(settings: SettingsDep,
                  credentials: Annotated[Optional[HTTPAuthorizationCredentials], Depends(_bearer)]) -> None:
    """Mutating routes: ``Authorization: Bearer <SOCSIM_API_TOKEN>`` when a token is set."""
    if not settings.api_token:
        return
    if credentials is None or not token_matches(settings, credentials.credentials):
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "a valid 'Authorization: Bearer <token>' header is needed",
                            headers={"WWW-Authenticate": "Bearer"})


TokenDep = Depends(require_token)
