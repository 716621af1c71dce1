"""Code that runs inside local worker processes (kept free of the service's imports, so that
unpickling a task in a fresh spawned worker loads only this and the runner)."""

from __future__ import annotations

import os
from typing import Any, Callable

WORKER_NICE = 19  # where SCHED_IDLE is not available

_lowered = False


def lower_priority() -> None:
    """Make this process a background one: Linux's SCHED_IDLE (it runs only on CPU time no
    normal process wants, so the API answers promptly while every core simulates), else the
    lowest nice level. Throughput is unchanged on a machine with nothing else to do."""
    global _lowered
    if _lowered:
        return
    _lowered = True
    try:
        os.sched_setscheduler(0, os.SCHED_IDLE, os.sched_param(0))
        return
    except (AttributeError, OSError):
        pass
    try:
        os.nice(WORKER_NICE)
    except (AttributeError, OSError):
        pass


def niced(fn: Callable, item: Any) -> Any:
    """``fn(item)`` in a worker whose scheduling priority was lowered (once)."""
    lower_priority()
    return fn(item)


def warm(pairs: list) -> int:
    """Load (or compile, once) the kernels of these (controller, detection) pairs."""
    from core.experiments import warm_kernels

    lower_priority()
    warm_kernels(tuple(p) for p in pairs)
    return len(pairs)
