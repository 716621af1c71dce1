"""What the service says back about what it was sent: short, safely encoded excerpts.

Every message that may quote a client's input (validation errors of the REST API and of the
live WebSocket, limit errors) goes through :func:`clean_msg`, and every ``loc`` part through
:func:`clean_loc`, so that a refusal

- never echoes more than a short excerpt of a value (a 50 MB string is quoted by its first
  characters and its length; a 400-digit integer likewise),
- is always encodable as UTF-8 (a lone surrogate, legal in JSON text as ``"\\ud800"``, is
  written as the six characters ``\\ud800``).

:func:`screen_grid` is the service's check of a grid given as text (``"4x4"``): ASCII digits
only, few of them, before the simulator's own validation sees it.
"""

from __future__ import annotations

import re
from typing import Any, Iterable, Mapping, Optional

MAX_MSG = 400          # characters of a message, at most
MAX_TOKEN = 60         # characters of one unbroken run of non-blanks (an echoed value), at most
MAX_LOC_PART = 64      # characters of one part of a ``loc``
GRID_PATTERN = r"^\s*[0-9]{1,6}\s*[xX]\s*[0-9]{1,6}\s*$"   # a grid as text: ASCII digits only
GRID_TEXT = re.compile(GRID_PATTERN)

_LONG_TOKEN = re.compile(r"\S{%d,}" % (MAX_TOKEN + 1))


def encodable(text: str) -> str:
    """``text`` with every character UTF-8 cannot encode (lone surrogates) written as ``\\udXXX``."""
    try:
        text.encode("utf-8")
        return text
    except UnicodeEncodeError:
        return text.encode("utf-8", "backslashreplace").decode("utf-8")


def _cut(text: str, keep: int) -> str:
    return f"{text[:keep]}… ({len(text)} characters)"


def clean_msg(msg: Any, limit: int = MAX_MSG) -> str:
    """A message safe to send back: encodable, no echoed run longer than ``MAX_TOKEN``
    characters, at most about ``limit`` characters in all."""
    text = encodable(str(msg))
    text = _LONG_TOKEN.sub(lambda m: _cut(m.group(0), MAX_TOKEN // 2), text)
    if len(text) > limit:
        text = f"{text[:limit - 40]} … ({len(text) - limit + 40} characters left out)"
    return text


def clean_loc(loc: Iterable[Any]) -> list:
    """The parts of a ``loc`` (field names, list indexes), each short and encodable."""
    out = []
    for part in loc:
        if isinstance(part, bool) or not isinstance(part, (int, str)):
            part = str(part)
        if isinstance(part, int):
            out.append(part if abs(part) < 10**9 else excerpt(part))
            continue
        part = encodable(part)
        out.append(part if len(part) <= MAX_LOC_PART else _cut(part, MAX_LOC_PART // 2))
    return out


def excerpt(value: Any, limit: int = 40) -> str:
    """A short, encodable rendering of a client's value, for a message: ``'abc'``, ``12``,
    ``'aaaa…' (50000000 characters)``, ``an integer of 400 digits``."""
    if isinstance(value, int) and not isinstance(value, bool):
        if abs(value) >= 10**limit:
            # str() of an int over 4300 digits raises; the digit count comes from bit_length
            digits = len(str(abs(value))) if value.bit_length() < 14000 else f"about {int(value.bit_length() * 0.30103)}"
            return f"an integer of {digits} digits"
        return str(value)
    if isinstance(value, str):
        shown = value if len(value) <= limit else value[:limit]
        text = encodable(repr(shown))
        return text if len(value) <= limit else f"{text[:-1]}…' ({len(value)} characters)"
    text = encodable(repr(value)) if isinstance(value, (float, bool, type(None))) else type(value).__name__
    return text if len(text) <= limit else _cut(text, limit)


def screen_grid(scenario: Any, vary: Optional[Mapping] = None, loc: tuple = ("body",)) -> Optional[tuple]:
    """``(loc, message)`` for the first grid given as text that is not ``ROWSxCOLS`` in ASCII
    digits (at most 6 each) — in the scenario or in ``vary["grid"]`` —, else None. (Python's
    ``int`` reads ``"٤"`` as 4 and ``str.isdigit`` accepts ``"²"``: the service takes neither.)"""
    def bad(value: Any) -> bool:
        return isinstance(value, str) and GRID_TEXT.match(value) is None

    def message(field: str, value: str) -> str:
        return (f"{field}: must look like ROWSxCOLS in ASCII digits, e.g. 4x4, or be [rows, cols] "
                f"(got {excerpt(value)})")

    if isinstance(scenario, Mapping) and bad(scenario.get("grid")):
        return [*loc, "scenario", "grid"], message("grid", scenario["grid"])
    values = vary.get("grid") if isinstance(vary, Mapping) else None
    if isinstance(values, list):
        for value in values:
            if bad(value):
                return [*loc, "vary", "grid"], message("vary.grid", value)
    return None
