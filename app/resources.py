"""Where the service's data files are, in a checkout and in an installed wheel.

The dashboard lives in the repository's top-level folder ``static/`` (beside ``app/``); a wheel
ships the same files as the package data ``app/static`` (pyproject.toml maps the package
``app.static`` to ``static/``). :func:`static_dir` finds whichever of the two exists, so the
service, the viser view and the command line read the same files from a checkout, an editable
install or a wheel installed anywhere. (The Alembic migrations are inside ``app/`` already,
``app/db.py``.)
"""

from __future__ import annotations

import json
from pathlib import Path

_APP = Path(__file__).resolve().parent

STATIC_CANDIDATES = (_APP / "static", _APP.parent / "static")
"""An installed wheel's ``app/static``, then the checkout's ``static/`` beside ``app/``."""


def static_dir() -> Path:
    """The dashboard's folder: the first of :data:`STATIC_CANDIDATES` holding its ``index.html``
    (the checkout's path where none does, so that an error names the expected place)."""
    for candidate in STATIC_CANDIDATES:
        if (candidate / "index.html").is_file():
            return candidate
    return STATIC_CANDIDATES[-1]


def require_static_dir() -> Path:
    """:func:`static_dir`, or an error naming every place looked at."""
    path = static_dir()
    if not (path / "index.html").is_file():
        raise RuntimeError("the dashboard's files are missing: no index.html in "
                           + " nor in ".join(str(c) for c in STATIC_CANDIDATES)
                           + " (a wheel ships them as app/static; reinstall socsim, or run from a checkout)")
    return path


LIVE_DEFAULTS = static_dir() / "live-defaults.json"
"""The default live scenario, shared by the dashboard and the viser view."""

FALLBACK = {"grid": [4, 4], "q": 300, "slow_fraction": 0.2, "controller": "soc2m", "detection": "rvd",
            "duration_s": 10800}
"""The file's scenario, for a damaged installation without it; a test keeps the two equal."""


def live_defaults() -> dict:
    """The default live scenario the dashboard starts with (static/live-defaults.json)."""
    try:
        return json.loads(LIVE_DEFAULTS.read_text())
    except (OSError, ValueError):
        return {"scenario": dict(FALLBACK)}


def default_controller() -> str:
    """The controller of the dashboard's default scenario (``soc2m``)."""
    return str(live_defaults().get("scenario", {}).get("controller", FALLBACK["controller"]))
