"""A live session: its simulation(s), its command queue, its subscribers and its thread.

A :class:`LiveSession` owns one :class:`~app.live.run.LiveRun` (two in compare mode, advanced
in lock-step on the same seed and demand), a command queue and its subscribers. It runs in its
own thread, never on the event loop: each tick it applies the commands that arrived (pause,
resume, step, speed, what-if changes, history requests; parsed by
:mod:`app.live.commands`), advances the simulations by as many seconds as the speed asks
(× real time, or as fast as possible) with ``sim.step(n)`` in chunks, and publishes one
:class:`~app.live.frames.Frame` to every subscriber. Subscribers are callables taking a
:class:`Frame` or a message ``dict``: the WebSocket route wraps its connection in one, the
viser view is another. A session with no subscriber for ``idle_s`` seconds (or never
connected within ``connect_grace_s``) ends: its thread returns and the
:class:`~app.live.manager.LiveManager` drops it, so its simulations are freed.

Kernels first: while the service's warm-up (:mod:`app.kernels`, passed in as ``kernels``) still
compiles a kernel the session's simulations need, the session steps and publishes nothing and
tells its clients, about once a second, ``{"type": "status", "state": "compiling", "controller",
"compiling", "done", "eta_s", "message"}``; once the kernels are there it says ``{"type":
"status", "state": "running"}`` and the frames start. A controller no warm-up compiles and this
machine has not compiled yet is announced the same way before the session compiles it itself.
"""

from __future__ import annotations

import logging
import queue
import secrets
import threading
import time
from typing import Any, Callable, Optional

import numpy as np

from app.live.commands import Command, CommandError, parse_command
from app.live.frames import Frame, encode, history_columns, layout
from app.live.run import LiveRun
from core.config import ConfigError, Scenario
from core.demand import CLASS_NAMES
from core.network.drawing import glyph_room, junction_cells, junction_centres, signal_heads, stop_cells

log = logging.getLogger("socsim.live")

BUDGET = 0.8          # of a frame period: the most a tick steps, so that commands never wait longer
MAX_RATE = 1e6        # steps a second: the cap of the step-rate estimate
STATUS_PERIOD_S = 1.0  # how often a session waiting for its kernels tells its clients


class LiveSession:
    """A simulation (or two, in compare mode) run in its own thread and streamed as frames."""

    def __init__(self, scenarios: list[Scenario], session_id: Optional[str] = None, speed: Optional[float] = 10.0,
                 paused: bool = False, fps: float = 20.0, idle_s: float = 5.0, connect_grace_s: float = 30.0,
                 on_end: Optional[Callable[["LiveSession"], None]] = None, kernels=None):
        if not 1 <= len(scenarios) <= 2:
            raise ValueError("a live session runs one scenario, or two in compare mode")
        self.id = session_id or secrets.token_urlsafe(9)
        self.runs = [LiveRun(s) for s in scenarios]
        self.speed = speed            # None: as fast as possible
        self.paused = paused
        self.fps = fps
        self.idle_s = idle_s
        self.connect_grace_s = connect_grace_s
        self.on_end = on_end
        self.kernels = kernels                  # app.kernels.KernelWarmup, or None: nothing to wait for
        self.status: Optional[dict] = None      # the status message while the kernels are not there yet
        self._status_at = 0.0
        self._kernels_ok: frozenset = frozenset()   # (controller, detection) pairs with nothing to wait for
        self._compiling: list = []              # pairs this session compiles itself, at its first step
        self._advanced = False
        self.seq = 0
        self.created = time.monotonic()
        self._rate: Optional[float] = None   # steps per wall second (all runs), measured
        self._commands: "queue.Queue[Command]" = queue.Queue()
        self._subs: dict[int, Callable[[Any], None]] = {}
        self._next_sub = 0
        self._lock = threading.Lock()
        self._stop = threading.Event()
        self._last_seen = time.monotonic()
        self._ever_connected = False
        self.ended = threading.Event()
        self._thread = threading.Thread(target=self._main, name=f"live-{self.id}", daemon=True)

    # -- lifecycle -------------------------------------------------------------------------
    def start(self) -> "LiveSession":
        self._thread.start()
        return self

    def stop(self, wait: float = 5.0) -> None:
        self._stop.set()
        self._commands.put(Command("wake", {}))
        if threading.current_thread() is not self._thread:
            self._thread.join(wait)

    @property
    def alive(self) -> bool:
        return self._thread.is_alive()

    @property
    def compare(self) -> bool:
        return len(self.runs) == 2

    @property
    def t(self) -> int:
        runs = self.runs
        return runs[0].sim.t if runs else 0

    @property
    def finished(self) -> bool:
        return any(run.finished for run in self.runs)

    # -- subscribers -----------------------------------------------------------------------
    def subscribe(self, callback: Callable[[Any], None]) -> int:
        """Register a client: it receives the ``hello`` dict at once, then every frame."""
        with self._lock:
            token = self._next_sub
            self._next_sub += 1
            self._subs[token] = callback
            self._ever_connected = True
        callback(self.hello())
        status = self.status
        if status is not None:
            callback(status)
        self._commands.put(Command("frame", {}))   # a first frame without waiting for the next tick
        return token

    def unsubscribe(self, token: int) -> None:
        with self._lock:
            self._subs.pop(token, None)
            self._last_seen = time.monotonic()

    @property
    def n_clients(self) -> int:
        with self._lock:
            return len(self._subs)

    # -- commands --------------------------------------------------------------------------
    def command(self, message: Any, reply: Optional[Callable[[Any], None]] = None) -> None:
        """Validate one client command (raises :class:`CommandError` naming the field) and queue it."""
        runs = self.runs
        if not runs:
            raise CommandError(["cmd"], "the session has ended")
        self._commands.put(parse_command(message, [run.sim.scenario for run in runs],
                                         runs[0].sim.network.n_intersections, reply))

    # -- the session thread ------------------------------------------------------------------
    def _main(self) -> None:
        reason = "stopped"
        try:
            reason = self._loop()
        except Exception as err:  # a session must never take the service down; it ends and says why
            log.exception("live session %s failed", self.id)
            reason = f"error: {err}"
        finally:
            self._broadcast({"type": "end", "reason": reason})
            self.ended.set()
            runs, self.runs = self.runs, []
            del runs
            if self.on_end is not None:
                self.on_end(self)

    def _loop(self) -> str:
        credit = 0.0
        last = time.monotonic()
        period = 1.0 / self.fps
        next_frame = last
        last_publish = 0.0
        while not self._stop.is_set():
            if self._await_kernels():
                if self._idle(time.monotonic()):
                    log.info("live session %s: no client, ending", self.id)
                    return "no client"
                self._stop.wait(0.25)
                last = next_frame = time.monotonic()
                continue
            timeout = max(0.0, next_frame - time.monotonic())
            want_frame = self._take_commands(timeout)
            if self._stop.is_set():
                break
            now = time.monotonic()
            if self._idle(now):
                log.info("live session %s: no client, ending", self.id)
                return "no client"
            if now < next_frame and not want_frame:
                continue
            stepped = 0
            budget_end = now + BUDGET * period   # never stall the commands for longer than a frame
            if self.paused or self.finished:
                credit = 0.0
            elif self.speed is None:   # as fast as possible: step for most of a frame period
                stepped = self.advance(None, budget_end)
                credit = 0.0
            else:
                credit += (now - last) * self.speed
                n = min(int(credit), int(max(self.speed * period * 4, 1)))
                credit = min(credit - n, 1.0)
                stepped = self.advance(n, budget_end) if n > 0 else 0
            last = now
            # a frame when something changed; paused or finished, one a second keeps clients informed
            if stepped or want_frame or now - last_publish >= 1.0:
                self._publish()
                last_publish = now
                if self._compiling and self._advanced:
                    self._compiled()
            next_frame = now + period
        return "stopped"

    def advance(self, n: Optional[int], budget_end: Optional[float] = None) -> int:
        """Every run ``n`` seconds in lock-step (``None``: until the budget is spent), in chunks
        sized by the measured step rate so that a tick ends near ``budget_end`` (``None``: no
        limit); each run reads the decisions of every chunk. Returns the seconds done. Called by
        the session thread only (or on a session never started: tests, benchmarks)."""
        done = 0
        while (n is None or done < n) and not self.finished:
            k = (n - done) if n is not None else None
            if budget_end is not None:
                left = budget_end - time.monotonic()
                if left <= 0 and done:
                    break
                fit = 1 if self._rate is None else max(1, int(self._rate * left))
                k = fit if k is None else min(k, fit)
            t0 = time.perf_counter()
            stepped = min(run.advance(k) for run in self.runs)   # compare mode: lock-step
            elapsed = time.perf_counter() - t0
            if stepped == 0:
                break
            rate = min(stepped / elapsed, MAX_RATE) if elapsed > 0 else MAX_RATE
            self._rate = rate if self._rate is None else 0.5 * (self._rate + rate)
            done += stepped
            self._advanced = True
        return done

    # -- kernels ---------------------------------------------------------------------------
    def _await_kernels(self) -> bool:
        """True while the warm-up still compiles a kernel of this session's simulations (the
        caller then steps and publishes nothing); tells the clients about once a second."""
        if self.kernels is None:
            return False
        pairs = frozenset((run.sim.scenario.controller, run.sim.scenario.detection) for run in self.runs)
        if pairs <= self._kernels_ok:
            return False
        waiting = self.kernels.waiting_for(sorted(pairs))
        if waiting is not None:
            if self.status is None or time.monotonic() - self._status_at >= STATUS_PERIOD_S:
                self._tell({"type": "status", **waiting})
            return True
        self._kernels_ok |= pairs
        own = self.kernels.compiles_first(sorted(pairs))   # no warm-up compiles them: this session will
        if own is not None:
            self._compiling = sorted(p for p in pairs if p[0] in own["controllers"])
            self._advanced = False
            self._tell({"type": "status", **own})
        elif self.status is not None:
            self._tell({"type": "status", "state": "running"})
        return False

    def _compiled(self) -> None:
        """The session's own compile is over (its first step): the kernels it stepped are marked
        warm on this machine (:func:`app.warmup.mark_warm`), the clients told."""
        from app.warmup import Step, mark_warm

        for controller, detection in self._compiling:
            mark_warm(Step(controller, detection), time.monotonic() - self._status_at)
        self._compiling = []
        self._tell({"type": "status", "state": "running"})

    def _tell(self, message: dict) -> None:
        self.status = message if message.get("state") != "running" else None
        self._status_at = time.monotonic()
        self._broadcast(message)

    def _take_commands(self, timeout: float) -> bool:
        """Apply the queued commands (waiting up to ``timeout`` for the first); True if a frame is due at once."""
        want_frame = False
        try:
            cmd = self._commands.get(timeout=timeout) if timeout > 0 else self._commands.get_nowait()
        except queue.Empty:
            return False
        while True:
            want_frame |= self._apply(cmd)
            if cmd.op == "set" and {"controller", "detection"} & set(cmd.args["changes"]):
                return True   # the rest after a look at the new controller's kernels (_await_kernels)
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return want_frame

    def _apply(self, cmd: Command) -> bool:
        op, args = cmd.op, cmd.args
        if op == "wake":
            return False
        if op == "frame":
            return True
        if op == "pause":
            self.paused = True
        elif op == "resume":
            self.paused = False
        elif op == "speed":
            self.speed = args["value"]
        elif op == "step":
            self.paused = True
            self.advance(args["n"])
        elif op == "set":
            try:
                self._set(args["changes"], args["run"])
            except ConfigError as err:
                if cmd.reply is not None:
                    cmd.reply(CommandError.from_config_error(err).to_dict("set"))
                return True
        elif op == "history":
            run = self.runs[args["run"]]
            if cmd.reply is not None:
                cmd.reply({"type": "history", "run": args["run"], "intersection": args["intersection"],
                           "columns": list(history_columns(run.actions)),
                           "rows": run.history(args["intersection"], args["limit"])})
            return False
        if cmd.reply is not None:
            cmd.reply({"type": "ack", "cmd": op, "t": self.t})
        return True

    def _set(self, changes: dict, run: Optional[int]) -> None:
        for k in range(len(self.runs)) if run is None else [run]:
            sim = self.runs[k].sim
            if "q" in changes or "slow_fraction" in changes:
                sim.set_demand(q=changes.get("q"), slow_fraction=changes.get("slow_fraction"))
            if "controller" in changes or "detection" in changes:
                params = changes.get("controller_params",
                                     None if "controller" in changes else dict(sim.scenario.controller_params))
                sim.switch_controller(changes.get("controller", sim.scenario.controller),
                                      detection=changes.get("detection"), params=params)

    def _idle(self, now: float) -> bool:
        with self._lock:
            if self._subs:
                return False
            if not self._ever_connected:
                return now - self.created > self.connect_grace_s
            return now - self._last_seen > self.idle_s

    def snapshot(self) -> Frame:
        self.seq += 1
        return Frame({"type": "frame", "seq": self.seq, "t": self.t, "paused": self.paused,
                      "finished": self.finished, "speed": self.speed,
                      "runs": [run.snapshot() for run in self.runs]})

    def _publish(self) -> None:
        with self._lock:
            subs = list(self._subs.values())
        if not subs:
            return
        frame = self.snapshot()
        for callback in subs:
            try:
                callback(frame)
            except Exception:
                log.exception("live session %s: a subscriber failed", self.id)

    def _broadcast(self, message: dict) -> None:
        with self._lock:
            subs = list(self._subs.values())
        for callback in subs:
            try:
                callback(message)
            except Exception:
                pass

    # -- static description ------------------------------------------------------------------
    def hello(self) -> dict:
        """The static part, sent once per client: geometry, scenarios, the session's settings
        and the layout of the frames (app.live.frames.HELLO_FIELDS)."""
        runs = self.runs
        net = runs[0].sim.network
        arrays = net.arrays
        n_int = net.n_intersections
        centre = junction_centres(net)
        heads = signal_heads(net)
        return encode("hello", {
            "type": "hello", "id": self.id, "compare": self.compare,
            "grid": [net.rows, net.cols], "link_cells": net.link_cells, "n_cells": net.n_cells,
            "n_intersections": n_int, "actions": list(net.action_names), "classes": list(CLASS_NAMES),
            "cell_xy": net.cell_xy.ravel(),
            "int_xy": [[round(float(x), 2), round(float(y), 2)] for x, y in centre],
            "int_cells": junction_cells(net),
            "glyph_room": [[round(float(w), 2), round(float(h), 2)] for w, h in glyph_room(net)],
            "appr_cell": stop_cells(net), "appr_axis": [int(a) for a in np.asarray(arrays.appr_axis)],
            "appr_serving": np.asarray(arrays.appr_serving).astype(int).tolist(),
            "stage_mv": np.asarray(arrays.stage_mv, np.uint8).ravel(),
            "head_int": heads["intersection"], "head_appr": heads["approach"], "head_mv": heads["movement"],
            "head_turn": heads["turn"], "head_rank": heads["rank"], "head_cell": heads["cell"],
            "head_vec": np.concatenate([heads["outward"], heads["travel"], heads["exit"]], axis=1).ravel(),
            "scenarios": [run.sim.scenario.to_dict() for run in runs],
            "speed": self.speed, "paused": self.paused, "fps": self.fps,
            "history_columns": list(history_columns(net.action_names)), "layout": layout(),
        })
