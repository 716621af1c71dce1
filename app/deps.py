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


async def require_token(settings: SettingsDep,
                  credentials: Annotated[Optional[HTTPAuthorizationCredentials], Depends(_bearer)]) -> None:
    """Mutating routes: ``Authorization: Bearer <SOCSIM_API_TOKEN>`` when a token is set."""
    if not settings.api_token:
        return
    if credentials is None or not secrets.compare_digest(credentials.credentials.encode(),
                                                          settings.api_token.encode()):
        raise HTTPException(status.HTTP_401_UNAUTHORIZED, "a valid 'Authorization: Bearer <token>' header is needed",
                            headers={"WWW-Authenticate": "Bearer"})


TokenDep = Depends(require_token)
