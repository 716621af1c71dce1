"""One WebSocket client of a live session: its checks, its bounded queues, its commands.

:func:`serve` is the whole life of a ``WS /api/live/{id}`` connection: the handshake is always
accepted, so that a refusal is a close code a browser can read (docs/api.md, "Live sessions"):

========  ==================================================================================
4403      the page's ``Origin`` is not allowed (``SOCSIM_LIVE_ORIGINS``; default: the service's
          own origin, the dashboard's, and ``SOCSIM_CORS_ORIGINS``)
4404      no such session
4401      ``SOCSIM_API_TOKEN`` is set and no valid token came
4408      the client does not read its messages: more than :data:`MAX_WAITING_REPLIES` replies
          (or :data:`MAX_WAITING_BYTES`) wait for it, or one message waited longer than
          ``SOCSIM_LIVE_SEND_TIMEOUT_S`` to be taken
1000      the session ended (after its ``end`` message)
========  ==================================================================================

Every queue of a connection is bounded: at most two frames wait (a slow client skips frames),
at most :data:`MAX_WAITING_REPLIES` replies, at most :data:`MAX_IN_FLIGHT` commands wait for
the session thread (one more is answered with an ``error``). A message is a JSON text of at most
:data:`MAX_MESSAGE_CHARS` characters; anything else (binary, too long, not JSON, nested too
deep) is answered with an ``error`` naming ``cmd``, never with a dropped connection.
"""

from __future__ import annotations

import asyncio
import json
import logging
from collections import deque
from typing import Any, Optional, Union
from urllib.parse import urlsplit

from starlette.websockets import WebSocket, WebSocketDisconnect

from app.live.commands import CommandError
from app.live.frames import Frame
from app.live.manager import LiveManager
from app.live.session import LiveSession

log = logging.getLogger("socsim.live")

WS_UNAUTHORIZED = 4401
WS_FORBIDDEN_ORIGIN = 4403
WS_NOT_FOUND = 4404
WS_TOO_SLOW = 4408
AUTH_TIMEOUT_S = 10.0
MAX_MESSAGE_CHARS = 65_536        # a command is small; a longer message is refused
MAX_IN_FLIGHT = 32                # commands of one connection waiting for the session thread
MAX_WAITING_REPLIES = 32          # replies waiting for a client that does not read them
MAX_WAITING_BYTES = 8 * 2**20     # … or this many bytes of them
MAX_WAITING_FRAMES = 2            # the oldest waiting frame is dropped for a newer one
CLOSE_WAIT_S = 10.0               # how long a close waits for a client that does not read


def allowed_origins(settings) -> set[str]:
    return {o.rstrip("/") for o in (*settings.live_origins, *settings.cors_origins)}


def origin_allowed(websocket: WebSocket, settings) -> bool:
    """A browser's ``Origin``: the service's own (scheme http(s), the ``Host`` it was asked
    for), one of ``SOCSIM_LIVE_ORIGINS`` / ``SOCSIM_CORS_ORIGINS``, or any with ``*`` there. A
    client that sends no ``Origin`` (not a browser) is not checked: the token is its check."""
    origin = websocket.headers.get("origin")
    if origin is None:
        return True
    allowed = allowed_origins(settings)
    if "*" in allowed or origin.rstrip("/") in allowed:
        return True
    host = websocket.headers.get("host")
    try:
        parts = urlsplit(origin)
    except ValueError:
        return False
    return bool(host) and parts.scheme in ("http", "https") and parts.netloc.lower() == host.lower()


async def _receive(websocket: WebSocket) -> Union[str, bytes]:
    """The next message, text or bytes; WebSocketDisconnect when the client has gone."""
    message = await websocket.receive()
    if message["type"] == "websocket.disconnect":
        raise WebSocketDisconnect(message.get("code", 1000), message.get("reason"))
    text = message.get("text")
    return text if text is not None else (message.get("bytes") or b"")


def parse_message(raw: Union[str, bytes]) -> Any:
    """A client message as JSON; :class:`CommandError` (``loc`` ``["cmd"]``) if it is not one."""
    if not isinstance(raw, str):
        raise CommandError(["cmd"], "cmd: commands are JSON text messages, not binary ones")
    if len(raw) > MAX_MESSAGE_CHARS:
        raise CommandError(["cmd"], f"cmd: a command is at most {MAX_MESSAGE_CHARS} characters "
                                    f"(got {len(raw)})")
    try:
        return json.loads(raw)
    except RecursionError:
        raise CommandError(["cmd"], "cmd: the message is nested too deeply to be a command") from None
    except ValueError:
        raise CommandError(["cmd"], "cmd: a command must be a JSON object") from None


async def _close(websocket: WebSocket, code: int, reason: str) -> None:
    """Close with ``code``, waiting at most :data:`CLOSE_WAIT_S` for a client that does not read."""
    try:
        await asyncio.wait_for(websocket.close(code=code, reason=reason[:120]), CLOSE_WAIT_S)
    except (asyncio.TimeoutError, RuntimeError, OSError, WebSocketDisconnect):
        pass


async def authorized(websocket: WebSocket, settings, token_matches) -> bool:
    """With ``SOCSIM_API_TOKEN`` set, the token as the first message ``{"cmd": "auth", "token":
    …}`` (within :data:`AUTH_TIMEOUT_S`) or as ``?token=``; otherwise closed with 4401 before the
    session sends anything."""
    if not settings.api_token:
        return True
    query = websocket.query_params.get("token")
    if query is not None:
        ok = token_matches(settings, query)
    else:
        try:
            message = parse_message(await asyncio.wait_for(_receive(websocket), AUTH_TIMEOUT_S))
        except (WebSocketDisconnect, OSError):
            return False
        except (asyncio.TimeoutError, CommandError, RuntimeError):
            message = None
        ok = (isinstance(message, dict) and message.get("cmd") == "auth"
              and token_matches(settings, message.get("token")))
    if not ok:
        await _close(websocket, WS_UNAUTHORIZED, 'a valid token is needed: send {"cmd": "auth", "token": ...} '
                                                 "first, or ?token=")
    return ok


class _Item:
    __slots__ = ("frame", "text", "size", "reply", "end", "status")

    def __init__(self, frame: Optional[Frame] = None, text: str = "", reply: bool = False, end: bool = False,
                 status: bool = False):
        self.frame, self.text, self.size, self.reply, self.end = frame, text, len(text), reply, end
        self.status = status


class Connection:
    """A subscribed client: frames and replies out through one bounded outbox, commands in."""

    def __init__(self, websocket: WebSocket, session: LiveSession, send_timeout_s: float):
        self.ws = websocket
        self.session = session
        self.send_timeout_s = send_timeout_s
        self.loop = asyncio.get_running_loop()
        self.outbox: deque[_Item] = deque()
        self.frames = self.replies = self.bytes = 0
        self.in_flight = 0
        self.ready = asyncio.Event()
        self.dropped: Optional[str] = None
        self.ended = False
        self.gone = False
        self.send_task: Optional[asyncio.Task] = None

    # -- out -------------------------------------------------------------------------------
    def offer(self, item: Any) -> None:
        """Queue a frame or a message (on the loop); a client over the limits is dropped."""
        if self.dropped is not None:
            return
        if isinstance(item, Frame):
            if self.frames >= MAX_WAITING_FRAMES:
                oldest = next(x for x in self.outbox if x.frame is not None)
                self.outbox.remove(oldest)
                self.frames -= 1
            self.outbox.append(_Item(frame=item))
            self.frames += 1
        else:
            status = item.get("type") == "status"
            if status:   # only the newest status waits: one a second while the kernels compile
                for old in [x for x in self.outbox if x.status]:
                    self.outbox.remove(old)
                    self.replies -= 1
                    self.bytes -= old.size
            entry = _Item(text=json.dumps(item, separators=(",", ":")), reply=item.get("type") != "hello",
                          end=item.get("type") == "end", status=status)
            self.outbox.append(entry)
            if entry.reply:
                self.replies += 1
                self.bytes += entry.size
            if self.replies > MAX_WAITING_REPLIES or self.bytes > MAX_WAITING_BYTES:
                self.drop(f"the client does not read: {self.replies} replies ({self.bytes} bytes) wait for it")
                return
        self.ready.set()

    def drop(self, reason: str) -> None:
        self.dropped = reason
        self.outbox.clear()
        self.frames = self.replies = self.bytes = 0
        self.ready.set()
        if self.send_task is not None and self.send_task is not asyncio.current_task():
            self.send_task.cancel()   # it may wait on a client that does not read
        log.warning("live session %s: a client is dropped: %s", self.session.id, reason)

    def deliver(self, item: Any) -> None:   # from the session thread: hello, frames, end
        try:
            self.loop.call_soon_threadsafe(self.offer, item)
        except RuntimeError:    # the loop is gone
            pass

    def reply(self, item: Any) -> None:     # from the session thread: the answer to a command
        try:
            self.loop.call_soon_threadsafe(self._answered, item)
        except RuntimeError:
            pass

    def _answered(self, item: Any) -> None:
        self.in_flight = max(0, self.in_flight - 1)
        self.offer(item)

    async def sender(self) -> None:
        while self.dropped is None:
            await self.ready.wait()
            self.ready.clear()
            while self.outbox and self.dropped is None:
                item = self.outbox.popleft()
                if item.frame is not None:
                    self.frames -= 1
                    text = item.frame.text()
                else:
                    if item.reply:
                        self.replies -= 1
                        self.bytes -= item.size
                    text = item.text
                try:
                    await asyncio.wait_for(self.ws.send_text(text), self.send_timeout_s)
                except asyncio.TimeoutError:
                    self.drop(f"the client took no message for {self.send_timeout_s:g} s")
                    return
                except (WebSocketDisconnect, OSError, RuntimeError):   # the client has gone
                    self.gone = True
                    return
                if item.end:
                    self.ended = True
                    return

    # -- in --------------------------------------------------------------------------------
    def handle(self, raw: Union[str, bytes]) -> None:
        message = None
        try:
            message = parse_message(raw)
            if isinstance(message, dict) and message.get("cmd") == "auth":   # already authorized (or no token)
                self.offer({"type": "ack", "cmd": "auth", "t": self.session.t})
                return
            if self.in_flight >= MAX_IN_FLIGHT:
                raise CommandError(["cmd"], f"cmd: {MAX_IN_FLIGHT} commands of this connection wait for the "
                                            "session already; read their replies first")
            self.in_flight += 1
            try:
                self.session.command(message, reply=self.reply)
            except BaseException:
                self.in_flight -= 1
                raise
        except CommandError as err:
            self.offer(err.to_dict(message.get("cmd") if isinstance(message, dict) else None))
        except Exception:   # a command must never take the connection down
            log.exception("live session %s: a command failed", self.session.id)
            self.offer(CommandError(["cmd"], "cmd: the command could not be applied").to_dict(None))

    async def run(self) -> None:
        token = self.session.subscribe(self.deliver)
        send_task = self.send_task = asyncio.create_task(self.sender())
        gone = False
        try:
            while self.dropped is None:
                receive = asyncio.create_task(_receive(self.ws))
                done, _ = await asyncio.wait({receive, send_task}, return_when=asyncio.FIRST_COMPLETED)
                if receive not in done:
                    receive.cancel()
                    break
                self.handle(receive.result())
            if send_task.done() and not send_task.cancelled() and send_task.exception() is not None:
                raise send_task.exception()
        except (WebSocketDisconnect, OSError, RuntimeError):
            gone = True
        finally:
            self.session.unsubscribe(token)
            send_task.cancel()
            if send_task.done() and not send_task.cancelled():
                send_task.exception()   # retrieved: never logged as "never retrieved"
        if gone or self.gone:
            return
        if self.dropped is not None:
            await _close(self.ws, WS_TOO_SLOW, "too slow: " + self.dropped)
        elif self.ended:
            await _close(self.ws, 1000, "the session ended")


async def serve(websocket: WebSocket, live: LiveManager, session_id: str, token_matches) -> None:
    """A ``WS /api/live/{id}`` connection from its handshake to its close."""
    settings = websocket.app.state.settings
    await websocket.accept()
    if not origin_allowed(websocket, settings):
        await _close(websocket, WS_FORBIDDEN_ORIGIN, "this page's origin may not follow live sessions "
                                                     "(SOCSIM_LIVE_ORIGINS)")
        return
    session = live.get(session_id)
    if session is None:
        await _close(websocket, WS_NOT_FOUND, "no such live session")
        return
    if not await authorized(websocket, settings, token_matches):
        return
    await Connection(websocket, session, settings.live_send_timeout_s).run()
