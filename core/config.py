"""Frozen, validated scenario configuration (SPEC §1, §2, §6).

A :class:`Scenario` is validated once, when it is built; every later layer (simulation,
CLI, service) can trust it. A bad value raises :class:`ConfigError`, whose message names
the field and the allowed range, e.g. ``q: must be between 0 and 3600 veh/h (got -5)``.
"""

from __future__ import annotations

import dataclasses
import re
from dataclasses import dataclass, field
from typing import Any, Mapping, Optional

from core.controllers import registry
from core.params import Choice, ConfigError, Param, check_choice, check_number
from core.readings import FIELD_DEFAULTS, field_default, physical_defaults

__all__ = ["Scenario", "LIMITS", "KEY_NEUTRAL", "KEY_NEUTRAL_PARAMS", "CHOICES", "ConfigError", "Param", "Choice",
           "check_choice", "DETECTIONS", "ENTRIES", "DEMANDS", "STAGES", "KEEP_CLEAR", "MAX_DECISION_HISTORY",
           "physical_defaults", "paper_readings"]

DETECTIONS = ("rvd", "vsn")
ENTRIES = ("queue", "drop")          # a vehicle arriving at a blocked entry: waits in the entry queue / is not generated
DEMANDS = ("per_entry", "network")   # q is the demand at every entry / of the whole network, split over the entries
STAGES = ("two-phase", "protected-lefts", "lead-lefts")  # core.network.STAGE_SETS
KEEP_CLEAR = ("cell", "room")  # don't block the box: the first cell after it free (SPEC §1) / room for the box's vehicles too
MAX_DECISION_HISTORY = 5_000_000  # intersection-steps kept by record_decisions (40 bytes each)


# Field limits: (minimum, maximum, unit). One table, used by validation and by the docs/API.
LIMITS: dict[str, tuple[float, float, str]] = {
    "grid": (1, 64, "intersections per side"),
    "link_cells": (3, 1000, "cells"),
    "q": (0.0, 3600.0, "veh/h"),
    "slow_fraction": (0.0, 1.0, ""),
    "p_fast": (0.0, 1.0, ""),
    "p_slow": (0.0, 1.0, ""),
    "v_max": (1, 5, "cells/s"),
    "duration_s": (1, 31 * 24 * 3600, "s"),
    "seed": (0, 2**63 - 1, ""),
    "setup_time_s": (0, 60, "s"),
    "min_green_s": (1, 600, "s"),
    "turn_left": (0.0, 1.0, ""),
    "turn_right": (0.0, 1.0, ""),
    "turn_gap_cells": (1, 40, "cells"),
    "pocket_cells": (0, 40, "cells"),
}

# Fields added after results were stored under keys without them: at these values a run is the
# run it was before the field existed, so the run key (core.run.scenario_key) leaves them out.
KEY_NEUTRAL: dict[str, Any] = {"turn_left": 0.0, "turn_right": 0.0, "turn_gap_cells": 8, "stages": "two-phase",
                               "pocket_cells": 0, "keep_clear": "cell", "network": None}
# Controller parameters added the same way (in ``controller_params``): at these values the run key leaves them out.
KEY_NEUTRAL_PARAMS: dict[str, Any] = {"empty_stage": "hold", "in_min_green": "decide", "pocket_queues": "apart",
                                      "variant": "varaiya", "program": "equal"}

# Fields with named values: one table, used by validation and by the docs/API.
CHOICES: dict[str, tuple[str, ...]] = {
    "detection": DETECTIONS,
    "entry": ENTRIES,
    "demand": DEMANDS,
    "stages": STAGES,
    "keep_clear": KEEP_CLEAR,
}


@dataclass(frozen=True)
class Scenario:
    """Everything that defines one simulation run. Immutable; validated on construction.

    Defaults are the paper's experiment (SPEC §1–§2): a 4 × 4 grid, 40-cell links, q = 540
    veh/h at every entry, 20 % slow vehicles, 3 h. The readings (``keep_clear`` and the
    controllers' reading options) left unset take their default by the defaults rule
    (:mod:`core.readings`: the paper's on the paper's network, the physical ones beyond it);
    the built scenario holds the values used, and :meth:`replace` decides them again for a
    changed network unless they were set.
    """

    grid: tuple[int, int] = (4, 4)          # (rows of west–east streets, columns of north–south streets)
    link_cells: int = 40                     # cells per link, entry and exit links included
    q: float = 540.0                         # demand per network entry, veh/h
    slow_fraction: float = 0.2               # share f of slow vehicles
    p_fast: float = 0.2                      # braking probability, fast class
    p_slow: float = 0.8                      # braking probability, slow class
    v_max: int = 2                           # cells/step, both classes
    duration_s: int = 10800
    seed: int = 1
    controller: str = "fixed"
    controller_params: Mapping[str, float] = field(default_factory=dict)
    detection: str = "rvd"                   # "rvd" road-side detectors or "vsn" sensor network
    setup_time_s: int = 5                    # intergreen τ, all red
    min_green_s: int = 5
    record_decisions: bool = False           # keep every decision record of every step
    entry: str = "queue"                     # blocked entry: "queue" (SPEC §1) or "drop" (BBSS's open boundary)
    demand: str = "per_entry"                # q at every entry, or "network": q for the network, split equally
    turn_left: float = 0.0                   # share turning left at each intersection (routes drawn per vehicle)
    turn_right: float = 0.0                  # share turning right; 0 and 0: straight routes (the paper's grid)
    turn_gap_cells: int = 8                  # gap rule: a turn yields to a priority vehicle this close to its line
    stages: str = "two-phase"                # the intersections' control actions: a stage set (core.network.STAGE_SETS)
    pocket_cells: int = 0                    # left-turn pocket before every stop line, cells (0: one shared lane)
    keep_clear: Optional[str] = None         # don't block the box: "cell" (SPEC §1) or "room" (core.stoplines.exit_has_room);
                                             # None: by the defaults rule (core.readings: cell on the paper's network)
    network: Optional[Mapping[str, Any]] = None  # the network (issue 29): None, the grid of the fields above; or a
                                             # spec {"kind": "grid", "rows", "cols", "link_cells", "stages",
                                             # "pocket_cells", "we_links", "ns_links"} (_network_spec)

    def __post_init__(self) -> None:
        set_ = object.__setattr__
        set_(self, "grid", _check_grid(self.grid))
        set_(self, "network", _network_spec(self))
        for name in ("link_cells", "v_max", "duration_s", "seed", "setup_time_s", "min_green_s", "turn_gap_cells",
                     "pocket_cells"):
            set_(self, name, _check_number(name, getattr(self, name), integer=True))
        for name in ("q", "slow_fraction", "p_fast", "p_slow", "turn_left", "turn_right"):
            set_(self, name, _check_number(name, getattr(self, name), integer=False))
        defaulted = [name for name in FIELD_DEFAULTS if getattr(self, name) is None]
        for name in defaulted:   # the defaults rule reads turn_left, turn_right, pocket_cells (checked) and stages
            set_(self, name, field_default(name, self))
        for name, allowed in CHOICES.items():
            check_choice(name, getattr(self, name), allowed)
        for name in ("p_fast", "p_slow"):
            if getattr(self, name) >= self.v_max:
                raise ConfigError(name, f"must be below v_max = {self.v_max}, or vehicles would never move "
                                        f"(got {getattr(self, name)!r})")
        if self.turn_left + self.turn_right > 1.0:
            raise ConfigError("turn_right", f"turn_left + turn_right must be at most 1 (got {self.turn_left!r} + "
                                            f"{self.turn_right!r})")
        if self.turn_gap_cells < self.v_max:
            raise ConfigError("turn_gap_cells", f"must be at least v_max = {self.v_max}, or a priority vehicle could "
                                                f"enter the box with a yielding one (got {self.turn_gap_cells!r})")
        shortest, link = self.shortest_link, "link_cells" if self.network is None else "the shortest link"
        if self.pocket_cells > 0 and self.pocket_cells > shortest - 2:
            raise ConfigError("pocket_cells", f"must leave 2 cells of the link before the pocket: at most "
                                              f"{link} − 2 = {shortest - 2} (got {self.pocket_cells!r})")
        if self.keep_clear == "room" and shortest < 4:
            default = (" ('room' is the default beyond the paper's network; set keep_clear = 'cell' for shorter "
                       "links)") if "keep_clear" in defaulted else ""
            raise ConfigError("keep_clear", f"'room' needs links of at least 4 cells (the exit cell and one for "
                                            f"each of up to three vehicles in the box; got {link} = "
                                            f"{shortest}){default}")
        if not isinstance(self.record_decisions, bool):
            raise ConfigError("record_decisions", f"must be true or false (got {self.record_decisions!r})")
        if self.record_decisions and self.duration_s * self.n_intersections > MAX_DECISION_HISTORY:
            raise ConfigError("record_decisions",
                              f"the history of {self.duration_s} s × {self.n_intersections} intersections exceeds "
                              f"{MAX_DECISION_HISTORY:,} intersection-steps (about "
                              f"{MAX_DECISION_HISTORY * 40 // 2**20} MiB); shorten the run or use a smaller grid")
        spec = registry.get(self.controller)  # raises ConfigError("controller", ...)
        if self.stages not in spec.stage_sets:
            raise ConfigError("stages", f"controller '{self.controller}' controls {' and '.join(spec.stage_sets)} "
                                        f"signals so far (got {self.stages!r}; fixed and maxpressure control every "
                                        f"stage set)")
        if self.pocket_cells > 0 and not spec.pockets:
            runs = ", ".join(n for n in registry.names() if registry.get(n).pockets)
            raise ConfigError("pocket_cells", f"controller '{self.controller}' cannot see turn pockets yet (its "
                                              f"observation of a pocket is not built); {runs} run them "
                                              f"(got {self.pocket_cells!r})")
        given = set(self.controller_params) if isinstance(self.controller_params, Mapping) else set()
        set_(self, "controller_params", _FrozenParams(spec.validate_params(self.controller_params, self)))
        # what the defaults rule decided (not part of the value: equality, hashing and to_dict ignore it)
        set_(self, "_defaulted", frozenset(defaulted))
        set_(self, "_defaulted_params", frozenset(set(self.controller_params) - given))

    # ----------------------------------------------------------------------------------
    @property
    def defaulted_fields(self) -> frozenset:
        """The reading fields (core.readings.FIELD_DEFAULTS) the defaults rule decided here."""
        return self._defaulted

    @property
    def defaulted_params(self) -> frozenset:
        """The controller parameters left to their defaults here (the rule decides the readings among them)."""
        return self._defaulted_params

    @property
    def rows(self) -> int:
        return self.grid[0]

    @property
    def cols(self) -> int:
        return self.grid[1]

    @property
    def shortest_link(self) -> int:
        """Cells of the shortest link: ``link_cells`` on the paper's grid, the least of
        ``network``'s ``we_links`` and ``ns_links`` on a grid of uneven blocks."""
        if self.network is None:
            return self.link_cells
        return min(self.network["we_links"] + self.network["ns_links"])

    @property
    def n_intersections(self) -> int:
        return self.grid[0] * self.grid[1]

    @property
    def n_entries(self) -> int:
        return 2 * (self.grid[0] + self.grid[1])

    @property
    def entry_probability(self) -> float:
        """Probability of an arrival per entry and second: q / 3600 with q per entry, q / 3600
        / (number of entries) with q for the whole network (``demand``)."""
        per_entry = self.q if self.demand == "per_entry" else self.q / self.n_entries
        return per_entry / 3600.0

    def replace(self, **changes: Any) -> "Scenario":
        """A new validated scenario with some fields changed. A reading that the defaults rule
        decided here (not set) is decided again for the new scenario; a reading set stays."""
        data = self.to_dict()
        for name in self._defaulted:
            del data[name]
        data["controller_params"] = {k: v for k, v in data["controller_params"].items()
                                     if k not in self._defaulted_params}
        data.update(changes)
        if "controller" in changes and "controller_params" not in changes:
            data["controller_params"] = {}
        return Scenario.from_dict(data)

    def to_dict(self) -> dict:
        data = {f.name: getattr(self, f.name) for f in dataclasses.fields(self)}
        data["grid"] = list(self.grid)
        data["controller_params"] = dict(self.controller_params)
        if self.network is not None:
            data["network"] = {k: list(v) if isinstance(v, tuple) else v for k, v in self.network.items()}
        return data

    @classmethod
    def from_dict(cls, data: Mapping[str, Any]) -> "Scenario":
        """Build from a plain mapping (JSON); unknown keys are refused by name."""
        if not isinstance(data, Mapping):
            raise ConfigError("scenario", f"must be an object (got {type(data).__name__})")
        known = {f.name for f in dataclasses.fields(cls)}
        for key in data:
            if key not in known:
                raise ConfigError(str(key), f"unknown field; known fields: {', '.join(sorted(known))}")
        return cls(**dict(data))

    @classmethod
    def from_stored(cls, data: Mapping[str, Any]) -> "Scenario":
        """The scenario of a stored run (``RunSpec.scenario``, a row's ``scenario``): a field or
        reading parameter it lacks was stored before it existed, so it takes the value it had
        then (:data:`KEY_NEUTRAL`, :data:`KEY_NEUTRAL_PARAMS`: the run that the row's key names),
        not the defaults rule's. Everything else as :meth:`from_dict`."""
        if not isinstance(data, Mapping):
            return cls.from_dict(data)
        data = dict(data)
        for name, value in KEY_NEUTRAL.items():
            data.setdefault(name, value)
        spec = registry.get(data.get("controller", "fixed"))
        params = data.get("controller_params", {})
        if isinstance(params, Mapping):
            declared = {p.name for p in spec.params}
            data["controller_params"] = {**{k: v for k, v in KEY_NEUTRAL_PARAMS.items() if k in declared}, **params}
        return cls.from_dict(data)


def paper_readings(scenario: Scenario) -> Scenario:
    """``scenario`` with every reading that the defaults rule decides (:mod:`core.readings`) set
    to the paper's value: ``keep_clear = cell`` and each reading option of its controller at its
    paper default (``empty_stage = hold``, ``pocket_queues = apart``, max-pressure's ``variant =
    varaiya``). On the paper's network it is ``scenario`` itself; beyond it, the design as it was
    run before issue 28 (the committed turns stores; their run keys)."""
    spec = registry.get(scenario.controller)
    params = {**scenario.controller_params,
              **{p.name: p.default for p in spec.params if getattr(p, "physical", None) is not None}}
    return scenario.replace(controller_params=params, **{name: paper for name, (paper, _) in FIELD_DEFAULTS.items()})


class _FrozenParams(dict):
    """A read-only dict, so that a frozen Scenario stays frozen."""

    def _readonly(self, *args, **kwargs):
        raise TypeError("scenario parameters are read-only; use Scenario.replace()")

    __setitem__ = __delitem__ = clear = pop = popitem = setdefault = update = _readonly  # type: ignore

    def __hash__(self) -> int:  # type: ignore[override]
        return hash(tuple(sorted(self.items())))


NETWORK_KINDS = ("grid",)   # a file or an uploaded description come with the import step (issue 31)
_GRID_KEYS = ("rows", "cols", "link_cells", "stages", "pocket_cells", "we_links", "ns_links")
_FIELD_DEFAULT = {f.name: f.default for f in dataclasses.fields(Scenario)}


def _network_spec(s: "Scenario") -> Optional[Mapping]:
    """``s.network`` read into the scenario's grid fields (issue 29, item 8): a grid spec sets
    ``grid``, ``link_cells``, ``stages`` and ``pocket_cells`` (each must agree with the field where
    both are given), and what those fields cannot say — links of their own lengths — stays in
    ``network`` as ``{"kind": "grid", "we_links": [...], "ns_links": [...]}`` (``link_cells`` then
    the longest). A plain grid's spec is its fields: ``network`` is None and the run key the
    grid's."""
    spec = s.network
    if spec is None:
        return None
    if not isinstance(spec, Mapping):
        raise ConfigError("network", f"must be an object with a 'kind' (got {type(spec).__name__})")
    kind = spec.get("kind")
    if kind not in NETWORK_KINDS:
        raise ConfigError("network.kind", f"must be one of {', '.join(NETWORK_KINDS)} (got {kind!r}; network files "
                                          "and uploaded descriptions come with the import step)")
    for key in spec:
        if key != "kind" and key not in _GRID_KEYS:
            raise ConfigError(f"network.{key}", f"unknown key; a grid spec has {', '.join(_GRID_KEYS)}")
    set_ = object.__setattr__
    given = {"grid": (spec.get("rows", s.grid[0]), spec.get("cols", s.grid[1]))}
    for key in ("link_cells", "stages", "pocket_cells"):
        if key in spec:
            given[key] = spec[key]
    if "rows" in spec or "cols" in spec:
        given["grid"] = _check_grid(list(given["grid"]))
    for name, value in given.items():
        current = getattr(s, name)
        if current != _FIELD_DEFAULT[name] and current != value:
            shown = (f"{value[0]}x{value[1]}", f"{current[0]}x{current[1]}") if name == "grid" else (value, current)
            raise ConfigError(f"network.{'rows' if name == 'grid' else name}",
                              f"says {shown[0]!r}, but the scenario's {name} is {shown[1]!r}: give one of them")
        set_(s, name, value)
    link = _check_number("link_cells", s.link_cells, integer=True)
    rows, cols = s.grid
    links = {}
    for key, n, along in (("we_links", cols + 1, "west–east"), ("ns_links", rows + 1, "north–south")):
        value = spec.get(key)
        if value is None:
            links[key] = (link,) * n
            continue
        if not isinstance(value, (list, tuple)) or len(value) != n:
            raise ConfigError(f"network.{key}", f"must be {n} link lengths, the links along every {along} street "
                                                f"of a {rows}x{cols} grid (got {value!r})")
        lo, hi, unit = LIMITS["link_cells"]
        links[key] = tuple(check_number(f"network.{key}[{k}]", v, lo, hi, unit, True) for k, v in enumerate(value))
    every = set(links["we_links"] + links["ns_links"])
    if len(every) == 1:                       # a plain grid: its fields say it all
        set_(s, "link_cells", every.pop())
        return None
    longest = max(every)
    if "link_cells" in spec and spec["link_cells"] != longest and "we_links" in spec and "ns_links" in spec:
        raise ConfigError("network.link_cells", f"says {spec['link_cells']!r}, but the longest of we_links and "
                                                f"ns_links is {longest}: leave it out")
    set_(s, "link_cells", longest)
    return _FrozenParams(kind="grid", **links)   # read-only, tuples inside: the Scenario stays hashable


def _check_number(name: str, value: Any, integer: bool) -> float | int:
    lo, hi, unit = LIMITS[name]
    return check_number(name, value, lo, hi, unit, integer)


# ROWSxCOLS: ASCII digits only (str.isdigit() would take "²" and "٤"), at most 6 each (the
# number then fits int() whatever its length limit).
_GRID_TEXT = re.compile(r"\s*([0-9]{1,6})\s*[xX]\s*([0-9]{1,6})\s*")


def _check_grid(value: Any) -> tuple[int, int]:
    lo, hi, unit = LIMITS["grid"]
    if isinstance(value, str):
        match = _GRID_TEXT.fullmatch(value)
        if match is None:
            shown = value if len(value) <= 40 else value[:40] + "…"
            raise ConfigError("grid", f"must look like ROWSxCOLS in ASCII digits, e.g. 4x4 (got {shown!r})")
        value = (int(match[1]), int(match[2]))
    if not isinstance(value, (tuple, list)) or len(value) != 2:
        raise ConfigError("grid", f"must be two integers [rows, cols] (got {value!r})")
    out = []
    for n in value:
        if isinstance(n, bool) or not isinstance(n, int) or not (lo <= n <= hi):
            raise ConfigError("grid", f"rows and cols must be integers between {lo} and {hi} {unit} (got {value!r})")
        out.append(int(n))
    return (out[0], out[1])
