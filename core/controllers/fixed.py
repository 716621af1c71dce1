"""Fixed-time control: a fixed cycle with equal greens, and offsets for a green wave.

Intersection ``(r, c)`` requests NS during the first half of its cycle and WE during the
second half, its cycle shifted by ``c · offset_we_s + r · offset_ns_s`` seconds. Each change
of request starts the setup time, so each action shows green for ``cycle_s / 2 − τ`` seconds.
An eastbound green wave at speed v (cells/s) is ``offset_we_s ≈ (link_cells + 2) / v``.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core import decisions, engine
from core.params import ConfigError, Param
from core.controllers.base import Controller
from core.controllers.registry import register
from core.jit import inline_kernel, kernel

FixedState = namedtuple("FixedState", ["cycle", "offset"])


@inline_kernel
def plan_action(t, cycle, offset):
    """The action the plan shows at second ``t``: NS in the first half-cycle, WE in the second."""
    return 0 if (t - offset) % cycle < cycle // 2 else 1


@inline_kernel
def decide(w, s):
    t = w.tr.clock[0]
    dec = w.dec
    for i in range(s.offset.shape[0]):
        if not w.sig.deciding[i]:
            continue
        action = plan_action(t, s.cycle[0], s.offset[i])
        w.sig.request[i] = action
        decisions.record(dec.chosen, dec.certain, dec.decided, dec.n_decisions, dec.n_uncertain, i, action, True)


@kernel
def run_chunk(w, s, t_end):
    while w.tr.clock[0] < t_end:
        engine.begin_step(w)
        decide(w, s)
        engine.end_step(w)


@register
class FixedTime(Controller):
    name = "fixed"
    description = ("Fixed-time signals: equal greens in a fixed cycle, per-intersection offsets "
                   "(set offset_we_s or offset_ns_s for a green wave).")
    params = (
        Param("cycle_s", 60, 4, 600, "cycle length; each action gets half of it, setup time included",
              integer=True, unit="s"),
        Param("offset_we_s", 0, 0, 600, "offset added per intersection eastwards", integer=True, unit="s"),
        Param("offset_ns_s", 0, 0, 600, "offset added per intersection southwards", integer=True, unit="s"),
    )
    run_chunk = staticmethod(run_chunk)

    @classmethod
    def check_params(cls, values, scenario):
        shortest = 2 * (scenario.setup_time_s + scenario.min_green_s)
        if values["cycle_s"] < shortest:
            raise ConfigError("controller_params.cycle_s",
                              f"must be at least 2 × (setup_time_s + min_green_s) = {shortest} s "
                              f"(got {values['cycle_s']})")

    def _offsets(self) -> np.ndarray:
        net = self.network
        r, c = np.divmod(np.arange(net.n_intersections), max(net.cols, 1))
        return ((c * self.values["offset_we_s"] + r * self.values["offset_ns_s"])
                % self.values["cycle_s"]).astype(np.int64)

    def make_state(self):
        return FixedState(cycle=np.array([self.values["cycle_s"]], np.int64), offset=self._offsets())

    def initial_actions(self):
        return np.array([plan_action(0, self.values["cycle_s"], o) for o in self._offsets()], np.int8)
