"""Code that runs inside local worker processes (kept free of the service's imports, so that
unpickling a task in a fresh spawned worker loads only this and the runner)."""

from __future__ import annotations

import os
import signal
from typing import Any, Callable

from app.lab.executors import end_with_parent

WORKER_NICE = 19

_lowered = False


def lower_priority() -> None:
    """Make this process a background one: the lowest nice level, so that the API process
    (nice 0) gets the CPU the moment it needs it while every core simulates. Not Linux's
    SCHED_IDLE: an idle-class worker gets no CPU at all while any normal process is busy, and
    a job then stalls indefinitely on a shared machine (seen here: no run finished in 120 s
    beside another CPU-bound program). Throughput is unchanged on a machine with nothing
    else to do."""
    global _lowered
    if _lowered:
        return
    _lowered = True
    try:
        os.nice(WORKER_NICE - os.nice(0))
    except (AttributeError, OSError):
        pass


def init_worker(parent_pid: int) -> None:
    """A pool worker's initializer: ignore Ctrl-C (the server decides what stops), run at
    background priority, and end with the server, whatever ends it (SIGKILL included;
    :func:`app.lab.executors.end_with_parent`). The job's thread that owns the pool outlives its
    workers, so the kernel's parent-death signal fires only when the server dies."""
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    lower_priority()
    end_with_parent(parent_pid)


def niced(fn: Callable, item: Any) -> Any:
    """``fn(item)`` in a worker whose scheduling priority was lowered (once)."""
    lower_priority()
    return fn(item)


def warm(pairs: list) -> int:
    """Load (or compile, once) the kernels of these (controller, detection) pairs."""
    from core.run import warm_kernels

    lower_priority()
    warm_kernels(tuple(p) for p in pairs)
    return len(pairs)
