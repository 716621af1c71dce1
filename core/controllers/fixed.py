"""Fixed-time control: a fixed cycle with equal greens, and offsets for a green wave.

Intersection ``(r, c)`` with m actions (stages) requests them in turn, each for
``cycle_s // m`` seconds (the last one also for the remainder), its cycle shifted by
``c · offset_we_s + r · offset_ns_s`` seconds: on the paper's two-phase grid NS during the
first half of the cycle and WE during the second. Each change of request starts the setup
time, so each action shows green for ``cycle_s / m − τ`` seconds.
An eastbound green wave at speed v (cells/s) is ``offset_we_s ≈ (link_cells + 2) / v``.

With ``program = network`` each signal runs its own program from the network's description
(``Network.plan["programs"]``: its stages in order, each requested for its green, transitions
included, the cycle shifted by its offset); a signal without one runs the equal greens. The
paper's grid builder writes the equal greens of a 60 s cycle, so there both plans are the same.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.params import Choice, ConfigError, Param
from core.controllers.base import Controller
from core.controllers.registry import register
from core.jit import inline_kernel, kernel, stage_kernel
from core.network import STAGE_SETS

FixedState = namedtuple("FixedState", ["cycle", "offset", "order", "end"])
# per intersection: its cycle (s), offset (s), the actions of its program in turn (order[i, k], -1 padded) and
# when each ends within the cycle (end[i, k], cumulative seconds)

PROGRAM = Choice("program", "equal", ("equal", "network"),
                 "the plan: equal greens in a cycle of cycle_s with the offsets below, or each signal's own program "
                 "from its network description (stage order, greens, offset; equal greens where a signal has none)")


@inline_kernel
def plan_action(t, cycle, offset, order, end, i):
    """The action intersection ``i``'s plan shows at second ``t``: the entry of its program
    whose part of the cycle holds ``t`` (equal greens: action k in the k-th m-th, NS in the
    first half and WE in the second with two actions)."""
    u = (t - offset[i]) % cycle[i]
    k = 0
    while k + 1 < end.shape[1] and order[i, k + 1] >= 0 and u >= end[i, k]:
        k += 1
    return order[i, k]


@stage_kernel
def decide(w, s):
    t = w.tr.clock[0]
    dec = w.dec
    for i in range(s.offset.shape[0]):
        if not w.sig.deciding[i]:
            continue
        action = plan_action(t, s.cycle, s.offset, s.order, s.end, i)
        w.sig.request[i] = action
        decisions.record(dec.chosen, dec.certain, dec.decided, dec.n_decisions, dec.n_uncertain, i, action, True)


def equal_program(cycle_s: int, m: int) -> tuple:
    """Equal greens: each of ``m`` actions an m-th of the cycle (the last also the remainder),
    as (order, cumulative ends)."""
    width = cycle_s // m
    return list(range(m)), [width * (k + 1) for k in range(m - 1)] + [cycle_s]


@kernel
def run_chunk(w, s, t_end, threads):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w, threads)


@register
class FixedTime(Controller):
    name = "fixed"
    description = ("Fixed-time signals: equal greens in a fixed cycle, per-intersection offsets "
                   "(set offset_we_s or offset_ns_s for a green wave).")
    stage_sets = tuple(STAGE_SETS)
    pockets = True  # reads no detector
    params = (
        Param("cycle_s", 60, 4, 600,
              "cycle length; each of the m actions gets an m-th of it (half on the two-phase grid), setup time included",
              integer=True, unit="s"),
        Param("offset_we_s", 0, 0, 600, "offset added per intersection eastwards", integer=True, unit="s"),
        Param("offset_ns_s", 0, 0, 600, "offset added per intersection southwards", integer=True, unit="s"),
        PROGRAM,
    )
    run_chunk = staticmethod(run_chunk)

    @classmethod
    def check_params(cls, values, scenario):
        m = len(STAGE_SETS[scenario.stages])
        shortest = m * (scenario.setup_time_s + scenario.min_green_s)
        if values["cycle_s"] < shortest:
            raise ConfigError("controller_params.cycle_s",
                              f"must be at least {m} × (setup_time_s + min_green_s) = {shortest} s with "
                              f"{m} stages (got {values['cycle_s']})")

    def _offsets(self) -> np.ndarray:
        net = self.network
        r, c = np.divmod(np.arange(net.n_intersections), max(net.cols, 1))
        return ((c * self.values["offset_we_s"] + r * self.values["offset_ns_s"])
                % self.values["cycle_s"]).astype(np.int64)

    def _programs(self) -> tuple:
        """Per intersection (cycle, offset, order, ends): equal greens with the grid's offsets, or
        with ``program = network`` the signal's own program where it has one."""
        net, cycle_s = self.network, self.values["cycle_s"]
        m = net.arrays.int_n_actions
        own = (net.plan or {}).get("programs") or [None] * net.n_intersections
        names = (net.plan or {}).get("stage_names") or [list(net.action_names)] * net.n_intersections
        out = []
        for i, offset in enumerate(self._offsets()):
            p = own[i] if self.values["program"] == "network" else None
            if p is None:
                out.append((cycle_s, int(offset)) + equal_program(cycle_s, int(m[i])))
            else:
                ends = np.cumsum(p["green_s"]).tolist()
                out.append((int(ends[-1]), int(p["offset_s"]) % int(ends[-1]), [names[i].index(n) for n in p["order"]],
                            ends))
        return out

    def make_state(self):
        progs = self._programs()
        width = max((len(p[2]) for p in progs), default=1)
        order = np.full((len(progs), width), -1, np.int64)
        end = np.zeros((len(progs), width), np.int64)
        for i, (_, _, o, e) in enumerate(progs):
            order[i, :len(o)], end[i, :len(e)] = o, e
        return FixedState(cycle=np.array([p[0] for p in progs], np.int64),
                          offset=np.array([p[1] for p in progs], np.int64), order=order, end=end)

    def initial_actions(self):
        s = self.make_state()
        return np.array([plan_action.py_func(0, s.cycle, s.offset, s.order, s.end, i) for i in range(len(s.cycle))],
                        np.int8)
