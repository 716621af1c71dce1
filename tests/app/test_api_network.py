"""/api/network/*: the schema, the grid as a description, and a check that names the element."""

from __future__ import annotations

import json
from pathlib import Path

from core.network.builders import grid

SCHEMA = json.loads((Path(__file__).resolve().parents[2] / "core" / "network" / "schema.json").read_text())


def test_the_schema_is_served(client):
    assert client.get("/api/network/schema").json() == SCHEMA


def test_the_grid_is_the_builders(client):
    r = client.get("/api/network/grid", params={"rows": 2, "cols": 3, "stages": "lead-lefts", "pocket_cells": 8,
                                                "turn_left": 0.2, "q": 360})
    assert r.status_code == 200
    assert r.json() == grid(2, 3, 40, "lead-lefts", 8, q=360, turn_left=0.2).to_dict()


def test_a_bad_grid_query_is_refused_with_the_field_named(client, settings):
    r = client.get("/api/network/grid", params={"stages": "four-way"})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "stages"]
    r = client.get("/api/network/grid", params={"rows": settings.max_grid + 1})
    assert r.status_code == 422 and r.json()["detail"][0]["loc"] == ["query", "rows"]
    assert "max_grid" in r.json()["detail"][0]["msg"]
    r = client.get("/api/network/grid", params={"turn_left": 0.7, "turn_right": 0.6})
    assert r.status_code == 422 and "turn" in r.json()["detail"][0]["msg"]


def test_a_description_is_checked(client):
    d = grid(1, 2, 10)
    r = client.post("/api/network/check", json=d.to_dict())
    assert r.status_code == 200 and r.json() == {**d.summary(), "runs": True, "lanes": 6, "cells": 14 * 10 + 2 * 4,
                                                 "stages": "two-phase", "folded": []}
    assert r.json()["junctions"] == {"signal": 2} and r.json()["connections"] == 24


def test_a_description_beyond_todays_kernels_is_checked_and_says_why_it_does_not_run(client):
    from core.network.synthetic import FIXTURES

    r = client.post("/api/network/check", json=FIXTURES["five_arm"]().to_dict())
    assert r.status_code == 200
    body = r.json()
    assert body["runs"] is False and body["field"] == "network.connections[2] 'in-F0_0>F-out7_0'"
    assert "a second straight movement from lane" in body["limit"]
    for runs in ("t_junction", "priority_beside_right_before_left", "all_way_stop"):   # no signal: they run
        r = client.post("/api/network/check", json=FIXTURES[runs]().to_dict())
        assert r.status_code == 200 and r.json()["runs"] is True and r.json()["folded"] == [], runs
    r = client.post("/api/network/check", json=FIXTURES["corridor_with_nodes"]().to_dict())
    assert r.json()["runs"] is True and r.json()["folded"] == ["N1", "N2"]


def test_a_bad_description_is_refused_with_the_element_named(client):
    data = grid(1, 2, 10).to_dict()
    data["connections"][5]["from_lane"] = "nowhere_0"
    r = client.post("/api/network/check", json=data)
    assert r.status_code == 422
    (err,) = r.json()["detail"]
    assert err["loc"][0] == "body" and err["loc"][1].startswith("connections[5]")
    assert "from_lane: no lane 'nowhere_0'" in err["msg"]
    for body in ([], 3, {"format": "socsim-network"}):
        r = client.post("/api/network/check", json=body)
        assert r.status_code == 422, body
