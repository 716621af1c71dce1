"""The catalogue: health, the controllers and their parameters, the scenario schema (from
``core.config.LIMITS`` / ``CHOICES``)."""

from __future__ import annotations

import core
from core.config import CHOICES, LIMITS, Scenario
from core.readings import FIELD_DEFAULTS
from core.controllers import registry
from core.run import json_plain


OFF = {"state": "off", "controller": None, "detection": None, "done": None, "eta_s": None, "reason": None,
       "ready": [], "pending": {}}


def health(kernels=None) -> dict:
    """Status, version and the kernels' state (:meth:`app.kernels.KernelWarmup.state`; ``off``
    when the app has no warm-up)."""
    return {"status": "ok", "version": core.__version__, "kernels": kernels.state() if kernels is not None else OFF}


def controllers() -> list[dict]:
    return registry.describe_all()


def scenario_schema(settings=None) -> dict:
    """Every scenario field with its default (the paper's network's) and, for numbers, its
    inclusive range, for a reading the defaults rule decides its default beyond the paper's
    network (``physical``); with ``settings``, the service's own tighter limits under ``service``."""
    defaults = Scenario().to_dict()
    fields = []
    for name, default in defaults.items():
        entry = {"name": name, "default": json_plain(default)}
        if name in LIMITS:
            lo, hi, unit = LIMITS[name]
            entry.update(minimum=lo, maximum=hi, unit=unit)
        if name in CHOICES:
            entry["choices"] = list(CHOICES[name])
        if name in FIELD_DEFAULTS:   # the default beyond the paper's network (core/readings.py)
            entry["physical"] = FIELD_DEFAULTS[name][1]
        if name == "controller":
            entry["choices"] = registry.names()
        fields.append(entry)
    out = {"fields": fields}
    if settings is not None:
        out["service"] = {"max_grid": settings.max_grid, "max_duration_s": settings.max_duration_s,
                          "max_runs_per_job": settings.max_runs_per_job}
    return out
