"""Decision records: what every controller decided, at every intersection and step.

A controller that decides at intersection ``i`` writes, per candidate action α, its cost as
an interval ``[cost_lo, cost_hi]`` (a number is an interval with equal endpoints; NaN when
the controller has no cost, e.g. fixed time) and its time window ``window`` = T(α) (NaN when
not used), then calls :func:`record` with the chosen action and whether the choice was
certain. The arrays hold the latest record; ``decided[i]`` says whether intersection ``i``
decided this step. Counters of decisions and uncertain decisions are always kept; with
``history`` allocated (``Scenario.record_decisions``), every step's records are also copied
into it (float32, one row of :func:`record_fields` per step and intersection). The history
is a ring: step t goes to row ``t % len(history)`` — with one row per step of the run
(``record_decisions``) that is every step; a live view keeps the last few hundred
(``Simulation(..., decision_log_s=...)``) and reads them with :func:`read_records`.

The record schema is written once, here: :func:`record_fields` names the columns for a
network's actions (today ``NS``, ``WE``), :func:`read_records` turns history rows into
named columns, and :func:`record_dicts` into one dict per decision — what the CLI's
``--decisions`` CSV, the live view's history panel and tests all read.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import signals
from core.jit import inline_kernel, kernel

DecisionArrays = namedtuple(
    "DecisionArrays",
    ["cost_lo", "cost_hi", "window", "chosen", "certain", "decided", "n_decisions", "n_uncertain", "history"],
)

def record_fields(action_names) -> tuple:
    """The columns of a history row for a network whose actions are ``action_names``:
    ``decided, chosen, certain``, then ``cost_lo_<α>, cost_hi_<α>`` per action, ``window_<α>``
    per action, ``current`` (the action served or set up before the decision took effect) and
    ``held_until`` (the second from which the signal would execute a switch, where its green is
    still in the minimum green; NaN otherwise: :func:`core.signals.min_green_left`). A row with
    ``decided`` 0 and a ``held_until`` is a second in which the controller took no decision while
    the minimum green refused any switch (the agents' ``in_min_green = skip``). The kernel
    :func:`archive` writes them in this order."""
    costs = tuple(f"cost_{end}_{a}" for a in action_names for end in ("lo", "hi"))
    return ("decided", "chosen", "certain") + costs + tuple(f"window_{a}" for a in action_names) + ("current",
                                                                                                "held_until")


def decision_columns(action_names) -> tuple:
    """The columns of one decision as people read it (the CLI's ``--decisions`` CSV, the live
    history panel): ``current``, ``chosen``, ``certain``, the cost ends and the windows per
    action — :func:`record_fields` without ``decided`` (every listed row decided), ``current`` first."""
    rest = tuple(f for f in record_fields(action_names) if f not in ("decided", "current"))
    return ("current",) + rest


#: The columns for the grid's two actions (NS, WE).
HISTORY_FIELDS = record_fields(("NS", "WE"))


def make_decisions(n_int: int, history_steps: int, n_actions: int = 2) -> DecisionArrays:
    """Records for ``n_int`` intersections of at most ``n_actions`` actions each, with a ring of
    ``history_steps`` steps (0: none)."""
    return DecisionArrays(
        cost_lo=np.full((n_int, n_actions), np.nan),
        cost_hi=np.full((n_int, n_actions), np.nan),
        window=np.full((n_int, n_actions), np.nan),
        chosen=np.zeros(n_int, np.int8),
        certain=np.ones(n_int, np.bool_),
        decided=np.zeros(n_int, np.bool_),
        n_decisions=np.zeros(n_int, np.int64),
        n_uncertain=np.zeros(n_int, np.int64),
        history=np.zeros((history_steps, n_int, 5 + 3 * n_actions), np.float32),
    )


@kernel
def clear(decided):
    """Start of a step: nobody has decided yet."""
    decided[:] = False


@inline_kernel
def set_cost(cost_lo, cost_hi, window, i, action, lo, hi, t_window):
    """Candidate ``action`` at intersection ``i`` costs [lo, hi] and has window T = t_window."""
    cost_lo[i, action] = lo
    cost_hi[i, action] = hi
    window[i, action] = t_window


@inline_kernel
def record(chosen, certain, decided, n_decisions, n_uncertain, i, action, is_certain):
    """Intersection ``i`` chose ``action``; ``is_certain`` is false for an uncertain choice."""
    chosen[i] = action
    certain[i] = is_certain
    decided[i] = True
    n_decisions[i] += 1
    if not is_certain:
        n_uncertain[i] += 1


@kernel
def archive(history, t, cost_lo, cost_hi, window, chosen, certain, decided, current, setup_left, green_time, timing):
    """Copy step ``t``'s records into row ``t % len(history)`` of the ring, if one is kept
    (columns: :func:`record_fields`; ``current``: the action served or being set up before
    the decisions take effect; ``setup_left``, ``green_time``, ``timing``: the signals', for
    ``held_until``)."""
    if history.shape[0] == 0:
        return
    m = cost_lo.shape[1]
    last = 3 + 3 * m
    slot = history[t % history.shape[0]]
    for i in range(chosen.shape[0]):
        row = slot[i]
        row[0] = 1.0 if decided[i] else 0.0
        row[last] = current[i]
        held = signals.min_green_left(setup_left, green_time, timing, i)
        row[last + 1] = t + held if held > 0 else np.nan
        if decided[i]:
            row[1] = chosen[i]
            row[2] = 1.0 if certain[i] else 0.0
            for a in range(m):
                row[3 + 2 * a] = cost_lo[i, a]
                row[4 + 2 * a] = cost_hi[i, a]
                row[3 + 2 * m + a] = window[i, a]
        else:
            row[1:last] = np.nan


def read_records(history: np.ndarray, t_now: int, since: int, action_names) -> dict:
    """The records of steps ``max(since, oldest kept)`` … ``t_now`` − 1 from a ring ``history``:
    ``{"t": steps, column: array [step, intersection] for every column of record_fields}``.
    Steps older than the ring (``len(history)`` steps back) are gone; ``out["t"][0]`` says
    where the records start."""
    fields = record_fields(action_names)
    size = history.shape[0]
    first = max(int(since), int(t_now) - size, 0)
    steps = np.arange(first, int(t_now), dtype=np.int64)
    rows = history[steps % size] if size else history[:0]  # [step, intersection, column]
    out = {"t": steps}
    out.update({name: rows[:, :, k] for k, name in enumerate(fields)})
    return out


def held_starts(records: dict) -> np.ndarray:
    """[step, intersection]: True at the first of a run of rows (:func:`read_records`) in which
    the intersection took no decision while the minimum green refused any switch (the agents'
    ``in_min_green = skip``; max-pressure between two decisions): one per minimum green, however
    many of its seconds are kept."""
    until = records["held_until"]
    held = (records["decided"] <= 0) & np.isfinite(until)
    same = np.zeros_like(held)
    same[1:] = held[1:] & held[:-1] & (until[1:] == until[:-1])
    return held & ~same


def record_dicts(records: dict, intersection: int, action_names) -> list[dict]:
    """The decisions one intersection took in ``records`` (:func:`read_records`), oldest first:
    ``{"t", "current", "chosen", "certain", "cost": {α: [lo, hi]}, "window": {α: T}, "held_until"}``
    (``held_until``: the second from which the signal executes a switch where the decision fell in
    a minimum green, which refuses it; else None), and for each minimum green in which it took no
    decision (:func:`held_starts`) one entry at its first second with ``held_until`` and no
    decision (``chosen``, ``certain`` and every cost None); an undefined number (NaN) is None."""
    def num(x):
        x = float(x)
        return None if x != x else x

    out = []
    decided = records["decided"][:, intersection]
    starts = held_starts({name: records[name][:, intersection:intersection + 1]
                          for name in ("decided", "held_until")})[:, 0]
    for k in np.flatnonzero((decided > 0) | starts):
        until = num(records["held_until"][k, intersection])
        row = {
            "t": int(records["t"][k]),
            "current": action_names[int(records["current"][k, intersection])],
            "held_until": None if until is None else int(until),
        }
        if decided[k] > 0:
            row.update({
                "chosen": action_names[int(records["chosen"][k, intersection])],
                "certain": bool(records["certain"][k, intersection]),
                "cost": {a: [num(records[f"cost_lo_{a}"][k, intersection]),
                             num(records[f"cost_hi_{a}"][k, intersection])] for a in action_names},
                "window": {a: num(records[f"window_{a}"][k, intersection]) for a in action_names},
            })
        else:
            row.update({"chosen": None, "certain": None, "cost": {a: [None, None] for a in action_names},
                        "window": {a: None for a in action_names}})
        out.append(row)
    return out
