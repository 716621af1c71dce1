"""Stages (control actions) as network data: the grid's stage sets and the tables of what each
action shows, per movement, approach and stop line (the agents' and SOTL's one queue per line,
:mod:`core.detection`)."""

from __future__ import annotations

import numpy as np

from core.network.arrays import ALL_TURNS, LEFT, N_MOVEMENTS, RIGHT, STRAIGHT
from core.network.compass import EASTBOUND, NORTHBOUND, SOUTHBOUND, WESTBOUND

_NS, _WE = (SOUTHBOUND, NORTHBOUND), (EASTBOUND, WESTBOUND)
# Stage sets (Scenario.stages): each stage (control action) is a set of movements, green together.
STAGE_SETS = {
    "two-phase": (("NS", _NS, (STRAIGHT, LEFT, RIGHT)), ("WE", _WE, (STRAIGHT, LEFT, RIGHT))),
    "protected-lefts": (("NS", _NS, (STRAIGHT, RIGHT)), ("NS-left", _NS, (LEFT,)),
                        ("WE", _WE, (STRAIGHT, RIGHT)), ("WE-left", _WE, (LEFT,))),
    "lead-lefts": (("NS-left", _NS, (LEFT,)), ("NS", _NS, (STRAIGHT, RIGHT)), ("WE", _WE, (STRAIGHT, LEFT, RIGHT))),
}


def stage_tables(int_appr: np.ndarray, stages: str) -> dict:
    """The action data of a stage set (:data:`STAGE_SETS`): per intersection and action, the
    movements it shows green (``stage_mv``) and, per approach, the actions that show any of its
    movements green (``appr_serving``, ``act_appr``; the others are ``act_wait``). For the
    two-phase set, action α serves the approaches of axis α (0 NS, 1 WE), every movement.
    ``appr_green`` holds the turns of an approach each action shows green (bit τ), and
    ``appr_plain`` marks approaches whose every action shows all of their turns or none."""
    if stages not in STAGE_SETS:
        raise ValueError(f"stages: one of {', '.join(STAGE_SETS)} (got {stages!r})")
    table = STAGE_SETS[stages]
    stage_mv = np.zeros((int_appr.shape[0], len(table), N_MOVEMENTS), np.bool_)
    for act, (_, dirs, turns) in enumerate(table):
        for d in dirs:
            for turn in turns:
                stage_mv[:, act, 3 * d + turn] = True
    return stage_tables_from_mv(int_appr, stage_mv)


def stage_tables_from_mv(int_appr: np.ndarray, stage_mv: np.ndarray) -> dict:
    """:func:`stage_tables` from the movements each action shows green (``stage_mv[i, action,
    μ]``, μ = 3 k + τ for the approach in column k of ``int_appr``, -1 padded): the
    per-approach and per-action tables derived from it."""
    n_int, n_col = int_appr.shape
    n_act = stage_mv.shape[1]
    n_appr = int((int_appr >= 0).sum())
    served = np.full((n_int, n_act, n_col), -1, np.int32)
    waiting = np.full((n_int, n_act, n_col), -1, np.int32)
    serving = np.zeros((n_appr, n_act), np.bool_)
    green = np.zeros((n_appr, n_act), np.int8)
    for i in range(n_int):
        mine = [(k, int(a)) for k, a in enumerate(int_appr[i]) if a >= 0]
        for act in range(n_act):
            on = [a for k, a in mine if stage_mv[i, act, 3 * k:3 * k + 3].any()]
            off = [a for _, a in mine if a not in on]
            served[i, act, :len(on)] = on
            waiting[i, act, :len(off)] = off
            serving[on, act] = True
        for k, a in mine:
            for turn in range(3):
                green[a] |= stage_mv[i, :, 3 * k + turn].astype(np.int8) << turn
    width = max(1, int(max((served >= 0).sum(2).max(initial=0), (waiting >= 0).sum(2).max(initial=0))))
    plain = plain_greens(green)
    return {"int_n_actions": np.full(n_int, n_act, np.int32), "act_appr": served[:, :, :width].copy(),
            "act_wait": waiting[:, :, :width].copy(), "appr_serving": serving, "stage_mv": stage_mv,
            "appr_green": green, "appr_plain": plain}


def plain_greens(green: np.ndarray) -> np.ndarray:
    """Per row of ``green`` (bits of the turns each action shows, 7 = all): True if every action
    shows all of them or none, and one action at most shows them (two-phase): the agents'
    models need no vehicle's turn there."""
    return np.all((green == 0) | (green == ALL_TURNS), axis=1) & ((green == ALL_TURNS).sum(1) <= 1)


def _carried(green: np.ndarray, carried: int) -> np.ndarray:
    """``green`` limited to the turns a line carries (bits ``carried``); 7 where it shows them all."""
    shown = green & carried
    return np.where(shown == carried, ALL_TURNS, shown).astype(green.dtype)


def line_stage_tables(arrays) -> dict:
    """What each action shows on each stop line, for the controllers that read one queue per
    line (SOTL and the agents, :mod:`core.detection`). Without pockets a line is its approach
    and these are the approach tables (``appr_green``, ``appr_serving``, ``appr_plain``,
    ``act_appr``, ``act_wait``). With pockets an approach's lane line carries its straight and
    right turns, its pocket's line its left turns: each line's green is the approach's limited
    to the turns it carries (7 where an action shows them all), so every stage set's lines are
    plain (each action shows a line all its turns or none)."""
    green = np.asarray(arrays.appr_green)
    n_appr = len(arrays.appr_int)
    if n_appr and arrays.appr_pocket[0] >= 0:
        green = np.concatenate([_carried(green, ALL_TURNS & ~(1 << LEFT)), _carried(green, 1 << LEFT)])
    serving = green != 0
    int_lines = np.asarray(arrays.int_lines)
    n_int, n_act = int_lines.shape[0], green.shape[1]
    on = np.full((n_int, n_act, int_lines.shape[1]), -1, np.int32)
    off = np.full_like(on, -1)
    for i in range(n_int):
        for act in range(n_act):
            lines_on = [line for line in int_lines[i] if line >= 0 and serving[line, act]]
            lines_off = [line for line in int_lines[i] if line >= 0 and not serving[line, act]]
            on[i, act, :len(lines_on)] = lines_on
            off[i, act, :len(lines_off)] = lines_off
    width = max(1, int(max((on >= 0).sum(2).max(initial=0), (off >= 0).sum(2).max(initial=0))))
    return {"line_green": green, "line_serving": serving, "line_plain": plain_greens(green),
            "act_line": on[:, :, :width].copy(), "act_line_wait": off[:, :, :width].copy()}
