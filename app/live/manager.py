"""The service's live sessions: creation within ``max_live_sessions``, lookup, shutdown."""

from __future__ import annotations

import threading
from typing import Optional

from app.live.session import LiveSession
from core.config import Scenario


class SessionLimit(Exception):
    def __init__(self, running: int, limit: int):
        self.running = running
        self.limit = limit
        super().__init__(f"{running} live sessions are running, the limit max_live_sessions = {limit} "
                         f"(SOCSIM_MAX_LIVE_SESSIONS); close one or try again later")


class LiveManager:
    """The service's live sessions, at most ``max_sessions`` at once."""

    def __init__(self, max_sessions: int, idle_s: float = 5.0, connect_grace_s: float = 30.0, fps: float = 20.0,
                 kernels=None):
        self.max_sessions = max_sessions
        self.kernels = kernels        # app.kernels.KernelWarmup: sessions wait for the kernels it compiles
        self.idle_s = idle_s
        self.connect_grace_s = connect_grace_s
        self.fps = fps
        self._sessions: dict[str, LiveSession] = {}
        self._lock = threading.Lock()

    def create(self, scenarios: list[Scenario], speed: Optional[float] = 10.0, paused: bool = False) -> LiveSession:
        """Start a session; :class:`SessionLimit` when ``max_sessions`` are running."""
        with self._lock:
            if len(self._sessions) >= self.max_sessions:
                raise SessionLimit(len(self._sessions), self.max_sessions)
            session = LiveSession(scenarios, speed=speed, paused=paused, fps=self.fps, idle_s=self.idle_s,
                                  connect_grace_s=self.connect_grace_s, on_end=self._ended, kernels=self.kernels)
            self._sessions[session.id] = session
        return session.start()

    def get(self, session_id: str) -> Optional[LiveSession]:
        with self._lock:
            return self._sessions.get(session_id)

    def _ended(self, session: LiveSession) -> None:
        with self._lock:
            if self._sessions.get(session.id) is session:
                del self._sessions[session.id]

    def __len__(self) -> int:
        with self._lock:
            return len(self._sessions)

    def ids(self) -> list[str]:
        with self._lock:
            return list(self._sessions)

    def stop(self) -> None:
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            session.stop()
