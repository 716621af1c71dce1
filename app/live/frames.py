"""The live wire format, written once: every field of the ``hello`` and ``frame`` messages.

The tables below are the one definition of what a live session sends: their names, types and
meanings. The encoder checks each message against them (a field missing or extra is a bug,
not a silent change of the format), the ``hello`` message carries them as ``layout`` so that
clients (static/js/live.js) decode the base64 arrays from what they receive instead of a list
of their own, and docs/api.md ("Messages from the server") holds :func:`markdown` of them —
tests/app/live/test_frames.py compares the two.

A field's ``type`` is either a wire dtype — base64 of a little-endian typed array, one of
:data:`ARRAY_TYPES` — or a JSON type.
"""

from __future__ import annotations

import base64
import json
import math
import threading
from typing import NamedTuple, Optional

import numpy as np

from core.decisions import decision_columns

#: The wire dtypes of base64 arrays: name → numpy dtype (little-endian on the wire).
ARRAY_TYPES = {"i1": np.int8, "u1": np.uint8, "i2": np.int16, "i4": np.int32, "f4": np.float32}


class Field(NamedTuple):
    name: str
    type: str      # a key of ARRAY_TYPES (base64 array) or a JSON type
    meaning: str

    @property
    def is_array(self) -> bool:
        return self.type in ARRAY_TYPES


HELLO_FIELDS = (
    Field("type", "string", '`"hello"`'),
    Field("id", "string", "the session id"),
    Field("compare", "boolean", "two simulations side by side (compare mode)"),
    Field("grid", "array", "`[rows, cols]`"),
    Field("link_cells", "integer", "cells per link"),
    Field("n_cells", "integer", "cells in the network"),
    Field("n_intersections", "integer", "intersections in the network"),
    Field("actions", "array", 'the name of each action (stage) number, m of them (`["NS", "WE"]` two-phase, '
                              '`["NS-left", "NS", "WE"]` lead-lefts), as `sig_action` and `dec_chosen` number them'),
    Field("classes", "array", 'the name of each vehicle class (`["fast", "slow"]`), as `veh_cls` numbers them'),
    Field("cell_xy", "f4", "[cell × 2]: the drawing position of every cell, x east, y south, in cells (a turn "
                           "pocket's: half a cell inside its lane)"),
    Field("int_xy", "array", "[intersection][2]: the centre of each intersection's box, in cells"),
    Field("int_cells", "array", "[intersection][k]: the cells of each intersection (drawn as its junction; the "
                                "grid's box: four)"),
    Field("glyph_room", "array", "[intersection][2]: the free block north-east of each intersection, in cells: the "
                                 "lengths of the links leaving it eastwards and northwards (where its glyph is drawn)"),
    Field("appr_cell", "i4", "[intersection × 4]: the cell just before each approach's stop line, by travel "
                             "direction S, N, E, W-bound (deprecated: the heads' `head_cell`)"),
    Field("appr_axis", "array", "per approach: its street's axis (0 NS, 1 WE; on the two-phase grid the action that "
          "serves it)"),
    Field("appr_serving", "array", "[approach][action]: 1 if the action (stage) shows any movement of the approach "
          "green"),
    Field("stage_mv", "u1", "[intersection × action × movement]: 1 if the action (stage) shows movement μ = 3 k + τ "
                            "green (k the approach's column at its junction, τ 0 straight, 1 left, 2 right; 12 "
                            "movements on the grid, k the travel direction as in `appr_cell`; the width is the "
                            "array's length over intersections × actions): a signal head per movement"),
    Field("head_int", "i4", "[head]: the intersection of each signal head (one per movement some stage of its "
                            "intersection shows green; core.network.drawing.signal_heads), in approach order"),
    Field("head_appr", "i4", "[head]: its approach"),
    Field("head_mv", "u1", "[head]: its movement μ, as `stage_mv` numbers them"),
    Field("head_turn", "u1", "[head]: its turn τ (0 straight, 1 left, 2 right)"),
    Field("head_rank", "u1", "[head]: its place beside the stop line, from the road outwards (0 nearest)"),
    Field("head_cell", "i4", "[head]: the cell just before its stop line (the head stands beside it)"),
    Field("head_vec", "f4", "[head × 6]: unit vectors, x east, y south: from the road to the heads (the right of "
                            "travel), the travel at the stop line, and after the movement (its arrow)"),
    Field("scenarios", "array", "the scenario of each simulation, as it is at connect"),
    Field("speed", "number or null", "× real time; null: as fast as possible"),
    Field("paused", "boolean", "paused at connect"),
    Field("fps", "number", "the most frames a second (`SOCSIM_LIVE_FPS`)"),
    Field("history_columns", "array", "the columns of a decision record (`t`, `current`, `chosen`, `certain`, "
                                      "`cost_lo_<α>`, `cost_hi_<α>` per action, `window_<α>` per action, "
                                      "`held_until`), as the CLI's `--decisions` CSV has them; a `history` row "
                                      "gives them as `cost` and `window` per action; a row with `chosen` null is "
                                      "a minimum green held without a decision, from `t` to `held_until`"),
    Field("layout", "object", "these tables: per message part (`hello`, `frame`, `run`, `measures`) field → type; "
                              "a client decodes the base64 arrays by it"),
)

FRAME_FIELDS = (
    Field("type", "string", '`"frame"`'),
    Field("seq", "integer", "frame number, from 1"),
    Field("t", "integer", "seconds simulated"),
    Field("paused", "boolean", "paused"),
    Field("finished", "boolean", "the scenario's duration is reached"),
    Field("speed", "number or null", "× real time; null: as fast as possible"),
    Field("runs", "array", "per simulation (two in compare mode): the table below"),
)

RUN_FIELDS = (
    Field("controller", "string", "the controller now"),
    Field("detection", "string", "the detection now"),
    Field("q", "number", "the demand now (veh/h)"),
    Field("slow_fraction", "number", "the slow fraction f now"),
    Field("n_veh", "integer", "vehicles in the network"),
    Field("veh_cell", "i4", "[vehicle]: the cell of every vehicle"),
    Field("veh_cls", "u1", "[vehicle]: its class, 0 fast, 1 slow"),
    Field("sig_action", "i1", "[intersection]: the action served or being set up"),
    Field("sig_setup", "u1", "[intersection]: seconds of setup time left; > 0 means all red"),
    Field("sig_held_until", "i4", "[intersection]: the second from which the signal executes a switch while "
                                  "its green is in the minimum green (it refuses any switch before; the agents "
                                  "decide nothing then by default, `in_min_green = skip`), −1 otherwise"),
    Field("dec_t", "i4", "[intersection]: the second of its last decision (decisions are skipped during setup "
                         "time), −1 before the first"),
    Field("dec_lo", "f4", "[intersection × action]: each action's cost interval in that decision, low end "
                          "(NaN: the controller has no cost)"),
    Field("dec_hi", "f4", "[intersection × action]: the high end (a number has equal ends)"),
    Field("dec_win", "f4", "[intersection × action]: each action's time window T(α) (NaN: not used)"),
    Field("dec_chosen", "i1", "[intersection]: the action chosen"),
    Field("dec_certain", "u1", "[intersection]: 1 a certain choice, 0 an uncertain one"),
    Field("measures", "object", "running measures: the table below"),
)

MEASURE_FIELDS = (
    Field("avg_delay_s", "number or null", "average delay per vehicle generated so far (s)"),
    Field("avg_stopped_s", "number or null", "average stopped time per vehicle generated so far (s)"),
    Field("vehicles_in_network", "integer", "vehicles in the network"),
    Field("vehicles_in_entry_queues", "integer", "vehicles waiting to enter"),
    Field("halted_vehicles", "integer", "vehicles in the network at velocity 0"),
    Field("vehicles_generated", "integer", "vehicles generated so far"),
    Field("vehicles_completed", "integer", "vehicles that left the network"),
    Field("switches", "integer", "signal switches so far, all intersections"),
    Field("uncertain_decision_share", "number or null", "the share of uncertain decisions"),
    Field("gridlock_s", "integer or null", "the first second of a gridlock, null when none"),
)

#: Message part → its fields, in the order they are documented.
TABLES = {"hello": HELLO_FIELDS, "frame": FRAME_FIELDS, "run": RUN_FIELDS, "measures": MEASURE_FIELDS}
CAPTIONS = {"hello": "`hello`, once at connect: the static part",
            "frame": "`frame`, at most `SOCSIM_LIVE_FPS` (20) a second",
            "run": "`run`: one simulation in a frame's `runs`",
            "measures": "`measures` of a run"}


def layout() -> dict:
    """What ``hello`` carries as ``layout``: per message part, field → type."""
    return {part: {f.name: f.type for f in fields} for part, fields in TABLES.items()}


def history_columns(action_names) -> tuple:
    """The columns of a decision record for a network's actions, from
    :func:`core.decisions.decision_columns` after ``t``: ``current``, ``chosen``, ``certain``, then the
    cost ends and the windows per action."""
    return ("t",) + decision_columns(action_names)


# -- encoding -------------------------------------------------------------------------------
def b64(array: np.ndarray, dtype: str) -> str:
    """A wire array: base64 of the little-endian bytes of ``array`` as ``dtype`` (a key of :data:`ARRAY_TYPES`)."""
    little = np.dtype(ARRAY_TYPES[dtype]).newbyteorder("<")
    return base64.b64encode(np.ascontiguousarray(array, dtype=little).tobytes()).decode()


def encode(part: str, values: dict) -> dict:
    """``values`` of one message part as JSON-ready values: arrays as base64 by their field's type.
    Exactly the part's fields: a missing or an extra one raises ``ValueError``."""
    fields = TABLES[part]
    names = [f.name for f in fields]
    if set(values) != set(names):
        missing = [n for n in names if n not in values]
        extra = [n for n in values if n not in names]
        raise ValueError(f"live {part}: fields {missing} missing, {extra} not in app/live/frames.py")
    return {f.name: b64(values[f.name], f.type) if f.is_array else values[f.name] for f in fields}


def encode_frame(data: dict) -> str:
    """A frame's JSON text."""
    out = encode("frame", {**data, "runs": [encode("run", {**run, "measures": encode("measures", run["measures"])})
                                            for run in data["runs"]]})
    return json.dumps(out, separators=(",", ":"), allow_nan=False)


def num(x) -> Optional[float]:
    """A measure on the wire: rounded to 3 decimals, None for undefined (None or NaN)."""
    if x is None:
        return None
    x = float(x)
    return None if math.isnan(x) else round(x, 3)


class Frame:
    """One published state: the values (``data``: arrays as numpy arrays, the fields of
    :data:`FRAME_FIELDS`, per run :data:`RUN_FIELDS`) and, encoded once on demand, the JSON text."""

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


# -- documentation --------------------------------------------------------------------------
def markdown_rows(part: str) -> list[tuple[str, str, str]]:
    """The rows of one part's table as docs/api.md shows them: (field, type, meaning)."""
    return [(f"`{f.name}`", f"`{f.type}`" if f.is_array else f.type, f.meaning) for f in TABLES[part]]


def markdown() -> str:
    """The tables as docs/api.md holds them (a heading per message part, then its table)."""
    blocks = []
    for part in TABLES:
        lines = [f"#### {CAPTIONS[part]}", "", "| field | type | meaning |", "|---|---|---|"]
        lines += [f"| {a} | {b} | {c} |" for a, b, c in markdown_rows(part)]
        blocks.append("\n".join(lines))
    return "\n\n".join(blocks) + "\n"
