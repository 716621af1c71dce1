"""Fixtures of the live-session tests: a service with room for two sessions, and a reader of
WebSocket messages by type."""

from __future__ import annotations

import json

import pytest
from fastapi.testclient import TestClient

from app.main import create_app
from tests.app.conftest import make_settings, serial_executor


@pytest.fixture
def app_client(tmp_path):
    settings = make_settings(tmp_path, max_live_sessions=2, live_idle_s=0.2, live_connect_grace_s=5.0)
    with TestClient(create_app(settings, make_executor=serial_executor)) as c:
        yield c


def receive(ws, kind, pred=lambda m: True, limit=500):
    """The next message of type ``kind`` (satisfying ``pred``) within ``limit`` messages."""
    for _ in range(limit):
        msg = json.loads(ws.receive_text())
        if msg["type"] == kind and pred(msg):
            return msg
    raise AssertionError(f"no {kind} message")
