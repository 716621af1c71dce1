"""Fake warm-ups for the warm-up process (``SOCSIM_WARMUP_FUNCTION=tests.app.fake_warmup:gated``
or ``KernelWarmup(warm_fn=...)``): they report like :func:`app.warmup.warm` and compile nothing.

``gated`` reports "compiling" the first controller, its share done growing over
``FAKE_WARM_S`` seconds (never past 0.9), until the file named by ``SOCSIM_FAKE_WARM_GATE``
exists, then "ready"; ``failing`` raises; ``dying`` kills its own process without a last word.
"""

from __future__ import annotations

import os
import signal
import time

FAKE_WARM_S = 30.0
GATE_ENV = "SOCSIM_FAKE_WARM_GATE"


def compiling(names, t: float) -> dict:
    eta = max(1.0, FAKE_WARM_S - t)
    done = round(min(0.9, t / FAKE_WARM_S), 3)
    return {"state": "compiling", "controller": names[0], "detection": "rvd", "done": done, "eta_s": round(eta),
            "ready": [], "pending": {name: {"detections": ["rvd", "vsn"], "done": done, "eta_s": round(eta) + 10 * k}
                                     for k, name in enumerate(names)}}


def gated(names, parallel=False, on_progress=None, interval_s=0.5, **_):
    gate = os.environ.get(GATE_ENV)
    start = time.monotonic()
    while gate is None or not os.path.exists(gate):
        on_progress(compiling(names, time.monotonic() - start))
        time.sleep(min(interval_s, 0.2))
        if time.monotonic() - start > 300:
            raise TimeoutError("the test never opened the gate")
    final = {"state": "ready", "compiled": [], "seconds": round(time.monotonic() - start, 2), "done": 1.0,
             "eta_s": 0, "ready": list(names), "pending": {}}
    on_progress(final)
    return final


def failing(names, parallel=False, on_progress=None, **_):
    on_progress(compiling(names, 0.0))
    raise RuntimeError("no compiler on this machine")


def dying(names, parallel=False, on_progress=None, **_):
    on_progress(compiling(names, 0.0))
    time.sleep(0.2)
    os.kill(os.getpid(), signal.SIGKILL)
