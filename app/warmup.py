"""Compiling ahead of time: which kernels a first run needs, whether this machine has them, and a
warm-up that compiles them with progress a user can see.

A controller's first run in a process whose kernel cache (:mod:`core.kernel_cache`) lacks its
kernels compiles them first: tens of seconds to minutes. :func:`warm` compiles them ahead (a
run of :data:`WARM_SECONDS` on a small grid per :class:`Step`) and reports, through a callback,
which controller it compiles, the share done and an estimate of the time left; :func:`is_warm`
tells, from a marker file the warm-up (or any finished run, :func:`mark_warm`) leaves in the
keyed cache folder, whether a step's kernels are already on this machine, so the CLI says
"compiling" only when it will.

The progress is time-weighted: each step's expected compile seconds (:data:`EXPECTED_COMPILE_S`,
measured by ``bench/bench_compile.py``) are scaled by how long this machine took for the steps
already done, so the time left is this machine's estimate, not the machine the table was
measured on (:class:`Progress`). The web service runs :func:`warm` in a process of its own at
start-up and reports its state in ``/api/health`` (:mod:`app.kernels`).

It lives in ``app`` (it runs a progress thread; ``core`` stays single-threaded Python around its kernels).
"""

from __future__ import annotations

import json
import threading
import time
from dataclasses import dataclass
from typing import Callable, Iterable, Optional

from core import kernel_cache

WARM_SECONDS = 2

EXPECTED_COMPILE_S = {
    # own compile seconds a controller adds to a cold process that compiled the ones above it,
    # RVD and VSN, serial (bench/bench_compile.py, bench/results/latest-compile.json, on a quiet
    # 2-core machine; SOC_2 shares SOC_2M's kernels); a missing name weighs DEFAULT_COMPILE_S
    "soc2m": 35.0, "socm": 20.0, "soc2": 1.0, "soc": 12.0, "sotl": 10.0, "maxpressure": 10.0, "fixed": 4.0,
}
DEFAULT_COMPILE_S = 20.0
SHARED_COMPILE_S = 25.0
"""The engine's and the network's kernels, compiled by whichever controller comes first."""

SCALE_RANGE = (0.2, 5.0)
"""How far this machine's measured pace may scale the table: a step that only loaded kernels
another process had cached says little about the next one's compile."""

OVERRUN_LEFT = 0.15
"""A step past its estimate is given this share of its time so far still to go."""

CREEP_S = 120.0
"""While a step runs past its estimate, the share shown creeps on: a still bar looks dead."""

DEFAULT_FIRST = "soc2m"
"""The dashboard's default controller (static/live-defaults.json): the warm-up compiles it first."""


@dataclass(frozen=True)
class Step:
    """One warm-up run: a controller under a detection, serial or with threads."""

    controller: str
    detection: str = "rvd"
    parallel: bool = False

    @property
    def tag(self) -> str:
        return f"{self.controller}-{self.detection}-{'parallel' if self.parallel else 'serial'}"


def steps_for(controllers: Iterable[str], parallel: bool = False, detections: Optional[Iterable[str]] = None
              ) -> list[Step]:
    """The warm-up steps of ``controllers``: each detection it uses (RVD and VSN for the agents that
    read detection, RVD alone for the others), serial, and with ``parallel`` the threaded variant too."""
    from core.controllers import registry

    out = []
    for name in controllers:
        cls = registry.get(name)
        dets = list(detections) if detections is not None else (["rvd", "vsn"] if cls.uses_detection else ["rvd"])
        for det in dets:
            out.append(Step(name, det, False))
            if parallel:
                out.append(Step(name, det, True))
    return out


def all_controllers(first: str = DEFAULT_FIRST) -> list[str]:
    """Every registered controller, ``first`` first."""
    from core.controllers import registry

    names = registry.names()
    return ([first] if first in names else []) + [n for n in names if n != first]


def _marker(step: Step):
    if kernel_cache.CACHE_DIR is None:
        return None
    return kernel_cache.CACHE_DIR / "warm" / f"{step.tag}.json"


def is_warm(step: Step) -> bool:
    """Whether this machine's kernel cache holds ``step``'s kernels (a warm-up or a run left its marker)."""
    marker = _marker(step)
    return marker is not None and marker.exists()


def mark_warm(step: Step, seconds: float) -> None:
    """Leave ``step``'s marker: its kernels are in the cache (``seconds``: what it took)."""
    marker = _marker(step)
    if marker is None:
        return
    try:
        marker.parent.mkdir(parents=True, exist_ok=True)
        marker.write_text(json.dumps({"step": step.tag, "seconds": round(seconds, 2), "at": time.time()}))
    except OSError:
        pass


def expected_s(step: Step, first: bool) -> float:
    """The table's compile seconds for ``step`` (the shared kernels on the first one compiled)."""
    base = EXPECTED_COMPILE_S.get(step.controller, DEFAULT_COMPILE_S)
    if step.detection == "vsn":
        base *= 0.3  # the VSN branch of the observation: most kernels are shared with RVD
    if step.parallel:
        base *= 0.5
    return base + (SHARED_COMPILE_S if first else 0.0)


class Progress:
    """The state of a warm-up, as reported to the callback (and by ``/api/health``).

    Times are predicted from the table's seconds per step (:func:`expected_s`), scaled by how
    much slower or faster this machine compiled the steps already done (and by the step running
    now, once it runs past its estimate: :data:`OVERRUN_LEFT` of its time is then still to go, and
    the next steps are as much slower than the table); the share done is the
    time spent over the time spent plus the time left, never less than it was (a bar that goes
    back looks broken; one that stands still looks dead: :meth:`_forward`). ``pending`` says, per controller not compiled yet, how long until all of its
    steps are (``eta_s``), which of its detections are still to do, and the share of that wait
    done: what a user waiting for one controller wants to see, however many come before it."""

    def __init__(self, todo: list[Step], names: Iterable[str] = ()):
        self.todo = todo
        self.names = list(dict.fromkeys([*names, *(s.controller for s in todo)]))
        self.weights = [expected_s(s, i == 0) for i, s in enumerate(todo)]
        self.step = 0
        self.actual_done = 0.0
        self._shown: dict = {}   # the shares reported so far: a progress bar never goes back
        self.start = time.perf_counter()
        self.step_start = self.start

    def next_step(self, i: int) -> None:
        if i > 0:
            self.actual_done += time.perf_counter() - self.step_start
        self.step = i
        self.step_start = time.perf_counter()

    def ready(self, upto: Optional[int] = None) -> list[str]:
        """The controllers none of whose steps from ``upto`` (default: the current one) on is to do."""
        left = {s.controller for s in self.todo[self.step if upto is None else upto:]}
        return [n for n in self.names if n not in left]

    def state(self) -> dict:
        now = time.perf_counter()
        elapsed = now - self.start
        if not self.todo:
            return {"state": "compiling", "controller": None, "detection": None, "done": 1.0,
                    "elapsed_s": round(elapsed, 1), "eta_s": 0, "steps_done": 0, "steps": 0,
                    "ready": self.ready(), "pending": {}}
        done_expected = sum(self.weights[:self.step])
        scale = self.actual_done / done_expected if done_expected > 0 and self.actual_done > 0 else 1.0
        raw = self.weights[self.step]
        in_step = now - self.step_start
        # a step running past its estimate says this machine is slower still: so are the next ones
        scale = min(max(scale, in_step / raw, SCALE_RANGE[0]), SCALE_RANGE[1])
        weight = raw * scale
        left_now = max(weight - in_step, OVERRUN_LEFT * in_step)   # overrunning: never "0 s left"
        pending: dict[str, dict] = {}
        left = left_now
        for j in range(self.step, len(self.todo)):
            if j > self.step:
                left += self.weights[j] * scale
            step = self.todo[j]
            entry = pending.setdefault(step.controller, {"detections": []})
            entry["detections"].append(step.detection)
            entry["eta_s"] = round(left)
            entry["done"] = _share(elapsed, left)   # until its last step is done
        for controller, entry in pending.items():
            entry["done"] = self._forward(controller, entry["done"])
        step = self.todo[self.step]
        return {"state": "compiling", "controller": step.controller, "detection": step.detection,
                "done": self._forward(None, _share(elapsed, left)), "elapsed_s": round(elapsed, 1),
                "eta_s": round(left), "steps_done": self.step, "steps": len(self.todo), "ready": self.ready(),
                "pending": pending}

    def _forward(self, key, share: float) -> float:
        """``share`` as shown: never less than before; while the estimate falls behind (a step
        running long), the bar creeps on towards 0.99 (its gap shrinks by 1/CREEP_S a second)."""
        now = time.perf_counter()
        shown, at = self._shown.get(key, (0.0, now))
        if share <= shown:
            share = shown + (0.99 - shown) * min(1.0, (now - at) / CREEP_S)
        self._shown[key] = (share, now)
        return round(share, 3)


def _share(spent: float, left: float) -> float:
    return round(min(0.99, spent / (spent + left)) if spent + left > 0 else 0.0, 3)


def _run_step(step: Step) -> None:
    from core.config import Scenario
    from core.simulation import Simulation

    scenario = Scenario(controller=step.controller, detection=step.detection, q=300, duration_s=WARM_SECONDS,
                        seed=1, grid=(2, 2))
    Simulation(scenario, threads=2 if step.parallel else 1).run()


def warm(controllers: Optional[Iterable[str]] = None, parallel: bool = False,
         on_progress: Optional[Callable[[dict], None]] = None, force: bool = False, interval_s: float = 0.5,
         steps: Optional[Iterable[Step]] = None) -> dict:
    """Compile the kernels of ``controllers`` (default: every one, the dashboard's first) into this
    machine's cache; steps already warm are skipped (``force``: run them anyway). ``on_progress``
    gets a state dict (:meth:`Progress.state`) every ``interval_s`` seconds and at each step (from
    a thread of its own: a kernel's compile can take a minute without returning); returns the
    final state ``{"state": "ready", "compiled": [...], "seconds": ...}``, also passed to
    ``on_progress``. An error propagates (the caller reports it as ``failed``). ``steps``: exactly
    these steps instead of every step of ``controllers`` (a run compiles its own detection only)."""
    if steps is not None:
        steps = list(steps)
        names = list(dict.fromkeys(s.controller for s in steps))
    else:
        names = list(controllers) if controllers is not None else all_controllers()
        steps = steps_for(names, parallel)
    todo = [s for s in steps if force or not is_warm(s)]
    progress = Progress(todo, names)
    stop = threading.Event()

    def tick():
        while not stop.wait(interval_s):
            on_progress(progress.state())

    ticker = threading.Thread(target=tick, name="socsim-warm-progress", daemon=True)
    if on_progress is not None and todo:
        on_progress(progress.state())
        ticker.start()
    compiled = []
    try:
        for i, step in enumerate(todo):
            progress.next_step(i)
            t0 = time.perf_counter()
            _run_step(step)
            seconds = time.perf_counter() - t0
            mark_warm(step, seconds)
            compiled.append({"step": step.tag, "seconds": round(seconds, 2)})
    finally:
        stop.set()
        if ticker.is_alive():
            ticker.join()
    final = {"state": "ready", "compiled": compiled, "seconds": round(time.perf_counter() - progress.start, 2),
             "done": 1.0, "eta_s": 0, "ready": progress.ready(len(todo)), "pending": {}}
    if on_progress is not None:
        on_progress(final)
    return final
