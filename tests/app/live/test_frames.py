"""The live wire format is written once (app/live/frames.py): docs/api.md shows the same tables,
and the messages a session sends have exactly their fields, with their types."""

from __future__ import annotations

import base64
import json
from pathlib import Path

import numpy as np
import pytest

from app.live import LiveSession, frames
from core.config import Scenario

DOC = Path(__file__).resolve().parents[3] / "docs" / "api.md"
JSON_TYPES = {"string": str, "integer": int, "number": (int, float), "boolean": bool, "array": list, "object": dict,
              "number or null": (int, float, type(None)), "integer or null": (int, type(None))}


def doc_section() -> str:
    text = DOC.read_text()
    return text[text.index("### Messages from the server"):text.index("### Commands to the server")]


def doc_table(section: str, part: str) -> list[tuple[str, ...]]:
    """The rows of the table under ``#### <caption of part>``."""
    head = f"#### {frames.CAPTIONS[part]}\n"
    assert head in section, f"docs/api.md has no heading {head.strip()!r}"
    lines = section[section.index(head) + len(head):].lstrip("\n").splitlines()
    assert lines[0] == "| field | type | meaning |", lines[0]
    rows = []
    for line in lines[2:]:
        if not line.startswith("|"):
            break
        rows.append(tuple(cell.strip() for cell in line.strip()[1:-1].split(" | ")))
    return rows


@pytest.mark.parametrize("part", list(frames.TABLES))
def test_the_docs_table_is_the_python_table(part):
    """If this fails, paste the output of
    ``python -c "from app.live.frames import markdown; print(markdown(), end='')"``
    into docs/api.md ("Messages from the server")."""
    assert doc_table(doc_section(), part) == frames.markdown_rows(part)


def test_the_docs_name_every_wire_dtype():
    section = " ".join(doc_section().split())
    for name, dtype in frames.ARRAY_TYPES.items():
        assert f"`{name}` {np.dtype(dtype).name}" in section, name
    types = {f.type for fields in frames.TABLES.values() for f in fields}
    assert types <= set(frames.ARRAY_TYPES) | set(JSON_TYPES), types - set(frames.ARRAY_TYPES) - set(JSON_TYPES)


def check(part: str, message: dict, arrays: dict) -> None:
    """``message`` has exactly the part's fields, each of its type; arrays decoded into ``arrays``."""
    assert list(message) == [f.name for f in frames.TABLES[part]]
    for f in frames.TABLES[part]:
        value = message[f.name]
        if f.is_array:
            arrays[f.name] = np.frombuffer(base64.b64decode(value), np.dtype(frames.ARRAY_TYPES[f.type]).newbyteorder("<"))
        else:
            assert isinstance(value, JSON_TYPES[f.type]) and not (f.type == "integer" and isinstance(value, bool)), \
                (part, f.name, value)


@pytest.mark.parametrize("compare", [False, True])
def test_hello_and_frames_have_exactly_the_fields_of_the_tables(compare):
    base = Scenario(grid=(2, 3), link_cells=20, duration_s=600, controller="soc2m")
    session = LiveSession([base, base.replace(controller="fixed")] if compare else [base], paused=True)
    hello = json.loads(json.dumps(session.hello()))
    arrays: dict = {}
    check("hello", hello, arrays)
    assert hello["layout"] == frames.layout()
    n_int, m = hello["n_intersections"], len(hello["actions"])
    assert arrays["cell_xy"].size == 2 * hello["n_cells"] and arrays["appr_cell"].size == 4 * n_int
    session.advance(130)
    frame = json.loads(session.snapshot().text())
    check("frame", frame, {})
    assert len(frame["runs"]) == (2 if compare else 1)
    for run in frame["runs"]:
        arrays = {}
        check("run", run, arrays)
        check("measures", run["measures"], {})
        assert arrays["veh_cell"].size == arrays["veh_cls"].size == run["n_veh"] > 0
        for name in ("sig_action", "sig_setup", "dec_t", "dec_chosen", "dec_certain"):
            assert arrays[name].size == n_int, name
        for name in ("dec_lo", "dec_hi", "dec_win"):
            assert arrays[name].size == n_int * m, name


def test_the_encoder_refuses_a_field_not_in_the_tables():
    values = {f.name: 0 for f in frames.MEASURE_FIELDS}
    frames.encode("measures", values)
    with pytest.raises(ValueError, match=r"\['switches'\] missing"):
        frames.encode("measures", {k: v for k, v in values.items() if k != "switches"})
    with pytest.raises(ValueError, match=r"\['extra'\] not in app/live/frames.py"):
        frames.encode("measures", {**values, "extra": 1})
