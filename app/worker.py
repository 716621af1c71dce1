"""Code that runs inside local worker processes (kept free of the service's imports, so that
unpickling a task in a fresh spawned worker loads only this and the runner)."""

from __future__ import annotations

import os
from typing import Any, Callable

WORKER_NICE = 10  # local workers yield the CPU to the API process

_niced = False


def niced(fn: Callable, item: Any) -> Any:
    """``fn(item)`` in a worker whose scheduling priority was lowered once."""
    global _niced
    if not _niced:
        try:
            os.nice(WORKER_NICE)
        except (AttributeError, OSError):
            pass
        _niced = True
    return fn(item)


def warm(pairs: list) -> int:
    """Load (or compile, once) the kernels of these (controller, detection) pairs."""
    from core.experiments import warm_kernels

    warm_kernels(tuple(p) for p in pairs)
    return len(pairs)
