"""Live sessions: a running simulation streamed to browsers and to the viser view.

A :class:`LiveSession` owns one :class:`~core.simulation.Simulation` (two in compare mode,
advanced in lock-step on the same seed and demand), a command queue and the frame encoder.
It runs in its own thread, never on the event loop: each tick it takes the commands that
arrived (pause, resume, step, speed, what-if changes, history requests), advances the
simulation by as many seconds as the speed asks (× real time, or as fast as possible), and
publishes one frame to every subscriber. Subscribers are callables taking a :class:`Frame`
or a reply ``dict``: the WebSocket route wraps its connection in one, the viser view is
another. A session with no subscriber for ``idle_s`` seconds (or never connected within
``connect_grace_s``) ends: its thread returns and the :class:`LiveManager` drops it, so its
simulations are freed.

Frames are JSON text with the bulky arrays as base64 of little-endian typed arrays (the
format is in docs/api.md, "Live sessions"): the static geometry once (``hello``), then per
frame the occupied cells and classes of all vehicles, the signal state and the latest decision
record of every intersection, and a few running measures.
"""

from __future__ import annotations

import base64
import json
import logging
import math
import queue
import secrets
import threading
import time
from dataclasses import dataclass
from typing import Any, Callable, Optional

import numpy as np

from core.config import ConfigError, Scenario
from core.network import ACTION_NAMES
from core.simulation import Simulation

log = logging.getLogger("socsim.live")

MAX_SPEED = 10_000.0          # × real time; above that "as fast as possible"
MAX_STEP = 3600               # seconds one "step" command may advance
HISTORY_STEPS = 600           # decided records kept per intersection for the history panel
HISTORY_COLUMNS = ("t", "current", "chosen", "certain", "cost_lo_NS", "cost_hi_NS", "cost_lo_WE",
                   "cost_hi_WE", "window_NS", "window_WE")
SETTABLE = ("q", "slow_fraction", "controller", "controller_params", "detection")
COMMON = ("q", "slow_fraction")   # compare mode: demand changes go to both simulations, never one side


class CommandError(Exception):
    """A refused command; ``loc`` names the field, as the REST API's 422s do."""

    def __init__(self, loc: list, msg: str):
        self.loc = loc
        self.msg = msg
        super().__init__(msg)

    def to_dict(self, cmd: Any = None) -> dict:
        return {"type": "error", "cmd": cmd, "loc": self.loc, "msg": self.msg}


def b64(array: np.ndarray, dtype) -> str:
    return base64.b64encode(np.ascontiguousarray(array, dtype=np.dtype(dtype).newbyteorder("<")).tobytes()).decode()


def _num(x) -> Optional[float]:
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) else round(x, 3)


class Frame:
    """One published state: the raw arrays (``runs``) and, encoded once on demand, the JSON text."""

    __slots__ = ("data", "_text", "_lock")

    def __init__(self, data: dict):
        self.data = data
        self._text: Optional[str] = None
        self._lock = threading.Lock()

    def text(self) -> str:
        with self._lock:
            if self._text is None:
                self._text = encode_frame(self.data)
            return self._text


def encode_frame(data: dict) -> str:
    runs = []
    for run in data["runs"]:
        dec = run["dec"]
        runs.append({
            "controller": run["controller"], "detection": run["detection"], "q": run["q"],
            "slow_fraction": run["slow_fraction"], "n_veh": int(run["veh_cell"].shape[0]),
            "veh_cell": b64(run["veh_cell"], np.int32), "veh_cls": b64(run["veh_cls"], np.uint8),
            "sig_action": b64(run["sig_action"], np.int8), "sig_setup": b64(run["sig_setup"], np.uint8),
            "dec_t": b64(dec["t"], np.int32), "dec_lo": b64(dec["lo"], np.float32),
            "dec_hi": b64(dec["hi"], np.float32), "dec_win": b64(dec["win"], np.float32),
            "dec_chosen": b64(dec["chosen"], np.int8), "dec_certain": b64(dec["certain"], np.uint8),
            "measures": run["measures"],
        })
    out = {k: v for k, v in data.items() if k != "runs"}
    out["runs"] = runs
    return json.dumps(out, separators=(",", ":"), allow_nan=False)


@dataclass
class _Command:
    op: str
    args: dict
    reply: Optional[Callable[[Any], None]] = None


class _Run:
    """One simulation of a session plus its last decision per intersection and its history."""

    def __init__(self, scenario: Scenario):
        self.sim = Simulation(scenario)
        n = self.sim.network.n_intersections
        self.last_t = np.full(n, -1, np.int32)
        self.last_lo = np.full((n, 2), np.nan, np.float32)
        self.last_hi = np.full((n, 2), np.nan, np.float32)
        self.last_win = np.full((n, 2), np.nan, np.float32)
        self.last_chosen = np.zeros(n, np.int8)
        self.last_certain = np.ones(n, np.uint8)
        self.hist = np.full((n, HISTORY_STEPS, len(HISTORY_COLUMNS)), np.nan, np.float32)
        self.hist_n = np.zeros(n, np.int64)

    def step(self) -> None:
        """One second, then the records of the intersections that decided in it."""
        sig_before = self.sim.world.sig.action.copy()
        t = self.sim.t
        self.sim.step(1)
        dec = self.sim.world.dec
        idx = np.flatnonzero(dec.decided)
        if idx.size == 0:
            return
        self.last_t[idx] = t
        self.last_lo[idx] = dec.cost_lo[idx]
        self.last_hi[idx] = dec.cost_hi[idx]
        self.last_win[idx] = dec.window[idx]
        self.last_chosen[idx] = dec.chosen[idx]
        self.last_certain[idx] = dec.certain[idx]
        slot = self.hist_n[idx] % HISTORY_STEPS
        rows = np.empty((idx.size, len(HISTORY_COLUMNS)), np.float32)
        rows[:, 0] = t
        rows[:, 1] = sig_before[idx]
        rows[:, 2] = dec.chosen[idx]
        rows[:, 3] = dec.certain[idx]
        rows[:, 4] = dec.cost_lo[idx, 0]
        rows[:, 5] = dec.cost_hi[idx, 0]
        rows[:, 6] = dec.cost_lo[idx, 1]
        rows[:, 7] = dec.cost_hi[idx, 1]
        rows[:, 8] = dec.window[idx, 0]
        rows[:, 9] = dec.window[idx, 1]
        self.hist[idx, slot] = rows
        self.hist_n[idx] += 1

    def history(self, i: int, limit: int) -> list[dict]:
        n = int(self.hist_n[i])
        k = min(n, HISTORY_STEPS, limit)
        slots = [(n - k + j) % HISTORY_STEPS for j in range(k)]
        out = []
        for row in self.hist[i, slots]:
            out.append({"t": int(row[0]), "current": ACTION_NAMES[int(row[1])], "chosen": ACTION_NAMES[int(row[2])],
                        "certain": bool(row[3]),
                        "cost": {a: [_num(row[4 + 2 * j]), _num(row[5 + 2 * j])] for j, a in enumerate(ACTION_NAMES)},
                        "window": {a: _num(row[8 + j]) for j, a in enumerate(ACTION_NAMES)}})
        return out

    def measures(self) -> dict:
        w = self.sim.world
        m = self.sim.measures()
        return {"avg_delay_s": _num(m["avg_delay_s"]), "avg_stopped_s": _num(m["avg_stopped_s"]),
                "vehicles_in_network": m["vehicles_in_network"],
                "vehicles_in_entry_queues": m["vehicles_in_entry_queues"],
                "vehicles_generated": m["vehicles_generated"], "vehicles_completed": m["vehicles_completed"],
                "switches": int(w.sig.switches.sum()), "uncertain_decision_share": _num(m["uncertain_decision_share"]),
                "gridlock_s": m["gridlock_s"]}

    def snapshot(self) -> dict:
        sim = self.sim
        veh = sim.vehicles()
        sig = sim.world.sig
        measures = self.measures()
        measures["halted_vehicles"] = int((veh["vel"] == 0).sum())
        return {
            "controller": sim.scenario.controller, "detection": sim.scenario.detection, "q": sim.scenario.q,
            "slow_fraction": sim.scenario.slow_fraction,
            "veh_cell": veh["cell"], "veh_cls": veh["cls"],
            "sig_action": sig.action.copy(), "sig_setup": sig.setup_left.copy(),
            "dec": {"t": self.last_t.copy(), "lo": self.last_lo.ravel().copy(), "hi": self.last_hi.ravel().copy(),
                    "win": self.last_win.ravel().copy(), "chosen": self.last_chosen.copy(),
                    "certain": self.last_certain.copy()},
            "measures": measures,
        }


class LiveSession:
    """A simulation (or two, in compare mode) run in its own thread and streamed as frames."""

    def __init__(self, scenarios: list[Scenario], session_id: Optional[str] = None, speed: Optional[float] = 10.0,
                 paused: bool = False, fps: float = 20.0, idle_s: float = 5.0, connect_grace_s: float = 30.0,
                 on_end: Optional[Callable[["LiveSession"], None]] = None):
        if not 1 <= len(scenarios) <= 2:
            raise ValueError("a live session runs one scenario, or two in compare mode")
        self.id = session_id or secrets.token_urlsafe(9)
        self.runs = [_Run(s) for s in scenarios]
        self.speed = speed            # None: as fast as possible
        self.paused = paused
        self.fps = fps
        self.idle_s = idle_s
        self.connect_grace_s = connect_grace_s
        self.on_end = on_end
        self.seq = 0
        self.frames_sent = 0
        self.created = time.monotonic()
        self._commands: "queue.Queue[_Command]" = queue.Queue()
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
        self._commands.put(_Command("wake", {}))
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
        return self.runs[0].sim.t if self.runs else 0

    # -- subscribers -----------------------------------------------------------------------
    def subscribe(self, callback: Callable[[Any], None]) -> int:
        """Register a client: it receives the ``hello`` dict at once, then every frame."""
        with self._lock:
            token = self._next_sub
            self._next_sub += 1
            self._subs[token] = callback
            self._ever_connected = True
        callback(self.hello())
        self._commands.put(_Command("frame", {}))   # a first frame without waiting for the next tick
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
        if not isinstance(message, dict) or not isinstance(message.get("cmd"), str):
            raise CommandError(["cmd"], "a command is an object with a 'cmd' field: pause, resume, step, speed, set, "
                                        "history")
        op = message["cmd"]
        args = {k: v for k, v in message.items() if k != "cmd"}
        if op in ("pause", "resume"):
            pass
        elif op == "step":
            n = args.get("n", 1)
            if isinstance(n, bool) or not isinstance(n, int) or not 1 <= n <= MAX_STEP:
                raise CommandError(["n"], f"n: must be an integer between 1 and {MAX_STEP} s (got {n!r})")
            args = {"n": n}
        elif op == "speed":
            args = {"value": parse_speed(args.get("value"))}
        elif op == "set":
            args = self._validate_set(args)
        elif op == "history":
            i = args.get("intersection")
            n_int = self.runs[0].sim.network.n_intersections
            if isinstance(i, bool) or not isinstance(i, int) or not 0 <= i < n_int:
                raise CommandError(["intersection"], f"intersection: must be an integer between 0 and {n_int - 1} "
                                                     f"(got {i!r})")
            limit = args.get("limit", 120)
            if isinstance(limit, bool) or not isinstance(limit, int) or not 1 <= limit <= HISTORY_STEPS:
                raise CommandError(["limit"], f"limit: must be an integer between 1 and {HISTORY_STEPS} (got {limit!r})")
            args = {"intersection": i, "limit": limit, "run": self._run_index(args.get("run"), allow_all=False)}
        else:
            raise CommandError(["cmd"], f"cmd: unknown command {op!r}; known: pause, resume, step, speed, set, history")
        self._commands.put(_Command(op, args, reply))

    def _run_index(self, run: Any, allow_all: bool = True) -> Optional[int]:
        if run is None:
            return None if allow_all else 0
        if isinstance(run, bool) or not isinstance(run, int) or not 0 <= run < len(self.runs):
            raise CommandError(["run"], f"run: must be an integer between 0 and {len(self.runs) - 1} (got {run!r})")
        return run

    def _validate_set(self, args: dict) -> dict:
        unknown = [k for k in args if k not in SETTABLE and k != "run"]
        if unknown:
            raise CommandError([unknown[0]], f"{unknown[0]}: cannot be changed while running; settable: "
                                             f"{', '.join(SETTABLE)}")
        run = self._run_index(args.get("run"))
        changes = {k: args[k] for k in SETTABLE if k in args}
        if not changes:
            raise CommandError(["set"], f"set: name at least one of {', '.join(SETTABLE)}")
        common = [k for k in COMMON if k in changes]
        if run is not None and common and self.compare:
            raise CommandError(["run"], f"run: {common[0]} is common to both simulations of a comparison (the same "
                                        f"demand is the point of it); send it without 'run'")
        if "controller_params" in changes and "controller" not in changes:
            raise CommandError(["controller_params"], "controller_params: give them together with 'controller'")
        targets = range(len(self.runs)) if run is None else [run]
        for k in targets:
            try:  # the same validation as a new scenario: the message names the field and its range
                self.runs[k].sim.scenario.replace(**changes)
            except ConfigError as err:
                raise CommandError(str(err.field).split("."), str(err)) from None
        return {"changes": changes, "run": run}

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

    def _loop(self) -> None:
        credit = 0.0
        last = time.monotonic()
        period = 1.0 / self.fps
        next_frame = last
        last_publish = 0.0
        while not self._stop.is_set():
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
            if not self.paused and not self.finished:
                if self.speed is None:   # as fast as possible: step for most of a frame period
                    budget_end = now + 0.8 * period
                    while not self.finished and time.monotonic() < budget_end:
                        self._step_all()
                        stepped += 1
                    credit = 0.0
                else:
                    credit += (now - last) * self.speed
                    n = min(int(credit), int(max(self.speed * period * 4, 1)))
                    credit = min(credit - n, 1.0)
                    budget_end = now + 0.8 * period   # never stall the commands for longer than a frame
                    for _ in range(n):
                        if self.finished or time.monotonic() > budget_end:
                            break
                        self._step_all()
                        stepped += 1
            else:
                credit = 0.0
            last = now
            # a frame when something changed; paused or finished, one a second keeps clients informed
            if stepped or want_frame or now - last_publish >= 1.0:
                self._publish()
                last_publish = now
            next_frame = now + period
        return "stopped"

    def _take_commands(self, timeout: float) -> bool:
        """Apply the queued commands (waiting up to ``timeout`` for the first); True if a frame is due at once."""
        want_frame = False
        try:
            cmd = self._commands.get(timeout=timeout) if timeout > 0 else self._commands.get_nowait()
        except queue.Empty:
            return False
        while True:
            want_frame |= self._apply(cmd)
            try:
                cmd = self._commands.get_nowait()
            except queue.Empty:
                return want_frame

    def _apply(self, cmd: _Command) -> bool:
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
            for _ in range(args["n"]):
                if self.finished:
                    break
                self._step_all()
        elif op == "set":
            targets = range(len(self.runs)) if args["run"] is None else [args["run"]]
            changes = args["changes"]
            try:
                for k in targets:
                    sim = self.runs[k].sim
                    if "q" in changes or "slow_fraction" in changes:
                        sim.set_demand(q=changes.get("q"), slow_fraction=changes.get("slow_fraction"))
                    if "controller" in changes or "detection" in changes:
                        sim.switch_controller(changes.get("controller", sim.scenario.controller),
                                              detection=changes.get("detection"),
                                              params=changes.get("controller_params",
                                                                 None if "controller" in changes
                                                                 else dict(sim.scenario.controller_params)))
            except ConfigError as err:
                if cmd.reply is not None:
                    cmd.reply(CommandError(str(err.field).split("."), str(err)).to_dict("set"))
                return True
        elif op == "history":
            run = self.runs[args["run"]]
            if cmd.reply is not None:
                cmd.reply({"type": "history", "run": args["run"], "intersection": args["intersection"],
                           "columns": list(HISTORY_COLUMNS),
                           "rows": run.history(args["intersection"], args["limit"])})
            return False
        if cmd.reply is not None:
            cmd.reply({"type": "ack", "cmd": op, "t": self.t})
        return True

    def _step_all(self) -> None:
        for run in self.runs:   # compare mode: lock-step, one second each
            run.step()

    @property
    def finished(self) -> bool:
        return any(run.sim.finished for run in self.runs)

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
        self.frames_sent += 1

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
        """The static part, sent once per client: geometry, scenarios, the session's settings."""
        net = self.runs[0].sim.network
        arrays = net.arrays
        n_int = net.n_intersections
        box_xy = net.cell_xy[arrays.int_box.ravel()].reshape(n_int, 4, 2)
        centre = box_xy.mean(axis=1) + 0.5
        # per approach (4 per intersection, by travel direction): the cell just before its stop line
        appr_cell = arrays.lane_cell[arrays.appr_lane, arrays.appr_stop - 1]
        return {
            "type": "hello", "id": self.id, "compare": self.compare,
            "grid": [net.rows, net.cols], "link_cells": net.link_cells, "n_cells": net.n_cells,
            "n_intersections": n_int, "actions": list(ACTION_NAMES), "classes": ["fast", "slow"],
            "cell_xy": b64(net.cell_xy.ravel(), np.int16),
            "int_xy": [[round(float(x), 2), round(float(y), 2)] for x, y in centre],
            "appr_cell": b64(appr_cell, np.int32), "appr_axis": [int(a) for a in arrays.appr_axis],
            "scenarios": [run.sim.scenario.to_dict() for run in self.runs],
            "speed": self.speed, "paused": self.paused, "fps": self.fps, "history_columns": list(HISTORY_COLUMNS),
        }


def parse_speed(value: Any) -> Optional[float]:
    """Speed in × real time; ``None`` / ``"max"`` / above :data:`MAX_SPEED` for as fast as possible."""
    if value is None or value == "max":
        return None
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value) or value <= 0:
        raise CommandError(["speed"], f"speed: must be a number above 0 (× real time) or \"max\" (got {value!r})")
    return None if value > MAX_SPEED else float(value)


class LiveManager:
    """The service's live sessions, at most ``max_sessions`` at once."""

    def __init__(self, max_sessions: int, idle_s: float = 5.0, connect_grace_s: float = 30.0, fps: float = 20.0):
        self.max_sessions = max_sessions
        self.idle_s = idle_s
        self.connect_grace_s = connect_grace_s
        self.fps = fps
        self._sessions: dict[str, LiveSession] = {}
        self._lock = threading.Lock()

    def create(self, scenarios: list[Scenario], speed: Optional[float] = 10.0, paused: bool = False) -> LiveSession:
        """Start a session; :class:`SessionLimit` when ``max_sessions`` are running."""
        with self._lock:
            if len(self._sessions) >= self.max_sessions:
                raise SessionLimit(len(self._sessions), self.max_sessions)
            session = LiveSession(scenarios, speed=speed, paused=paused, fps=self.fps, idle_s=self.idle_s,
                                  connect_grace_s=self.connect_grace_s, on_end=self._ended)
            self._sessions[session.id] = session
        return session.start()

    def get(self, session_id: str) -> Optional[LiveSession]:
        with self._lock:
            return self._sessions.get(session_id)

    def _ended(self, session: LiveSession) -> None:
        with self._lock:
            if self._sessions.get(session.id) is session:
                del self._sessions[session.id]

    def __len__(self) -> int:
        with self._lock:
            return len(self._sessions)

    def ids(self) -> list[str]:
        with self._lock:
            return list(self._sessions)

    def stop(self) -> None:
        with self._lock:
            sessions = list(self._sessions.values())
        for session in sessions:
            session.stop()


class SessionLimit(Exception):
    def __init__(self, running: int, limit: int):
        self.running = running
        self.limit = limit
        super().__init__(f"{running} live sessions are running, the limit max_live_sessions = {limit} "
                         f"(SOCSIM_MAX_LIVE_SESSIONS); close one or try again later")

