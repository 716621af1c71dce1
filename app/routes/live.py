"""``/api/live``: start a live session, list and end them; ``WS /api/live/{id}`` streams its frames
and takes its commands; ``/api/teaching`` the numbers of the dashboard's guided example."""

from __future__ import annotations

import asyncio
import json
from collections import deque
from typing import Annotated

from fastapi import APIRouter, Depends, Path, Request, Response, WebSocket, WebSocketDisconnect, status

from app.services import live as live_service
from app.services import teaching as teaching_service
from app.deps import SettingsDep, TokenDep, token_matches
from app.errors import ERROR_RESPONSES, NotFound
from app.live import CommandError, Frame, LiveManager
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


AUTH_TIMEOUT_S = 10.0
WS_UNAUTHORIZED = 4401   # close code: SOCSIM_API_TOKEN is set and the token is missing or wrong


async def _authorized(websocket: WebSocket) -> bool:
    """With ``SOCSIM_API_TOKEN`` set, the socket needs the token (browsers cannot set an
    Authorization header on a WebSocket): as the first message ``{"cmd": "auth", "token": …}``
    (within ``AUTH_TIMEOUT_S``) or as the query parameter ``?token=``. Otherwise the
    connection is closed with code 4401 before the session sends anything."""
    settings = websocket.app.state.settings
    if not settings.api_token:
        return True
    query = websocket.query_params.get("token")
    if query is not None:
        ok = token_matches(settings, query)
    else:
        try:
            message = json.loads(await asyncio.wait_for(websocket.receive_text(), AUTH_TIMEOUT_S))
        except WebSocketDisconnect:
            return False
        except (asyncio.TimeoutError, ValueError, KeyError, RuntimeError):
            message = None
        ok = isinstance(message, dict) and message.get("cmd") == "auth" and token_matches(settings, message.get("token"))
    if not ok:
        await websocket.close(code=WS_UNAUTHORIZED, reason="a valid token is needed: send {\"cmd\": \"auth\", "
                                                           "\"token\": ...} first, or ?token=")
    return ok


@router.websocket("/live/{session_id}")
async def live_socket(websocket: WebSocket, session_id: str) -> None:
    """Frames out (JSON text, newest first: a slow client skips frames, never replies), commands in."""
    live: LiveManager = websocket.app.state.live
    session = live.get(session_id)
    if session is None:
        await websocket.close(code=4404, reason=f"live session {session_id} not found")
        return
    await websocket.accept()
    if not await _authorized(websocket):
        return
    loop = asyncio.get_running_loop()
    outbox: deque = deque()
    ready = asyncio.Event()

    def offer(item) -> None:   # on the loop
        if isinstance(item, Frame):
            frames = [x for x in outbox if isinstance(x, Frame)]
            if len(frames) >= 2:   # drop the oldest waiting frame
                outbox.remove(frames[0])
        outbox.append(item)
        ready.set()

    def deliver(item) -> None:   # from the session thread
        try:
            loop.call_soon_threadsafe(offer, item)
        except RuntimeError:    # the loop is gone
            pass

    async def sender() -> None:
        while True:
            await ready.wait()
            ready.clear()
            while outbox:
                item = outbox.popleft()
                await websocket.send_text(item.text() if isinstance(item, Frame)
                                          else json.dumps(item, separators=(",", ":")))
                if isinstance(item, dict) and item.get("type") == "end":
                    return

    token = session.subscribe(deliver)
    send_task = asyncio.create_task(sender())
    try:
        while True:
            receive = asyncio.create_task(websocket.receive_text())
            done, _ = await asyncio.wait({receive, send_task}, return_when=asyncio.FIRST_COMPLETED)
            if send_task in done:
                receive.cancel()
                break
            text = receive.result()
            message = None
            try:
                try:
                    message = json.loads(text)
                except ValueError:
                    raise CommandError(["cmd"], "a command must be a JSON object") from None
                if isinstance(message, dict) and message.get("cmd") == "auth":   # already authorized (or no token)
                    offer({"type": "ack", "cmd": "auth", "t": session.t})
                    continue
                session.command(message, reply=deliver)
            except CommandError as err:
                offer(err.to_dict(message.get("cmd") if isinstance(message, dict) else None))
    except (WebSocketDisconnect, RuntimeError):
        pass
    finally:
        session.unsubscribe(token)
        send_task.cancel()
