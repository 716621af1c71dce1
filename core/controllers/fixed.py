"""Fixed-time control: a fixed cycle with equal greens, and offsets for a green wave.

Intersection ``(r, c)`` with m actions (stages) requests them in turn, each for
``cycle_s // m`` seconds (the last one also for the remainder), its cycle shifted by
``c · offset_we_s + r · offset_ns_s`` seconds: on the paper's two-phase grid NS during the
first half of the cycle and WE during the second. Each change of request starts the setup
time, so each action shows green for ``cycle_s / m − τ`` seconds.
An eastbound green wave at speed v (cells/s) is ``offset_we_s ≈ (link_cells + 2) / v``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.params import ConfigError, Param
from core.controllers.base import Controller
from core.controllers.registry import register
from core.jit import inline_kernel, kernel, stage_kernel
from core.network import STAGE_SETS

FixedState = namedtuple("FixedState", ["cycle", "offset"])


@inline_kernel
def plan_action(t, cycle, offset, m):
    """The action the plan shows at second ``t``: action k in the k-th m-th of the cycle (NS in
    the first half, WE in the second with two actions)."""
    return min(((t - offset) % cycle) // (cycle // m), m - 1)


@stage_kernel
def decide(w, s):
    t = w.tr.clock[0]
    dec = w.dec
    for i in range(s.offset.shape[0]):
        if not w.sig.deciding[i]:
            continue
        action = plan_action(t, s.cycle[0], s.offset[i], w.net.int_n_actions[i])
        w.sig.request[i] = action
        decisions.record(dec.chosen, dec.certain, dec.decided, dec.n_decisions, dec.n_uncertain, i, action, True)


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

    def make_state(self):
        return FixedState(cycle=np.array([self.values["cycle_s"]], np.int64), offset=self._offsets())

    def initial_actions(self):
        m = self.network.arrays.int_n_actions
        return np.array([plan_action(0, self.values["cycle_s"], o, m[i]) for i, o in enumerate(self._offsets())],
                        np.int8)
