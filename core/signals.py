"""Traffic signals and their safety rules (SPEC §2, paper Algorithm 1 lines 4 and 14–15).

Each intersection has m control actions (stages, network data: ``Scenario.stages``; the
paper's grid has two, 0 = NS (north and south approaches green) and 1 = WE). Controllers
never change a signal themselves: they write a *request* (the action they want) and this
module alone decides what happens, so no controller can break:

* the decision cadence — decisions are taken every step (1 s) and skipped during setup time
  (``deciding`` is false then, and controllers must not decide);
* the setup time τ — a switch starts τ seconds of all red before the new action's green;
* the minimum green — a green is never ended before it has lasted ``min_green`` seconds.

State per intersection: ``action`` (the action being served, or being set up), ``setup_left``
(seconds of all red still to come; 0 means ``action`` shows green), ``green_time`` (seconds
the current green has lasted), ``red_time[i, α]`` (seconds since action α last showed green:
r_α of the paper's eq. 13) and ``switches``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core.jit import inline_kernel, kernel

NS, WE = 0, 1   # the grid's two actions (core.network.ACTION_NAMES); their number is network data

SignalArrays = namedtuple(
    "SignalArrays",
    ["action", "setup_left", "green_time", "red_time", "request", "switches", "deciding", "timing", "setup_steps"],
)
# timing = [setup_time τ, minimum green] in seconds; setup_steps = seconds spent in setup time (all red)


def make_signals(initial_actions: np.ndarray, setup_time: int, min_green: int, n_actions: int = 2) -> SignalArrays:
    """Signals at t = 0: every intersection green for its initial action, as if that green had
    already lasted the minimum green (so a controller may switch at once); ``n_actions`` is the
    most actions an intersection has (the network's ``max_actions``)."""
    n = len(initial_actions)
    action = np.asarray(initial_actions, np.int8).copy()
    red_time = np.full((n, n_actions), min_green, np.int32)
    for i in range(n):
        red_time[i, action[i]] = 0
    return SignalArrays(
        action=action,
        setup_left=np.zeros(n, np.int32),
        green_time=np.full(n, min_green, np.int32),
        red_time=red_time,
        request=action.copy(),
        switches=np.zeros(n, np.int64),
        deciding=np.ones(n, np.bool_),
        timing=np.array([setup_time, min_green], np.int32),
        setup_steps=np.zeros(n, np.int64),
    )


@kernel
def open_decisions(setup_left, n_actions, deciding):
    """Algorithm 1, line 4: an agent decides this step only if it is not in setup time; a
    junction of one stage (an unsignalised one, :mod:`core.network.compiler`) never decides."""
    for i in range(setup_left.shape[0]):
        deciding[i] = setup_left[i] == 0 and n_actions[i] > 1


@inline_kernel
def may_switch(green_time, timing, i):
    """True if intersection ``i``'s current green has lasted the minimum green."""
    return green_time[i] >= timing[1]


@inline_kernel
def min_green_left(setup_left, green_time, timing, i):
    """Seconds for which intersection ``i``'s signal still refuses any switch because its green
    has not lasted the minimum green (0: a switch would be executed now, or setup time): from
    second t on, it executes one at t + this (the agents' ``in_min_green = skip`` decides
    nothing before, the decision records and live views say so)."""
    if setup_left[i] > 0 or may_switch(green_time, timing, i):
        return 0
    return timing[1] - green_time[i]


@kernel
def apply_requests(action, setup_left, green_time, request, switches, deciding, timing):
    """Turn requests into signal changes; the only place a signal switches.

    A request for another action is honoured only at a decision step and once the minimum
    green is over; it starts τ seconds of all red, after which the new action is green.
    A refused request is simply not executed (the current action continues).
    """
    for i in range(action.shape[0]):
        if deciding[i] and request[i] != action[i] and may_switch(green_time, timing, i):
            action[i] = request[i]
            setup_left[i] = timing[0]
            green_time[i] = 0
            switches[i] += 1


@inline_kernel
def movement_green(action, setup_left, stage_mv, i, mu):
    """True if movement ``mu`` of intersection ``i`` shows green this step: no setup time and
    the stage served shows it (``stage_mv``, network data)."""
    return setup_left[i] == 0 and stage_mv[i, action[i], mu]


@kernel
def advance_timers(action, setup_left, green_time, red_time, setup_steps):
    """End of a step: count down the setup time, count green and red durations and the
    seconds spent in setup time."""
    for i in range(action.shape[0]):
        green = setup_left[i] == 0
        for a in range(red_time.shape[1]):
            if green and a == action[i]:
                red_time[i, a] = 0
            else:
                red_time[i, a] += 1
        if green:
            green_time[i] += 1
        else:
            setup_left[i] -= 1
            setup_steps[i] += 1
