"""Client commands of a live session: parsing, validation and limits.

:func:`parse_command` turns one message (``{"cmd": …, …}``) into a :class:`Command` with
checked arguments, or raises :class:`CommandError` naming the field, with the same sentence
the REST API's 422s give. The session thread applies parsed commands only.
"""

from __future__ import annotations

import math
import sys
from dataclasses import dataclass
from typing import Any, Callable, Optional, Sequence

from app.safety import clean_loc, clean_msg, excerpt
from core.config import ConfigError, Scenario

MAX_SPEED = 10_000.0          # × real time; above that "as fast as possible"
MAX_STEP = 3600               # seconds one "step" command may advance
HISTORY_STEPS = 600           # decided records kept per intersection for the history panel
HISTORY_LIMIT = 120           # records a "history" command answers with when it gives no limit
SETTABLE = ("q", "slow_fraction", "controller", "controller_params", "detection")
COMMON = ("q", "slow_fraction")   # compare mode: demand changes go to both simulations, never one side
COMMANDS = ("pause", "resume", "step", "speed", "set", "history")


class CommandError(Exception):
    """A refused command; ``loc`` names the field, as the REST API's 422s do."""

    def __init__(self, loc: list, msg: str):
        self.loc = loc
        self.msg = msg
        super().__init__(msg)

    @classmethod
    def from_config_error(cls, err: ConfigError) -> "CommandError":
        return cls(str(err.field).split("."), str(err))

    def to_dict(self, cmd: Any = None) -> dict:
        """The ``error`` reply: ``cmd`` (the command's name, if it had one), ``loc``, ``msg``,
        made safe to send back (:mod:`app.safety`: short excerpts, encodable text)."""
        return {"type": "error", "cmd": clean_msg(cmd, 60) if isinstance(cmd, str) else None,
                "loc": clean_loc(self.loc), "msg": clean_msg(self.msg)}


@dataclass
class Command:
    op: str
    args: dict
    reply: Optional[Callable[[Any], None]] = None


def parse_speed(value: Any) -> Optional[float]:
    """Speed in × real time; ``None`` / ``"max"`` / above :data:`MAX_SPEED` for as fast as possible."""
    if value is None or value == "max":
        return None
    # numbers of bounded size: an int beyond a float's range (math.isfinite(10**400) would raise
    # OverflowError) is refused like an infinite float
    number = not isinstance(value, bool) and isinstance(value, (int, float))
    if isinstance(value, int) and number and abs(value) > sys.float_info.max:
        number = False
    if not number or (isinstance(value, float) and not math.isfinite(value)) or value <= 0:
        raise CommandError(["speed"], f"speed: must be a number above 0 (× real time) or \"max\" "
                                      f"(got {excerpt(value)})")
    return None if value > MAX_SPEED else float(value)


def _integer(name: str, value: Any, low: int, high: int, unit: str = "") -> int:
    if isinstance(value, bool) or not isinstance(value, int) or not low <= value <= high:
        raise CommandError([name], f"{name}: must be an integer between {low} and {high}{unit} "
                                   f"(got {excerpt(value)})")
    return value


def _run_index(run: Any, n_runs: int, allow_all: bool = True) -> Optional[int]:
    if run is None:
        return None if allow_all else 0
    return _integer("run", run, 0, n_runs - 1)


def _parse_set(args: dict, scenarios: Sequence[Scenario]) -> dict:
    unknown = [k for k in args if k not in SETTABLE and k != "run"]
    if unknown:
        raise CommandError([unknown[0]], f"{unknown[0]}: cannot be changed while running; settable: "
                                         f"{', '.join(SETTABLE)}")
    run = _run_index(args.get("run"), len(scenarios))
    changes = {k: args[k] for k in SETTABLE if k in args}
    if not changes:
        raise CommandError(["set"], f"set: name at least one of {', '.join(SETTABLE)}")
    common = [k for k in COMMON if k in changes]
    if run is not None and common and len(scenarios) == 2:
        raise CommandError(["run"], f"run: {common[0]} is common to both simulations of a comparison (the same "
                                    f"demand is the point of it); send it without 'run'")
    if "controller_params" in changes and "controller" not in changes:
        raise CommandError(["controller_params"], "controller_params: give them together with 'controller'")
    for k in range(len(scenarios)) if run is None else [run]:
        try:  # the same validation as a new scenario: the message names the field and its range
            scenarios[k].replace(**changes)
        except ConfigError as err:
            raise CommandError.from_config_error(err) from None
    return {"changes": changes, "run": run}


def parse_command(message: Any, scenarios: Sequence[Scenario], n_intersections: int,
                  reply: Optional[Callable[[Any], None]] = None) -> Command:
    """One client message as a :class:`Command` for a session running ``scenarios`` (one, or
    two in compare mode) on a network of ``n_intersections``; :class:`CommandError` if refused."""
    if not isinstance(message, dict) or not isinstance(message.get("cmd"), str):
        raise CommandError(["cmd"], f"a command is an object with a 'cmd' field: {', '.join(COMMANDS)}")
    op = message["cmd"]
    args = {k: v for k, v in message.items() if k != "cmd"}
    if op in ("pause", "resume"):
        args = {}
    elif op == "step":
        args = {"n": _integer("n", args.get("n", 1), 1, MAX_STEP, " s")}
    elif op == "speed":
        args = {"value": parse_speed(args.get("value"))}
    elif op == "set":
        args = _parse_set(args, scenarios)
    elif op == "history":
        args = {"intersection": _integer("intersection", args.get("intersection"), 0, n_intersections - 1),
                "limit": _integer("limit", args.get("limit", HISTORY_LIMIT), 1, HISTORY_STEPS),
                "run": _run_index(args.get("run"), len(scenarios), allow_all=False)}
    else:
        raise CommandError(["cmd"], f"cmd: unknown command {excerpt(op)}; known: {', '.join(COMMANDS)}")
    return Command(op, args, reply)
