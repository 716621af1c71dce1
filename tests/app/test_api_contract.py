"""The REST contract through httpx (FastAPI's TestClient): shapes, status codes, errors that
name the field, limits that name their setting, nothing stored by a refused request."""

from __future__ import annotations

import csv
import io
import json

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import make_settings, wait_status

TINY = {"grid": [1, 1], "duration_s": 300, "controller": "fixed"}


def submit(client, body, **kw):
    return client.post("/api/jobs", json=body, **kw)


def test_health_reports_status_version_and_the_kernels(client):
    import core
    from core.controllers import registry

    r = client.get("/api/health")
    assert r.status_code == 200
    body = r.json()
    assert body["status"] == "ok" and body["version"] == core.__version__
    kernels = body["kernels"]   # the test settings turn the warm-up off (SOCSIM_WARMUP=off)
    assert set(kernels) == {"state", "controller", "detection", "done", "eta_s", "reason", "ready", "pending"}
    assert kernels["state"] == "off" and kernels["pending"] == {} and set(kernels["ready"]) <= set(registry.names())
    schema = client.get("/openapi.json").json()["components"]["schemas"]
    assert schema["KernelsHealth"]["properties"]["state"]["enum"] == ["ready", "compiling", "failed", "off"]
    assert [e["state"] for e in schema["KernelsHealth"]["examples"]] == ["compiling", "ready", "failed"]
    assert "kernels" in schema["Health"]["required"] and "detail" in schema["JobPublic"]["properties"]


def test_controllers_list_names_descriptions_and_parameter_defaults(client):
    from core.controllers import registry

    body = client.get("/api/controllers").json()
    assert [c["name"] for c in body] == registry.names()
    fixed = next(c for c in body if c["name"] == "fixed")
    assert fixed["description"]
    assert {"name", "default", "minimum", "maximum", "description", "unit", "integer"} <= set(fixed["params"][0])
    soc2m = {p["name"]: p for p in next(c for c in body if c["name"] == "soc2m")["params"]}
    assert soc2m["window"]["choices"] == ["interval", "queue"] and soc2m["window"]["default"] == "interval"
    assert soc2m["horizon"]["choices"] == ["stream", "common"]
    sotl = {p["name"]: p for p in next(c for c in body if c["name"] == "sotl")["params"]}
    assert sotl["platoon_count"]["default"] == "moving"


def test_scenario_schema_names_the_readings_with_their_choices(client):
    fields = {f["name"]: f for f in client.get("/api/scenario").json()["fields"]}
    assert fields["entry"]["choices"] == ["queue", "drop"] and fields["entry"]["default"] == "queue"
    assert fields["demand"]["choices"] == ["per_entry", "network"] and fields["demand"]["default"] == "per_entry"


def test_results_report_gridlock_and_setup_share(client):
    r = submit(client, {"scenario": {**TINY, "q": 360}, "runs": 2})
    assert r.status_code == 202, r.text
    job_id = r.json()["id"]
    assert wait_status(client, job_id)["status"] == "done"
    points = client.get(f"/api/jobs/{job_id}/results").json()["points"]
    measures = points[0]["measures"]
    assert measures["gridlock_s"]["n"] == 0 and measures["gridlock_s"]["n_missing"] == 2  # no run gridlocked
    assert 0 < measures["setup_share"]["mean"] < 1


def test_single_run_job_runs_to_done_with_results(client):
    r = submit(client, {"scenario": TINY, "runs": 1})
    assert r.status_code == 202, r.text
    job = r.json()
    assert job["status"] == "queued" and job["points"] == 1 and job["total_runs"] == 1
    assert r.headers["location"] == f"/api/jobs/{job['id']}"
    done = wait_status(client, job["id"])
    assert done["status"] == "done" and done["done_runs"] == 1 and done["progress"] == 1.0
    assert done["started_at"] and done["finished_at"] and done["error"] is None
    res = client.get(f"/api/jobs/{job['id']}/results").json()
    assert res["done_runs"] == 1 and len(res["points"]) == 1
    delay = res["points"][0]["measures"]["avg_delay_s"]
    assert delay["n"] == 1 and delay["mean"] > 0


def test_sweep_points_runs_ci_and_csv(client):
    body = {"scenario": TINY, "vary": {"q": [180, 540], "controller": ["fixed", "maxpressure"]}, "runs": 3}
    job = submit(client, body).json()
    assert job["points"] == 4 and job["total_runs"] == 12
    assert wait_status(client, job["id"])["status"] == "done"
    res = client.get(f"/api/jobs/{job['id']}/results").json()
    assert [p["point"] for p in res["points"]] == [0, 1, 2, 3]
    assert [(p["values"]["q"], p["values"]["controller"]) for p in res["points"]] == [
        (q, c) for q in (180.0, 540.0) for c in ("fixed", "maxpressure")]
    for point in res["points"]:
        ci = point["measures"]["avg_delay_s"]
        assert point["n"] == 3 and ci["n"] == 3
        assert ci["ci_lo"] <= ci["mean"] <= ci["ci_hi"]
    r = client.get(f"/api/jobs/{job['id']}/results", params={"format": "csv"})
    assert r.status_code == 200 and r.headers["content-type"].startswith("text/csv")
    rows = list(csv.DictReader(io.StringIO(r.text)))
    assert len(rows) == 12 and len({row["key"] for row in rows}) == 12
    assert {"q", "controller", "seed", "avg_delay_s", "by_class.slow.avg_delay_s", "wall_s"} <= set(rows[0])
    # the CSV rows and the JSON summary are the same numbers
    p0 = [float(row["avg_delay_s"]) for row in rows if row["point"] == "0"]
    assert sum(p0) / 3 == pytest.approx(res["points"][0]["measures"]["avg_delay_s"]["mean"])


def test_list_is_paged_newest_first(client):
    ids = [submit(client, {"scenario": TINY}).json()["id"] for _ in range(3)]
    page = client.get("/api/jobs", params={"limit": 2}).json()
    assert page["count"] == 3 and [j["id"] for j in page["data"]] == ids[::-1][:2]
    page2 = client.get("/api/jobs", params={"limit": 2, "offset": 2}).json()
    assert [j["id"] for j in page2["data"]] == ids[:1]


def test_events_stream_progress_then_end(client):
    job = submit(client, {"scenario": TINY, "vary": {"q": [100, 200]}}).json()
    events = []
    with client.stream("GET", f"/api/jobs/{job['id']}/events") as r:
        assert r.headers["content-type"].startswith("text/event-stream")
        for line in r.iter_lines():
            if line.startswith("event:"):
                events.append(line.split(":", 1)[1].strip())
            if line.startswith("data:"):
                last = json.loads(line[5:])
    assert events[-1] == "end" and last["status"] == "done" and last["done_runs"] == 2


def test_unknown_job_is_404(client):
    for path in ("/api/jobs/999", "/api/jobs/999/results", "/api/jobs/999/events", "/api/jobs/999/figure.png"):
        assert client.get(path).status_code == 404, path
    assert client.delete("/api/jobs/999").status_code == 404


def test_cancelling_a_finished_job_is_409(client):
    job = submit(client, {"scenario": TINY}).json()
    wait_status(client, job["id"])
    r = client.delete(f"/api/jobs/{job['id']}")
    assert r.status_code == 409 and "done" in r.json()["detail"]


# -- bad input -------------------------------------------------------------------------------
BAD = [
    ({"scenario": {**TINY, "colour": "red"}}, 422, ["body", "scenario", "colour"], "unknown field"),
    ({"scenario": TINY, "extra": 1}, 422, ["body", "extra"], "Extra inputs"),
    ({"scenario": {**TINY, "q": "lots"}}, 422, ["body", "scenario", "q"], "must be a number"),
    ({"scenario": {**TINY, "q": -1}}, 422, ["body", "scenario", "q"], "between 0 and 3600"),
    ({"scenario": {**TINY, "slow_fraction": 1.5}}, 422, ["body", "scenario", "slow_fraction"], "between 0 and 1"),
    ({"scenario": {**TINY, "controller": "nope"}}, 422, ["body", "scenario", "controller"], "unknown controller"),
    ({"scenario": {**TINY, "controller_params": {"cycle_s": 1}}}, 422,
     ["body", "scenario", "controller_params", "cycle_s"], "between"),
    ({"scenario": {**TINY, "controller": "soc2m", "controller_params": {"window": "guess"}}}, 422,
     ["body", "scenario", "controller_params", "window"], "must be one of interval, queue"),
    ({"scenario": {**TINY, "entry": "vanish"}}, 422, ["body", "scenario", "entry"], "must be one of queue, drop"),
    ({"scenario": {**TINY, "detection": "radar"}}, 422, ["body", "scenario", "detection"],
     "detection: must be one of rvd, vsn (got 'radar')"),
    ({"scenario": {**TINY, "q": 3601}}, 422, ["body", "scenario", "q"], "q: must be between 0 and 3600 veh/h (got 3601)"),
    ({"scenario": {**TINY, "grid": [1]}}, 422, ["body", "scenario", "grid"], "two integers"),
    ({"scenario": TINY, "vary": {"detection": ["vsn", "radar"]}}, 422, ["body", "vary", "detection"],
     "must be one of rvd, vsn"),
    ({"scenario": TINY, "vary": {"seed": [1, 2]}}, 422, ["body", "vary", "seed"], "cannot be varied"),
    ({"scenario": TINY, "runs": 0}, 422, ["body", "runs"], "greater than or equal to 1"),
    ({"scenario": TINY, "runs": "3"}, 422, ["body", "runs"], "integer"),
    ({"scenario": TINY, "runs": 2.5}, 422, ["body", "runs"], "integer"),
    ({"scenario": [1, 2]}, 422, ["body", "scenario"], "dictionary"),
    ({"scenario": TINY, "vary": {"q": 5}}, 422, ["body", "vary", "q"], "list"),
    ({"scenario": TINY, "vary": {"q": [100, -5]}}, 422, ["body", "vary", "q"], "between 0 and 3600"),
    ({"scenario": TINY, "vary": {"colour": [1]}}, 422, ["body", "vary", "colour"], "unknown"),
    ({"scenario": TINY, "vary": {"slow_fraction": [0.5, 2]}}, 422, ["body", "vary", "slow_fraction"], "between"),
    ({"scenario": {**TINY, "grid": [8, 8]}}, 422, ["body", "scenario", "grid"], "SOCSIM_MAX_GRID"),
    ({"scenario": TINY, "vary": {"grid": [[1, 1], [9, 9]]}}, 422, ["body", "vary", "grid"], "SOCSIM_MAX_GRID"),
    ({"scenario": {**TINY, "duration_s": 7200}}, 422, ["body", "scenario", "duration_s"], "SOCSIM_MAX_DURATION_S"),
    ({"scenario": TINY, "runs": 51}, 413, ["body", "runs"], "SOCSIM_MAX_RUNS_PER_JOB"),
    ({"scenario": TINY, "vary": {"q": list(range(30))}, "runs": 2}, 413, ["body", "runs"], "SOCSIM_MAX_RUNS_PER_JOB"),
    ({"scenario": TINY, "vary": {f: list(range(100)) for f in ("q", "seed", "link_cells", "min_green_s")}}, 413,
     ["body", "runs"], "max_runs_per_job"),
    ({"scenario": {**TINY, "record_decisions": True}}, 422, ["body", "scenario", "record_decisions"], "command line"),
]


@pytest.mark.parametrize("body, code, loc, message", BAD, ids=[" ".join(map(str, b[2][1:])) + f" {b[1]}"
                                                                 for b in BAD])
def test_bad_input_names_the_field_and_stores_nothing(client, body, code, loc, message):
    before = client.get("/api/jobs").json()["count"]
    r = submit(client, body)
    assert r.status_code == code, r.text
    detail = r.json()["detail"]
    assert any(d["loc"][:len(loc)] == loc for d in detail), detail
    assert any(message in d["msg"] for d in detail), detail
    assert client.get("/api/jobs").json()["count"] == before


def test_malformed_json_is_422(client):
    r = client.post("/api/jobs", content=b"{not json", headers={"content-type": "application/json"})
    assert r.status_code == 422


def test_too_many_queued_jobs_is_429_naming_the_limit(tmp_path):
    settings = make_settings(tmp_path, max_queued_jobs=2)
    with TestClient(create_app(settings, run_jobs=False)) as client:
        for _ in range(2):
            assert submit(client, {"scenario": TINY}).status_code == 202
        r = submit(client, {"scenario": TINY})
        assert r.status_code == 429 and "SOCSIM_MAX_QUEUED_JOBS" in r.json()["detail"][0]["msg"]
        assert client.get("/api/jobs").json()["count"] == 2


def test_cancel_a_queued_job(tmp_path):
    with TestClient(create_app(make_settings(tmp_path), run_jobs=False)) as client:
        job = submit(client, {"scenario": TINY}).json()
        r = client.delete(f"/api/jobs/{job['id']}")
        assert r.status_code == 202 and r.json()["status"] == "cancelled" and r.json()["finished_at"]
        assert client.delete(f"/api/jobs/{job['id']}").status_code == 409


# -- token, CORS -----------------------------------------------------------------------------
def test_token_guards_every_mutating_route_but_not_reads(tmp_path):
    settings = make_settings(tmp_path, api_token="s3cret")
    with TestClient(create_app(settings, run_jobs=False)) as client:
        assert submit(client, {"scenario": TINY}).status_code == 401
        assert submit(client, {"scenario": TINY}, headers={"Authorization": "Bearer wrong"}).status_code == 401
        assert client.get("/api/jobs").json()["count"] == 0
        ok = submit(client, {"scenario": TINY}, headers={"Authorization": "Bearer s3cret"})
        assert ok.status_code == 202
        job_id = ok.json()["id"]
        assert client.delete(f"/api/jobs/{job_id}").status_code == 401
        assert client.get(f"/api/jobs/{job_id}").status_code == 200
        assert client.delete(f"/api/jobs/{job_id}", headers={"Authorization": "Bearer s3cret"}).status_code == 202
        # every POST/PUT/PATCH/DELETE route in the schema carries the bearer requirement
        for path, ops in client.get("/openapi.json").json()["paths"].items():
            for method, op in ops.items():
                if method in ("post", "put", "patch", "delete"):
                    assert op.get("security"), f"{method} {path}"


def test_cors_is_closed_by_default_and_opens_only_to_configured_origins(tmp_path):
    pre = {"Origin": "http://evil.example", "Access-Control-Request-Method": "POST"}
    with TestClient(create_app(make_settings(tmp_path), run_jobs=False)) as client:
        r = client.options("/api/jobs", headers=pre)
        assert "access-control-allow-origin" not in r.headers
    settings = make_settings(tmp_path, cors_origins=["http://good.example"])
    with TestClient(create_app(settings, run_jobs=False)) as client:
        assert "access-control-allow-origin" not in client.options("/api/jobs", headers=pre).headers
        r = client.options("/api/jobs", headers={**pre, "Origin": "http://good.example"})
        assert r.headers["access-control-allow-origin"] == "http://good.example"


def test_settings_defaults_bind_loopback_and_parse_origins(monkeypatch):
    from app.settings import Settings

    for key in ("SOCSIM_HOST", "SOCSIM_API_TOKEN", "SOCSIM_CORS_ORIGINS", "SOCSIM_DASK_SCHEDULER",
                "SOCSIM_DATABASE_URL"):
        monkeypatch.delenv(key, raising=False)
    s = Settings(_env_file=None)
    assert s.host == "127.0.0.1" and s.port == 8000 and s.cors_origins == [] and s.api_token is None
    assert s.database_url == "sqlite:///./socsim.db" and (s.viser_host, s.viser_port) == ("127.0.0.1", 8080)
    monkeypatch.setenv("SOCSIM_CORS_ORIGINS", "http://a.example, http://b.example")
    monkeypatch.setenv("SOCSIM_MAX_GRID", "8")
    s = Settings(_env_file=None)
    assert s.cors_origins == ["http://a.example", "http://b.example"] and s.max_grid == 8


def test_openapi_documents_every_route_with_examples(client):
    schema = client.get("/openapi.json").json()
    paths = schema["paths"]
    for path in ("/api/health", "/api/controllers", "/api/jobs", "/api/jobs/{job_id}", "/api/jobs/{job_id}/events",
                 "/api/jobs/{job_id}/results", "/api/jobs/{job_id}/figure.png"):
        assert path in paths
    comps = schema["components"]["schemas"]
    assert comps["JobCreate"].get("examples") and comps["JobPublic"].get("examples")
    assert comps["ResultsPublic"].get("examples")


def test_figure_is_the_runners_png_of_the_sweep(client):
    body = {"scenario": TINY, "vary": {"q": [180, 540], "controller": ["fixed", "maxpressure"]}, "runs": 2}
    job = submit(client, body).json()
    wait_status(client, job["id"])
    r = client.get(f"/api/jobs/{job['id']}/figure.png")
    assert r.status_code == 200 and r.headers["content-type"] == "image/png"
    assert r.content[:8] == b"\x89PNG\r\n\x1a\n" and len(r.content) > 5000
    assert client.get(f"/api/jobs/{job['id']}/figure.png").content == r.content  # cached, same bytes


def test_figure_of_a_job_not_shaped_like_one_is_409_saying_why(client):
    job = submit(client, {"scenario": TINY, "vary": {"link_cells": [10, 20]}}).json()
    wait_status(client, job["id"])
    r = client.get(f"/api/jobs/{job['id']}/figure.png")
    assert r.status_code == 409 and "q or slow_fraction" in r.json()["detail"]


def _resolve(schema: dict, node: dict) -> dict:
    """``node`` with its ``$ref`` (and a lone ``anyOf`` [ref, null]) followed."""
    if "anyOf" in node and "$ref" not in node:
        node = next(n for n in node["anyOf"] if n.get("type") != "null")
    while "$ref" in node:
        node = schema["components"]["schemas"][node["$ref"].rsplit("/", 1)[-1]]
    return node


def test_openapi_types_every_scenario_field_of_a_job_with_its_default_and_range(client):
    import dataclasses

    from core.config import CHOICES, LIMITS, Scenario
    from core.controllers import registry

    schema = client.get("/openapi.json").json()
    body = schema["paths"]["/api/jobs"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    props = _resolve(schema, _resolve(schema, body)["properties"]["scenario"])
    assert props.get("additionalProperties") is False
    fields = props["properties"]
    q = fields["q"]
    assert q["type"] == "number" and q["minimum"] == 0 and q["maximum"] == 3600 and q["default"] == 540
    assert "veh/h" in q["description"]
    detection = fields["detection"]
    assert detection["type"] == "string" and detection["enum"] == ["rvd", "vsn"] and detection["default"] == "rvd"
    assert fields["controller"]["enum"] == registry.names()
    assert fields["grid"]["anyOf"][0]["items"] == {"type": "integer", "minimum": 1, "maximum": 64}
    assert fields["duration_s"]["type"] == "integer" and fields["record_decisions"]["type"] == "boolean"
    assert not props.get("required")  # every field may be left out
    from core.readings import FIELD_DEFAULTS

    for f in dataclasses.fields(Scenario):  # every field, with the dataclass default
        default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
        if f.name in FIELD_DEFAULTS:   # a reading the defaults rule decides: null, and the rule said
            assert default is None and fields[f.name].get("default") is None, f.name
            assert "defaults rule" in fields[f.name]["description"], f.name
            continue
        if default is None:   # OpenAPI leaves a null default out (network: the grid of the grid fields)
            assert fields[f.name].get("default") is None and "null" in fields[f.name]["description"], f.name
            continue
        assert fields[f.name]["default"] == (list(default) if isinstance(default, tuple) else default), f.name
    for name, (lo, hi, unit) in LIMITS.items():
        typed = fields[name]["anyOf"][0]["items"] if name == "grid" else fields[name]
        # FastAPI's OpenAPI model writes every bound as a float (the seed's 2**63 - 1 too)
        assert (typed["minimum"], typed["maximum"]) == (float(lo), float(hi)), name
        assert not unit or unit in fields[name]["description"], name
    for name, allowed in CHOICES.items():
        typed = fields[name]["anyOf"][0] if name in FIELD_DEFAULTS else fields[name]   # or null: the rule's value
        assert typed["enum"] == list(allowed), name

    vary = _resolve(schema, _resolve(schema, body)["properties"]["vary"])["properties"]
    assert vary["q"]["type"] == "array" and vary["q"]["minItems"] == 1
    assert vary["q"]["items"] == {"type": "number", "minimum": 0, "maximum": 3600}
    assert vary["detection"]["items"]["enum"] == ["rvd", "vsn"]
    assert "seed" not in vary  # replication r runs seed + r

    # the schema admits every scenario the simulator accepts, normalised or as written
    from app.models import ScenarioIn, VaryIn

    for scenario in (Scenario(), Scenario(grid=(2, 3), q=180, controller="soc2m", detection="vsn",
                                          controller_params={"window": "queue", "t_crit_s": 60})):
        ScenarioIn.model_validate(scenario.to_dict())
    ScenarioIn.model_validate({**TINY, "grid": "2x3", "q": 180})
    VaryIn.model_validate({"q": [180, 540.5], "grid": [[1, 1], "2x2"], "controller": registry.names()})

    live = schema["paths"]["/api/live"]["post"]["requestBody"]["content"]["application/json"]["schema"]
    assert _resolve(schema, _resolve(schema, live)["properties"]["scenario"]) == props


def test_a_job_answers_with_its_normalised_scenario(client):
    from core.config import Scenario

    r = submit(client, {"scenario": {"grid": "1x1", "duration_s": 300, "q": 180}})
    assert r.status_code == 202, r.text
    scenario = r.json()["scenario"]
    assert scenario == Scenario(grid=(1, 1), duration_s=300, q=180).to_dict()
    assert scenario["grid"] == [1, 1] and scenario["q"] == 180.0 and scenario["link_cells"] == 40
    assert client.get(f"/api/jobs/{r.json()['id']}").json()["scenario"] == scenario


def test_a_grid_of_uneven_blocks_is_a_scenario_network_and_a_bad_one_names_its_key(client):
    from core.config import Scenario

    network = {"kind": "grid", "we_links": [10, 25, 8, 30], "ns_links": [12, 20, 6]}
    r = submit(client, {"scenario": {"grid": "2x3", "duration_s": 120, "network": network}})
    assert r.status_code == 202, r.text
    assert r.json()["scenario"]["network"] == network and r.json()["scenario"]["link_cells"] == 30
    assert r.json()["scenario"] == Scenario(grid=(2, 3), duration_s=120, network=network).to_dict()
    bad = submit(client, {"scenario": {"grid": "2x3", "network": {**network, "we_links": [10, 25, 8]}}})
    assert bad.status_code == 422
    (err,) = bad.json()["detail"]
    assert err["loc"][:3] == ["body", "scenario", "network"] and "4 link lengths" in err["msg"], err


def test_every_bad_field_is_reported_at_once_and_nothing_is_stored(client):
    """q = −5 with grid 0x0 and an unknown detection: three entries in one 422, each naming its
    field and limit; a rule between fields (p_fast against v_max) once every field passes."""
    r = submit(client, {"scenario": {"q": -5, "grid": [0, 0], "detection": "radar", "duration_s": 60}})
    assert r.status_code == 422
    detail = r.json()["detail"]
    assert [d["loc"] for d in detail] == [["body", "scenario", "q"], ["body", "scenario", "grid"],
                                          ["body", "scenario", "detection"]]
    assert "between 0 and 3600" in detail[0]["msg"] and "between 1 and 64" in detail[1]["msg"]
    assert "rvd, vsn" in detail[2]["msg"]
    live = client.post("/api/live", json={"scenario": {"q": -5, "grid": [0, 0]}})
    assert live.status_code == 422 and len(live.json()["detail"]) == 2
    cross = submit(client, {"scenario": {"v_max": 1, "p_fast": 0.5, "p_slow": 1.0}})
    assert cross.status_code == 422
    assert [d["loc"] for d in cross.json()["detail"]] == [["body", "scenario", "p_slow"]]
    params = submit(client, {"scenario": {"controller": "soc2m", "controller_params": {"window": "x"}, "q": 9999}})
    assert [d["loc"] for d in params.json()["detail"]] == [["body", "scenario", "controller_params", "window"],
                                                           ["body", "scenario", "q"]]  # in the order sent
    assert client.get("/api/jobs").json()["count"] == 0


def test_the_scenario_schema_carries_the_service_limits(tmp_path):
    settings = make_settings(tmp_path, max_grid=8, max_duration_s=7200, max_runs_per_job=50)
    with TestClient(create_app(settings)) as c:
        assert c.get("/api/scenario").json()["service"] == {"max_grid": 8, "max_duration_s": 7200,
                                                           "max_runs_per_job": 50}
