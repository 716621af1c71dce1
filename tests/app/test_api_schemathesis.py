"""schemathesis against the app's own OpenAPI schema: generated requests, valid and not, to
every operation; no response is a 5xx, and every response matches what the schema says."""

from __future__ import annotations

import atexit
import shutil
import tempfile
from pathlib import Path

import pytest
import schemathesis
from fastapi.testclient import TestClient
from hypothesis import HealthCheck, settings
from schemathesis.checks import not_a_server_error
from schemathesis.specs.openapi.checks import (content_type_conformance, response_schema_conformance,
                                               status_code_conformance)

from app.main import create_app
from tests.app.conftest import make_settings, serial_executor

_tmp = Path(tempfile.mkdtemp(prefix="socsim-schemathesis-"))
atexit.register(shutil.rmtree, _tmp, True)
# tiny limits: most generated scenarios are refused (422) and the few accepted ones run in ms
APP = create_app(make_settings(_tmp, max_grid=2, max_duration_s=120, max_runs_per_job=4, max_queued_jobs=1000),
                 make_executor=serial_executor)


@pytest.fixture(scope="module", autouse=True)
def running_app():
    with TestClient(APP) as client:  # runs the lifespan: migrations, job manager
        client.post("/api/jobs", json={"scenario": {"grid": [1, 1], "duration_s": 60}, "runs": 2})
        yield


schema = schemathesis.openapi.from_asgi("/openapi.json", APP)


@schema.parametrize()
@settings(max_examples=25, deadline=None, suppress_health_check=list(HealthCheck))
def test_no_operation_answers_5xx_or_off_schema(case):
    case.call_and_validate(checks=[not_a_server_error, status_code_conformance, content_type_conformance,
                                   response_schema_conformance])
