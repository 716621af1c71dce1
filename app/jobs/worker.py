"""Code that runs inside local worker processes (kept free of the service's imports, so that
unpickling a task in a fresh spawned worker loads only this and the runner)."""

from __future__ import annotations

import os
import signal
import sys
import threading
import time
from typing import Any, Callable

WORKER_NICE = 19
PARENT_POLL_S = 0.5      # how often a worker looks whether its server is still there
PR_SET_PDEATHSIG = 1     # linux/prctl.h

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
    background priority, and end with the server, whatever ends it (SIGKILL included):

    - on Linux the kernel kills the worker (``PR_SET_PDEATHSIG``) when the thread of the server
      that started it ends, which a SIGKILL of the server does; the job's thread that owns the
      pool outlives its workers, so nothing else ends them that way;
    - everywhere, a watcher thread ends the worker once its parent is no longer ``parent_pid``
      (it was re-parented: the server died), also between two chunks of a run.
    """
    signal.signal(signal.SIGINT, signal.SIG_IGN)
    lower_priority()
    if sys.platform.startswith("linux"):
        try:
            import ctypes

            ctypes.CDLL(None, use_errno=True).prctl(PR_SET_PDEATHSIG, signal.SIGKILL, 0, 0, 0)
        except (OSError, AttributeError):
            pass
    if os.getppid() != parent_pid:   # the server died before the signal was armed
        os._exit(1)
    threading.Thread(target=_watch_parent, args=(parent_pid,), name="socsim-parent-watch", daemon=True).start()


def _watch_parent(parent_pid: int) -> None:
    while True:
        time.sleep(PARENT_POLL_S)
        if os.getppid() != parent_pid:
            os._exit(1)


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
