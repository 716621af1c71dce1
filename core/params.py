"""Parameters and their validation: one rule for every number and every named option.

:class:`ConfigError` names the offending field; :func:`check_number` and :func:`check_choice`
are the only checks of a value against a range or a set of names, used by the scenario's
fields (:mod:`core.config`, from its ``LIMITS`` and ``CHOICES`` tables) and by the
controllers' parameters (:class:`Param`, :class:`Choice`), so every message reads alike:
``q: must be between 0 and 3600 veh/h (got -5)``.
"""

from __future__ import annotations

import dataclasses
import math
from dataclasses import dataclass
from typing import Any, Optional

from core.readings import physical_defaults


class ConfigError(ValueError):
    """A scenario or controller parameter is invalid.

    ``field`` is the dotted name of the offending field (``q``,
    ``controller_params.cycle_s``); ``str(err)`` is a full sentence naming it.
    """

    def __init__(self, field_name: str, message: str):
        self.field = field_name
        self.message = message
        super().__init__(f"{field_name}: {message}")

    def __reduce__(self):  # keeps field and message across processes (pickling)
        return (ConfigError, (self.field, self.message))


def fmt_number(x: float) -> str:
    """A limit as people write it: 3600, not 3600.0."""
    return str(int(x)) if float(x).is_integer() else repr(x)


def check_number(name: str, value: Any, minimum: float, maximum: float, unit: str = "",
                 integer: bool = False) -> float | int:
    """``value`` as an int (``integer``) or a float if it is a number in [minimum, maximum],
    else ConfigError naming the field, the range and its unit."""
    kind = "an integer" if integer else "a number"
    if isinstance(value, bool) or not isinstance(value, (int, float)):
        raise ConfigError(name, f"must be {kind} (got {value!r})")
    if integer and isinstance(value, float) and math.isfinite(value) and not value.is_integer():
        raise ConfigError(name, f"must be an integer (got {value!r})")
    finite = isinstance(value, int) or math.isfinite(value)   # an int of any size is finite
    if not finite or not (minimum <= value <= maximum):
        shown = repr(value) if not isinstance(value, int) or abs(value) < 10**30 else f"an integer of {len(str(abs(value)))} digits"
        raise ConfigError(name, f"must be between {fmt_number(minimum)} and {fmt_number(maximum)}"
                                f"{' ' + unit if unit else ''} (got {shown})")
    return int(value) if integer else float(value)


def check_choice(name: str, value: Any, allowed: tuple) -> str:
    """``value`` if it is one of ``allowed``, else ConfigError naming the field and the choices."""
    if not isinstance(value, str) or value not in allowed:
        raise ConfigError(name, f"must be one of {', '.join(allowed)} (got {value!r})")
    return value


@dataclass(frozen=True)
class Param:
    """One numeric parameter of a controller: name, default, inclusive range, meaning."""

    name: str
    default: float
    minimum: float
    maximum: float
    description: str
    integer: bool = False
    unit: str = ""

    def validate(self, value: Any, prefix: str = "controller_params") -> float:
        return check_number(f"{prefix}.{self.name}", value, self.minimum, self.maximum, self.unit, self.integer)

    def default_for(self, scenario: Any) -> float:
        """The default (a number's does not depend on the network)."""
        return self.default

    def to_dict(self) -> dict:
        return dataclasses.asdict(self)


@dataclass(frozen=True)
class Choice:
    """One named-option parameter of a controller (a reading the paper leaves open): name,
    default, the allowed values, meaning. Kernels get the option's index (:meth:`index`).

    ``physical``: the default beyond the paper's network (:func:`core.readings.physical_defaults`:
    turns, a stage set other than two-phase, pockets), where it differs from ``default``, the
    paper's reading; None where one default holds everywhere."""

    name: str
    default: str
    choices: tuple
    description: str
    physical: Optional[str] = None

    def __post_init__(self) -> None:
        for value in (self.default, self.physical):
            if value is not None and value not in self.choices:
                raise ValueError(f"{self.name}: default {value!r} is not one of {self.choices}")

    def validate(self, value: Any, prefix: str = "controller_params") -> str:
        return check_choice(f"{prefix}.{self.name}", value, self.choices)

    def default_for(self, scenario: Any) -> str:
        """The default for ``scenario``: ``physical`` where the defaults rule
        (:func:`core.readings.physical_defaults`) says so, else the paper's ``default``."""
        if self.physical is not None and physical_defaults(scenario):
            return self.physical
        return self.default

    def index(self, value: str) -> int:
        return self.choices.index(value)

    def to_dict(self) -> dict:
        out = dataclasses.asdict(self)
        out["choices"] = list(self.choices)
        if self.physical is None:
            del out["physical"]
        return out
