"""The viser view's pure parts: the shared live defaults, the decision glyph families and their
bar values (as static/js/glyphs.js draws them), the signal heads per movement and their states
(as static/js/heads.js), a "nice" scale and the camera's projection."""

from __future__ import annotations

import math

import numpy as np

from app.resources import FALLBACK, LIVE_DEFAULTS, live_defaults  # noqa: F401  (checkout or wheel: app/resources.py)
from app.settings import Settings
from core.config import Scenario
from core.network.drawing import signal_heads

FOV = math.radians(40.0)
ELEVATION = math.radians(60.0)    # the camera's angle above the ground
ASPECT, FREE_X = 1.2, (-0.92, 0.92)  # the scene's part of a 1400 × 900 screen beside the docked panel; x range used
FAMILIES = {"fixed": "none", "maxpressure": "pressure", "sotl": "counter", "soc": "number"}   # else "interval"
FAMILY_TEXT = {
    "interval": ("cost interval C(α), from its low to its high end", "veh·s"),
    "number": ("cost C(α) of eq. 12", "veh·s"),
    "pressure": ("pressure (vehicles upstream − downstream): up positive, down negative", "veh"),
    "counter": ("counter κ of the red signal (vehicle-seconds approaching)", "veh·s"),
    "none": ("nothing: a fixed cycle decides nothing", ""),
}


def default_scenario(settings: Settings) -> Scenario:
    values = dict(live_defaults().get("scenario", {}))
    if "grid" in values:
        values["grid"] = tuple(min(int(n), settings.max_grid) for n in values["grid"])
    values["duration_s"] = min(int(values.get("duration_s", 10800)), settings.max_duration_s)
    return Scenario(**values)


def family(controller: str) -> str:
    return FAMILIES.get(controller, "interval")


def nice_ceil(x: float) -> float:
    """The smallest of 1, 2, 2.5, 5 × 10^k at least ``x``."""
    if not x > 0:
        return 1.0
    k = 10.0 ** math.floor(math.log10(x))
    return next(m * k for m in (1, 2, 2.5, 5, 10) if m * k >= x - 1e-9)


def bar_values(fam: str, lo: np.ndarray, hi: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
    """[intersection × action] from / to of each bar in the family's own units (as the dashboard)."""
    if fam in ("pressure", "counter"):
        v = -(lo + hi) / 2
        return np.zeros_like(v), v
    if fam == "number":
        return np.zeros_like(lo), (lo + hi) / 2
    return np.maximum(lo, 0), np.maximum(hi, 0)


def movement_heads(net) -> dict:
    """The signal heads of a network (:func:`core.network.drawing.signal_heads`, as the dashboard
    draws them): ``intersection``, ``movement`` and ``xy``, the head's centre in cells (x east, y
    south), beside its approach's stop line on the right of travel, from the road outwards left
    turn, straight, right turn, one cell apart."""
    heads = signal_heads(net)
    xy = net.cell_xy[heads["cell"]] + 0.5 + heads["outward"] * (1 + heads["rank"][:, None])
    return {"intersection": heads["intersection"], "movement": heads["movement"], "xy": xy}


def held_text(held_until) -> str:
    """The intersections in a minimum green, as the viser view lists them: ``3 → t = 125 s, …``."""
    if held_until is None:
        return "–"
    held = [(i, int(t)) for i, t in enumerate(np.asarray(held_until)) if t >= 0]
    if not held:
        return "none"
    return ", ".join(f"{i} → t = {t} s" for i, t in held[:8]) + (f", … ({len(held)} in all)" if len(held) > 8 else "")


def head_states(stage_mv: np.ndarray, heads: dict, action: np.ndarray, setup: np.ndarray) -> np.ndarray:
    """Each head's state now: 0 green (its intersection's current stage shows its movement
    green), 1 setup time (all red), 2 red."""
    i = heads["intersection"]
    green = np.asarray(stage_mv, bool)[i, np.asarray(action, np.int64)[i], heads["movement"]]
    return np.where(np.asarray(setup)[i] > 0, 1, np.where(green, 0, 2))


def project(points: np.ndarray, position, look_at, fov: float, aspect: float) -> tuple[np.ndarray, np.ndarray]:
    """Normalised screen coordinates (−1 … 1, y up) of scene points for a camera (z up)."""
    position, look_at = np.asarray(position, np.float64), np.asarray(look_at, np.float64)
    f = (look_at - position) / np.linalg.norm(look_at - position)
    r = np.cross(f, [0.0, 0.0, 1.0])
    r /= np.linalg.norm(r)
    u = np.cross(r, f)
    v = np.asarray(points, np.float64) - position
    depth = v @ f
    t = math.tan(fov / 2)
    return (v @ r) / depth / (t * aspect), (v @ u) / depth / t


def box_mesh():
    """A unit box standing on z = 0, centred on x and y (scaled per instance)."""
    v = np.array([[x, y, z] for x in (-0.5, 0.5) for y in (-0.5, 0.5) for z in (0.0, 1.0)], np.float32)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                  [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.uint32)
    return v, f
