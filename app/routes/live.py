"""``/api/live``: start a live session, list and end them; ``WS /api/live/{id}`` streams its frames
and takes its commands; ``/api/teaching`` the numbers of the dashboard's guided example."""

from __future__ import annotations

from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request, Response, WebSocket, status

from app.services import live as live_service
from app.services import teaching as teaching_service
from app.deps import SettingsDep, TokenDep, token_matches
from app.errors import ERROR_RESPONSES, NotFound
from app.live import LiveManager
from app.live.connection import serve
from app.models import LiveCreate, LivePublic

router = APIRouter(tags=["live"])


async def get_live(request: Request) -> LiveManager:
    return request.app.state.live


LiveDep = Annotated[LiveManager, Depends(get_live)]
SessionId = Annotated[str, Path(max_length=64, description="live session id")]


@router.post("/live", status_code=status.HTTP_201_CREATED, response_model=LivePublic, dependencies=[TokenDep],
             summary="Start a live session (one scenario, or two controllers side by side with `compare`)",
             responses={c: ERROR_RESPONSES[c] for c in (400, 401, 422, 429)})
def create_live(body: LiveCreate, settings: SettingsDep, live: LiveDep, response: Response) -> LivePublic:
    session = live_service.create_live(body, settings, live)
    response.headers["Location"] = f"/api/live/{session.id}"
    return live_service.live_public(session)


@router.get("/live", response_model=list[LivePublic], summary="The live sessions running now")
def list_live(live: LiveDep) -> list[LivePublic]:
    return [live_service.live_public(s) for s in (live.get(i) for i in live.ids()) if s is not None]


@router.delete("/live/{session_id}", status_code=status.HTTP_204_NO_CONTENT, dependencies=[TokenDep],
               summary="End a live session now (it also ends by itself when its clients leave)",
               responses={c: ERROR_RESPONSES[c] for c in (401, 404)})
def end_live(session_id: SessionId, live: LiveDep) -> Response:
    session = live.get(session_id)
    if session is None:
        raise NotFound(f"live session {session_id}")
    session.stop()
    return Response(status_code=status.HTTP_204_NO_CONTENT)


@router.get("/teaching", summary="The guided example: the paper's Fig. 1 cost intervals and Fig. 2 decisions, "
                                 "computed by the model")
def teaching() -> dict:
    return teaching_service.teaching()


@router.websocket("/live/{session_id}")
async def live_socket(websocket: WebSocket, session_id: str) -> None:
    """Frames out (JSON text, newest first: a slow client skips frames; one that reads nothing is
    dropped with 4408), commands in; the checks and close codes are those of
    :func:`app.live.connection.serve`."""
    await serve(websocket, websocket.app.state.live, session_id, token_matches)
