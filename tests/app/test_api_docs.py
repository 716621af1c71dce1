"""docs/api.md's tour: every ``sh`` block runs, in order, against a live server."""

from __future__ import annotations

import json
import re
import subprocess
from pathlib import Path

import pytest

REPO = Path(__file__).resolve().parents[2]
DOC = REPO / "docs" / "api.md"


def sh_blocks() -> list[str]:
    return re.findall(r"^```sh\n(.*?)^```", DOC.read_text(), flags=re.S | re.M)


def json_objects(text: str) -> list:
    """The JSON values printed one after the other (curl adds no newline)."""
    decoder, out, i = json.JSONDecoder(), [], 0
    while i < len(text.rstrip()):
        obj, i = decoder.raw_decode(text, i)
        out.append(obj)
        while i < len(text) and text[i].isspace():
            i += 1
    return out


def test_the_doc_has_a_tour():
    blocks = sh_blocks()
    assert len(blocks) >= 10
    text = "\n".join(blocks)
    for route in ("/api/health", "/api/controllers", "/api/jobs/1/events", "/api/jobs/1/results",
                  "format=csv", "figure.png", "-X DELETE"):
        assert route in text


@pytest.mark.skipif(subprocess.run(["which", "curl"], capture_output=True).returncode != 0, reason="no curl")
def test_every_curl_example_works_against_a_live_server(live_server, tmp_path):
    server = live_server(SOCSIM_WORKERS=1)
    outputs = []
    for block in sh_blocks():
        script = block.replace("http://127.0.0.1:8000", server.url)
        proc = subprocess.run(["bash", "-euo", "pipefail", "-c", script], cwd=tmp_path, capture_output=True,
                              text=True, timeout=180)
        assert proc.returncode == 0, f"{block}\n--- stdout\n{proc.stdout}\n--- stderr\n{proc.stderr}"
        outputs.append(proc.stdout)
    by_block = dict(zip(sh_blocks(), outputs))
    assert json.loads(next(o for b, o in by_block.items() if "/api/health" in b))["status"] == "ok"
    events = next(o for b, o in by_block.items() if "/events" in b)
    assert "event: end" in events and '"status": "done"' in events
    results = json.loads(next(o for b, o in by_block.items() if b.strip().endswith("/api/jobs/1/results")))
    assert len(results["points"]) == 4 and results["done_runs"] == 12
    assert (tmp_path / "figure.png").read_bytes()[:4] == b"\x89PNG"
    assert len((tmp_path / "job-1.csv").read_text().splitlines()) == 13
    error = json.loads(next(o for b, o in by_block.items() if '"q": -5' in b))
    assert error["detail"][0]["loc"] == ["body", "scenario", "q"]
    cancelled = json_objects(next(o for b, o in by_block.items() if "-X DELETE" in b))[-1]
    assert cancelled["id"] == 2 and cancelled["status"] in ("cancelled", "running")
