"""Live sessions: a running simulation streamed to browsers and to the viser view.

- :mod:`app.live.frames` — the wire format, written once (the ``hello`` and ``frame`` fields,
  their encoding; docs/api.md, "Live sessions", shows the same tables);
- :mod:`app.live.commands` — client commands: parsing, validation, limits;
- :mod:`app.live.run` — one simulation of a session, read through ``Simulation``'s API;
- :mod:`app.live.session` — a session's simulation(s), subscribers and thread;
- :mod:`app.live.manager` — the service's sessions within ``max_live_sessions``;
- :mod:`app.live.viser_view` — the 3-D view (imported on its own: it needs viser).
"""

from app.live.commands import CommandError, parse_speed
from app.live.frames import Frame
from app.live.manager import LiveManager, SessionLimit
from app.live.run import LiveRun
from app.live.session import LiveSession

__all__ = ["CommandError", "Frame", "LiveManager", "LiveRun", "LiveSession", "SessionLimit", "parse_speed"]
