"""Decision records: what every controller decided, at every intersection and step.

A controller that decides at intersection ``i`` writes, per candidate action α, its cost as
an interval ``[cost_lo, cost_hi]`` (a number is an interval with equal endpoints; NaN when
the controller has no cost, e.g. fixed time) and its time window ``window`` = T(α) (NaN when
not used), then calls :func:`record` with the chosen action and whether the choice was
certain. The arrays hold the latest record; ``decided[i]`` says whether intersection ``i``
decided this step. Counters of decisions and uncertain decisions are always kept; with
``history`` allocated (``Scenario.record_decisions``), every step's records are also copied
into it (float32, one row of :data:`HISTORY_FIELDS` per step and intersection).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core.jit import inline_kernel, kernel
from core.signals import N_ACTIONS

DecisionArrays = namedtuple(
    "DecisionArrays",
    ["cost_lo", "cost_hi", "window", "chosen", "certain", "decided", "n_decisions", "n_uncertain", "history"],
)

HISTORY_FIELDS = ("decided", "chosen", "certain", "cost_lo_NS", "cost_hi_NS", "cost_lo_WE", "cost_hi_WE",
                  "window_NS", "window_WE", "current")


def make_decisions(n_int: int, history_steps: int) -> DecisionArrays:
    return DecisionArrays(
        cost_lo=np.full((n_int, N_ACTIONS), np.nan),
        cost_hi=np.full((n_int, N_ACTIONS), np.nan),
        window=np.full((n_int, N_ACTIONS), np.nan),
        chosen=np.zeros(n_int, np.int8),
        certain=np.ones(n_int, np.bool_),
        decided=np.zeros(n_int, np.bool_),
        n_decisions=np.zeros(n_int, np.int64),
        n_uncertain=np.zeros(n_int, np.int64),
        history=np.zeros((history_steps, n_int, len(HISTORY_FIELDS)), np.float32),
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
def archive(history, t, cost_lo, cost_hi, window, chosen, certain, decided, current):
    """Copy this step's records into the history, if one is kept (``current``: the action
    served or being set up before the decisions take effect)."""
    if t >= history.shape[0]:
        return
    for i in range(chosen.shape[0]):
        row = history[t, i]
        row[0] = 1.0 if decided[i] else 0.0
        row[9] = current[i]
        if decided[i]:
            row[1] = chosen[i]
            row[2] = 1.0 if certain[i] else 0.0
            row[3] = cost_lo[i, 0]
            row[4] = cost_hi[i, 0]
            row[5] = cost_lo[i, 1]
            row[6] = cost_hi[i, 1]
            row[7] = window[i, 0]
            row[8] = window[i, 1]
        else:
            row[1:9] = np.nan
