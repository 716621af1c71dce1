"""The controller interface.

A controller is a strategy class (registered by name in :mod:`core.controllers.registry`)
plus, in its own module, two jitted functions over plain arrays:

* ``decide(w, s)`` — for every intersection ``i`` with ``w.sig.deciding[i]`` set, read the
  observation of its incoming links, write the wanted action into ``w.sig.request[i]`` and a
  decision record (:mod:`core.decisions`: candidate costs, T(α), chosen action, certainty).
  It never touches the signal state itself: :mod:`core.signals` alone applies requests and
  enforces setup time, minimum green and the decision cadence.
* ``run_chunk(w, s, t_end, threads)`` — the step loop, identical in every controller module::

      while w.tr.clock[0] < t_end:
          engine.begin_step(w)
          decide(w, s)
          engine.end_step(w, threads)

  ``threads`` is :data:`core.jit.ON` where the run has more than one thread, else
  :data:`core.jit.OFF`, so a serial run never compiles the threaded variants.

  It is written out in each module rather than shared with ``decide`` passed as an argument
  because numba cannot cache a kernel that takes another kernel as an argument (it would be
  recompiled in every process); three lines per controller buy cached, fully jitted runs.
  (The four predictive agents share one loop, :func:`core.controllers.agent.run_chunk`,
  specialised by their traffic model, their rule a run-time argument.) ``decide`` is ``inline="always"``: it is called
  every step with the whole world.

``s`` is the controller's own state: a namedtuple of arrays built by :meth:`make_state`.
Parameters are declared as :class:`core.params.Param` (name, default, range, meaning) and
validated when a :class:`core.config.Scenario` is built.
"""

from __future__ import annotations

from typing import Any, Callable, ClassVar, Mapping

import numpy as np

from core.jit import OFF, ON
from core.params import ConfigError, Param


class Controller:
    """Base class of all controllers; subclasses set the class attributes below."""

    name: ClassVar[str]
    description: ClassVar[str]
    params: ClassVar[tuple[Param, ...]] = ()
    uses_detection: ClassVar[bool] = False   # whether the scenario's detection matters
    stage_sets: ClassVar[tuple[str, ...]] = ("two-phase",)  # the Scenario.stages it controls (core.network.STAGE_SETS)
    pockets: ClassVar[bool] = False          # whether it runs grids with left-turn pockets (Scenario.pocket_cells)
    run_chunk: ClassVar[Callable]            # the module's jitted step loop (see advance)

    def __init__(self, scenario, network, threads: int = 1):
        """``threads``: how many threads the controller's decisions may use (1: serial; the
        predictive agents decide side by side with more, with the same decisions)."""
        self.scenario = scenario
        self.network = network
        self.threads = threads
        self.values = dict(scenario.controller_params)
        self.state = self.make_state()

    # -- to override ---------------------------------------------------------------------
    def make_state(self):
        """The namedtuple of arrays handed to ``decide`` as ``s``."""
        raise NotImplementedError

    def initial_actions(self) -> np.ndarray:
        """Action green at t = 0 at each intersection (default: NS everywhere)."""
        return np.zeros(self.network.n_intersections, np.int8)

    @classmethod
    def check_params(cls, values: dict, scenario) -> None:
        """Cross-field checks beyond each parameter's own range; raise ConfigError."""

    # -- shared --------------------------------------------------------------------------
    @property
    def threads_flag(self):
        """:data:`core.jit.ON` where this run's steps use threads, else :data:`core.jit.OFF`."""
        return ON if self.threads > 1 else OFF

    def advance(self, world, t_end: int) -> None:
        self.run_chunk(world, self.state, t_end, self.threads_flag)

    @classmethod
    def validate_params(cls, values: Mapping[str, Any], scenario) -> dict:
        if not isinstance(values, Mapping):
            raise ConfigError("controller_params", f"must be an object (got {type(values).__name__})")
        known = {p.name: p for p in cls.params}
        for key in values:
            if key not in known:
                allowed = ", ".join(sorted(known)) or "none"
                raise ConfigError(f"controller_params.{key}",
                                  f"unknown parameter of controller '{cls.name}' (parameters: {allowed})")
        # an omitted parameter takes its default for this scenario (core.readings: the paper's reading on the
        # paper's network, the physical one beyond it)
        out = {p.name: p.validate(values[p.name] if p.name in values else p.default_for(scenario)) for p in cls.params}
        cls.check_params(out, scenario)
        return out

    @classmethod
    def describe(cls) -> dict:
        return {
            "name": cls.name,
            "description": cls.description,
            "uses_detection": cls.uses_detection,
            "stage_sets": list(cls.stage_sets),
            "pockets": cls.pockets,
            "params": [p.to_dict() for p in cls.params],
        }
