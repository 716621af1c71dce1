"""The kernels' warm-up in the web service: compiled ahead, in a process of their own, at start-up.

A controller's first run on a machine compiles its kernels: minutes for the predictive agents.
:class:`KernelWarmup` runs :func:`app.warmup.warm` in a *spawned* process (never forked: numba's
thread pool is started in this one, :mod:`core.jit`) at background priority, when the service
starts (``SOCSIM_WARMUP``: ``all`` controllers, the dashboard's default first; ``default``: that
one only; ``off``), so the event loop and the requests never wait for a compile. The child sends
its progress states (:class:`app.warmup.Progress`) through a pipe; a thread here reads them, and
:meth:`KernelWarmup.state` is what ``/api/health`` reports under ``kernels``:

* ``compiling`` — ``controller`` / ``detection`` compiled now, ``done`` (share of the whole
  warm-up), ``eta_s``, ``pending`` (per controller still to compile: ``eta_s`` until it is ready,
  ``done``, its ``detections`` left);
* ``ready`` — everything the warm-up was asked for is compiled;
* ``failed`` — the warm-up raised (``reason``: the error) or its process died (``reason``: how);
* ``off`` — no warm-up in this server.

``ready`` lists the controllers whose every step is warm (:func:`app.warmup.is_warm`), as the
warm-up reports them for the controllers it covers. A live session or a job whose kernels the
warm-up is still compiling waits for them (:meth:`KernelWarmup.waiting_for` says for what and
how long) instead of compiling the same kernels beside it on the same cores.
"""

from __future__ import annotations

import importlib
import logging
import multiprocessing
import os
import threading
import time
from typing import Callable, Iterable, Optional, Union

log = logging.getLogger("socsim.kernels")

CHILD_NICE = 10          # below the API process (nice 0), above the job workers (19)
INTERVAL_S = 1.0         # how often the child reports its progress
LOCAL_TTL_S = 2.0        # how long a look at the cache's markers is reused
MODES = ("all", "default", "off")
PREFIX = "Preparing the simulator for first use"


def default_controller() -> str:
    """The dashboard's default controller (``static/live-defaults.json``)."""
    from app.live.viser_scene import live_defaults
    from app.warmup import DEFAULT_FIRST

    return str(live_defaults().get("scenario", {}).get("controller", DEFAULT_FIRST))


def resolve(name: str) -> Callable:
    """``module:function`` (or ``module.function``) as the function it names."""
    module, _, attr = name.partition(":") if ":" in name else name.rpartition(".")
    return getattr(importlib.import_module(module), attr)


def _child(conn, names: list, warm_fn: Union[str, Callable, None], parallel: bool, parent_pid: int,
           interval_s: float) -> None:
    """The warm-up process: ``warm_fn(names, parallel=…, on_progress=…)``, every state sent to the
    server; an exception becomes ``{"state": "failed", "reason": …}``."""
    import signal

    from app.lab.executors import end_with_parent

    signal.signal(signal.SIGINT, signal.SIG_IGN)   # Ctrl-C is the server's to handle: it stops this process
    end_with_parent(parent_pid)
    try:
        os.nice(CHILD_NICE - os.nice(0))
    except (AttributeError, OSError):
        pass
    lock = threading.Lock()
    last: dict = {}

    def send(state: dict) -> None:
        with lock:   # the ticker thread and the caller both report
            try:
                conn.send(dict(state))
            except OSError:   # the server has stopped listening (it is stopping): end quietly
                os._exit(0)
            last["state"] = state.get("state")

    try:
        if warm_fn is None:
            from app.warmup import warm as fn
        else:
            fn = resolve(warm_fn) if isinstance(warm_fn, str) else warm_fn
        final = fn(names, parallel=parallel, on_progress=send, interval_s=interval_s)
        if last.get("state") not in ("ready", "failed"):   # returned without its last word: it is done
            send(final if isinstance(final, dict) and final.get("state") == "ready" else {"state": "ready"})
    except BaseException as err:   # noqa: BLE001 — reported, then the process ends
        send({"state": "failed", "reason": f"{type(err).__name__}: {err}"})
    finally:
        conn.close()


class KernelWarmup:
    """The warm-up of one server: its process, its reader thread, its state.

    ``mode``: ``all``, ``default`` or ``off``; ``controllers`` overrides what ``mode`` picks;
    ``warm_fn``: what the child runs instead of :func:`app.warmup.warm` (a ``module:function``
    name or a picklable function; tests), which then alone says what is ready among the
    controllers it covers (the cache's markers are not read for them)."""

    def __init__(self, mode: str = "all", controllers: Optional[Iterable[str]] = None,
                 warm_fn: Union[str, Callable, None] = None, parallel: bool = False,
                 interval_s: float = INTERVAL_S):
        if mode not in MODES:
            raise ValueError(f"warmup: one of {', '.join(MODES)} (got {mode!r})")
        from app.warmup import all_controllers

        self.mode = mode
        self.warm_fn = warm_fn
        self.parallel = parallel
        self.interval_s = interval_s
        self.every = all_controllers(default_controller())
        if controllers is not None:
            self.covered = list(controllers)
        else:
            self.covered = [] if mode == "off" else self.every if mode == "all" else self.every[:1]
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._thread: Optional[threading.Thread] = None
        self._proc = None
        self._local: tuple[float, set] = (-1e9, set())
        self._state: dict = {"state": "off"} if not self.covered else {
            "state": "compiling", "controller": self.covered[0], "detection": None, "done": 0.0, "eta_s": None}
        # per covered controller, the detections whose kernels the warm-up has still to compile
        # (kept after a failure: what it did not compile); with a fake warm function, all of them
        self._todo: dict[str, set] = {c: set(self._detections(c, None if warm_fn is None else False))
                                      for c in self.covered}
        self._pending: dict = {c: {"detections": sorted(d), "eta_s": None, "done": 0.0}
                               for c, d in self._todo.items() if d}   # what health shows: with the estimates
        self.updated = threading.Condition(self._lock)

    # -- lifecycle -------------------------------------------------------------------------
    def start(self) -> "KernelWarmup":
        """Start the warm-up process (nothing to do: ``ready`` at once, no process)."""
        if not self.covered:
            return self
        if not self._pending:
            self._set({"state": "ready", "done": 1.0, "eta_s": 0})
            return self
        self._thread = threading.Thread(target=self._watch, name="socsim-kernels", daemon=True)
        self._thread.start()
        return self

    def stop(self, timeout: float = 5.0) -> None:
        """End the warm-up process (the server stops); a warm-up cut short is compiled next time."""
        self._stop.set()
        proc = self._proc
        if proc is not None and proc.is_alive():
            proc.terminate()
        if self._thread is not None:
            self._thread.join(timeout)
        if proc is not None and proc.is_alive():
            proc.kill()

    @property
    def pid(self) -> Optional[int]:
        return None if self._proc is None else self._proc.pid

    def _watch(self) -> None:
        """The reader thread: starts the child (so that the kernel's parent-death signal, tied to
        the thread that started it, fires only when the server goes), reads its states until it
        ends, and reports a child that died without a last word as failed."""
        ctx = multiprocessing.get_context("spawn")
        recv, send = ctx.Pipe(duplex=False)
        proc = ctx.Process(target=_child, name="socsim-warmup", daemon=True,
                           args=(send, list(self.covered), self.warm_fn, self.parallel, os.getpid(), self.interval_s))
        try:
            proc.start()
        except Exception as err:   # noqa: BLE001 — no process, no warm-up: the server goes on
            self._set({"state": "failed", "reason": f"the warm-up process did not start: {err}"})
            return
        self._proc = proc
        send.close()   # the child holds the other end: EOF here once it has gone
        log.info("compiling the kernels ahead (pid %s): %s", proc.pid, ", ".join(self.covered))
        final = False
        try:
            while not self._stop.is_set():
                try:
                    if not recv.poll(0.5):
                        if proc.exitcode is not None and not recv.poll(0):
                            break
                        continue
                    message = recv.recv()
                except (EOFError, OSError):
                    break
                if isinstance(message, dict):
                    self._set(message)
                    final = message.get("state") in ("ready", "failed")
        finally:
            recv.close()
        if self._stop.is_set() and proc.is_alive():
            proc.terminate()   # stopped while (or before) the process came up
        proc.join(5)
        if self._stop.is_set():
            return
        if not final:
            code = proc.exitcode
            how = f"killed by signal {-code}" if code is not None and code < 0 else f"exit code {code}"
            self._set({"state": "failed", "reason": f"the warm-up process ended unexpectedly ({how})"})
        elif self._state.get("state") == "ready":
            log.info("kernels ready: %s", ", ".join(self.covered))

    # -- the state -------------------------------------------------------------------------
    def _set(self, message: dict) -> None:
        state = message.get("state")
        if state not in ("compiling", "ready", "failed"):
            return
        with self._lock:
            if state == "failed":
                self._state = {"state": "failed", "reason": str(message.get("reason") or "unknown")}
                self._pending = {}
                log.error("the kernels' warm-up failed: %s", self._state["reason"])
            elif state == "ready":
                self._todo = {c: set() for c in self.covered}
                self._pending = {}
                self._state = {"state": "ready", "controller": None, "detection": None, "done": 1.0, "eta_s": 0}
            else:
                if isinstance(message.get("pending"), dict):   # the whole list: one missing from it is compiled
                    pending = {c: _entry(v) for c, v in message["pending"].items() if c in self.covered}
                    self._todo = {c: set(pending[c].get("detections") or self._todo[c]) if c in pending else set()
                                  for c in self.covered}
                    self._pending = pending
                for c in message.get("ready", ()):
                    if c in self._todo:
                        self._todo[c] = set()
                        self._pending.pop(c, None)
                self._state = {k: message.get(k) for k in ("state", "controller", "detection")}
                self._state.update(done=_share(message.get("done")), eta_s=_seconds(message.get("eta_s")))
            self.updated.notify_all()

    def state(self) -> dict:
        """The ``kernels`` object of ``/api/health``."""
        with self._lock:
            out = {"state": "off", "controller": None, "detection": None, "done": None, "eta_s": None,
                   "reason": None, **self._state}
            ready = {c for c, todo in self._todo.items() if not todo}
            pending = {c: dict(v) for c, v in self._pending.items()}
        out["ready"] = [c for c in self.every if c in ready or (c not in self.covered and c in self._local_ready())]
        out["pending"] = pending
        return out

    def waiting_for(self, pairs: Iterable[tuple[str, str]]) -> Optional[dict]:
        """What a run of these (controller, detection) pairs waits for: the warm-up's state for the
        first of them it still has to compile (``controller``: that one, ``compiling``: the one
        compiled now, ``done`` and ``eta_s`` until it is ready, ``message``), or None when it
        compiles none of them (done, failed, off, or not covered)."""
        with self._lock:
            if self._state.get("state") != "compiling":
                return None
            for controller, detection in pairs:
                if detection in self._todo.get(controller, ()):
                    entry = self._pending.get(controller, {})
                    now = self._state.get("controller")
                    return {"state": "compiling", "controller": controller, "compiling": now,
                            "done": entry.get("done"), "eta_s": entry.get("eta_s"),
                            "message": message(controller, now, entry.get("eta_s"))}
        return None

    def compiles_first(self, pairs: Iterable[tuple[str, str]]) -> Optional[dict]:
        """The status of a run of these (controller, detection) pairs that will compile its own
        kernels first: controllers not known to be compiled on this machine that the warm-up does
        not compile (it failed, or does not cover them); None when there is none, and always with
        the warm-up ``off``."""
        if self.mode == "off":
            return None
        pairs = list(pairs)
        with self._lock:
            failed = self._state.get("state") == "failed"
            todo = {c: set(d) for c, d in self._todo.items()}
        local = self._local_ready()
        own = sorted({c for c, d in pairs if (c in todo and failed and d in todo[c])
                      or (c not in todo and c not in local)})
        if not own:
            return None
        return {"state": "compiling", "controller": own[0], "controllers": own, "compiling": own[0], "done": None,
                "eta_s": None, "message": f"{PREFIX}: compiling {', '.join(own)} (a minute or more, once)"}

    def wait(self, pairs: Iterable[tuple[str, str]], timeout: Optional[float] = None,
             stop: Optional[Callable[[], bool]] = None) -> bool:
        """Block until the warm-up compiles none of ``pairs`` any more; False on timeout or ``stop()``."""
        pairs = list(pairs)
        deadline = None if timeout is None else time.monotonic() + timeout
        while self.waiting_for(pairs) is not None:
            if (stop is not None and stop()) or (deadline is not None and time.monotonic() >= deadline):
                return False
            with self._lock:
                self.updated.wait(0.25)
        return True

    # -- this machine's cache, for the controllers no warm-up covers --------------------------
    def _detections(self, controller: str, warm: Optional[bool] = None) -> list[str]:
        """The detections of ``controller``'s steps: those not warm on this machine (``warm``
        None), or all (False)."""
        from app.warmup import is_warm, steps_for

        return [s.detection for s in steps_for([controller], self.parallel) if warm is False or not is_warm(s)]

    @staticmethod
    def _warm_locally(names: Iterable[str]) -> set:
        from app.warmup import is_warm, steps_for

        return {n for n in names if all(is_warm(s) for s in steps_for([n]))}

    def _local_ready(self) -> set:
        at, ready = self._local
        if time.monotonic() - at > LOCAL_TTL_S:
            ready = self._warm_locally(c for c in self.every if c not in self.covered)
            self._local = (time.monotonic(), ready)
        return ready


def _share(value) -> Optional[float]:
    return min(max(float(value), 0.0), 1.0) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _seconds(value) -> Optional[float]:
    return max(value, 0) if isinstance(value, (int, float)) and not isinstance(value, bool) else None


def _entry(value) -> dict:
    """A ``pending`` entry of the child's, as health shows it (whatever the warm function sent)."""
    value = value if isinstance(value, dict) else {}
    detections = value.get("detections")
    return {"detections": [str(d) for d in detections] if isinstance(detections, list) else [],
            "eta_s": _seconds(value.get("eta_s")), "done": _share(value.get("done"))}


def message(controller: str, compiling: Optional[str], eta_s: Optional[float]) -> str:
    """"Preparing the simulator for first use: compiling soc2m (about 40 s left)"."""
    what = controller if compiling in (None, controller) else f"{compiling}, then {controller}"
    left = f" (about {round(eta_s)} s left)" if isinstance(eta_s, (int, float)) else ""
    return f"{PREFIX}: compiling {what}{left}"
