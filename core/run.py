"""One run of one scenario, as a sweep or a service executes it (SPEC §7).

- :class:`RunSpec` — one run: its point, replication, varied values, full scenario and a
  stable ``key`` (sha256 of the canonical scenario JSON and the software version).
- :func:`run_one` — executes a spec and returns its *row* (JSON-safe; one per run).
- :func:`json_plain` — the JSON-safe copy rule every stored row goes through.
- :func:`warm_kernels` — load (or compile once) the kernels a set of runs needs.

Where runs execute (process pools, Dask), where rows go (files, the database) and the
paper's designs are the application's business: :mod:`app.lab` and :mod:`app.jobs`.
"""

from __future__ import annotations

import hashlib
import json
import math
import time
from dataclasses import dataclass
from typing import Any, Callable, Iterable, Mapping, Optional

import core
from core.config import KEY_NEUTRAL, KEY_NEUTRAL_PARAMS, ConfigError, Scenario

__all__ = ["RunSpec", "scenario_key", "run_one", "json_plain", "RunCancelled", "RunFailed", "warm_kernels",
           "CORE_HASH"]

#: Hash of the sources of ``core/`` (the numba cache key). ``core.__version__`` does not change
#: with every edit, so rows carry this too: it tells which exact model produced a number.
CORE_HASH = core._source_hash()


def scenario_key(scenario: Mapping, version: str = core.__version__) -> str:
    """Stable id of a run: sha256 hex of the canonical JSON of ``scenario`` and ``version``.
    Fields at their :data:`core.config.KEY_NEUTRAL` value, and controller parameters at their
    :data:`core.config.KEY_NEUTRAL_PARAMS` value, are left out (the run is the one stored before
    they existed, under the same key). ``scenario`` is a built scenario's ``to_dict()``, which
    holds every value used, the defaults rule's included (:mod:`core.readings`), so a key names
    its readings; a stored dict that lacks a field is run with the field's neutral value
    (:meth:`core.config.Scenario.from_stored`), the run its key names."""
    scenario = {k: v for k, v in scenario.items() if not (k in KEY_NEUTRAL and v == KEY_NEUTRAL[k])}
    params = scenario.get("controller_params")
    if params and any(k in KEY_NEUTRAL_PARAMS and v == KEY_NEUTRAL_PARAMS[k] for k, v in params.items()):
        scenario["controller_params"] = {k: v for k, v in params.items()
                                         if not (k in KEY_NEUTRAL_PARAMS and v == KEY_NEUTRAL_PARAMS[k])}
    text = json.dumps({"scenario": scenario, "version": version}, sort_keys=True, separators=(",", ":"),
                      allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep. Picklable; ``key`` identifies it across processes and restarts."""

    point: int          # index of the point in sweep order
    rep: int            # replication index 0 … runs − 1
    values: dict        # the varied field values of this point, normalized (e.g. {"q": 540.0})
    scenario: dict      # full Scenario.to_dict() of this run; seed = base seed + rep
    key: str            # scenario_key(scenario)

    @property
    def seed(self) -> int:
        return int(self.scenario["seed"])

    def __hash__(self) -> int:  # the dict fields are unhashable; the key identifies the run
        return hash(self.key)


class RunCancelled(Exception):
    """A run or sweep was stopped on request (``should_stop`` returned True)."""


class RunFailed(Exception):
    """A run raised; ``spec`` is the run, ``cause`` the exception. Rows stored before stay."""

    def __init__(self, spec: RunSpec, cause: BaseException, traceback_text: str = ""):
        self.spec = spec
        self.cause = cause
        self.traceback_text = traceback_text
        super().__init__(f"run {spec.key[:16]} (point {spec.point} {spec.values}, rep {spec.rep}, "
                         f"seed {spec.seed}) failed: {type(cause).__name__}: {cause}")

    def __reduce__(self):
        return (RunFailed, (self.spec, self.cause, self.traceback_text))


def run_one(spec: RunSpec, should_stop: Optional[Callable[[], bool]] = None, chunk_s: int = 600) -> dict:
    """Run ``spec`` to the end in chunks of ``chunk_s`` simulated seconds and return its row.

    ``should_stop`` is called between chunks; if it returns True, :class:`RunCancelled` is
    raised. The row::

        {"key", "point", "rep", "seed", "version", "core_hash", "values", "scenario",
         "measures": {every measure of SimulationResult.to_dict() but scenario/seed/version},
         "wall_s"}
    """
    from core.simulation import Simulation  # late: keeps planning free of the kernels

    if isinstance(chunk_s, bool) or not isinstance(chunk_s, int) or chunk_s < 1:
        raise ConfigError("chunk_s", f"must be an integer >= 1 s (got {chunk_s!r})")
    scenario = Scenario.from_stored(spec.scenario)  # a field the dict lacks: the value its key names
    start = time.perf_counter()
    sim = Simulation(scenario)
    while not sim.finished:
        if should_stop is not None and should_stop():
            raise RunCancelled(f"run {spec.key[:16]} stopped at t = {sim.t} s")
        sim.step(chunk_s)
    result = sim.result().to_dict()
    wall = time.perf_counter() - start
    for name in ("scenario", "seed", "version"):
        result.pop(name)
    return {
        "key": spec.key,
        "point": spec.point,
        "rep": spec.rep,
        "seed": scenario.seed,
        "version": core.__version__,
        "core_hash": CORE_HASH,
        "values": dict(spec.values),
        "scenario": dict(spec.scenario),
        "measures": json_plain(result),
        "wall_s": wall,
    }


def json_plain(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): json_plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [json_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def warm_kernels(pairs: Iterable[tuple[str, str]]) -> None:
    """Load (or compile, once) the kernels of each (controller, detection) in this process.

    Done before worker processes start, so that a cold cache is filled once instead of by
    every worker at the same time.
    """
    from core.simulation import Simulation

    for controller, detection in sorted(set(pairs)):
        Simulation(Scenario(grid=(1, 1), duration_s=2, controller=controller, detection=detection)).step(2)


