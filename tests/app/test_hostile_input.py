"""Hostile but legal clients against a live uvicorn server: every row of issue 15's table.

1–3, 8, 9: every refusal is a 4xx (or a WebSocket ``error`` reply / close code) naming the
field, with a short, UTF-8-encodable message; never a 500 or a dropped socket. 4: a huge
body is refused from its headers (401 without the token, 413 over ``SOCSIM_MAX_BODY_BYTES``)
while health stays fast. 5: a WebSocket client that never reads is dropped (4408) with the
server's memory bounded. 6: SIGKILL of the server takes its pool with it. 7: 40 simultaneous
submissions never overfill the queue. Also the live socket's allowed origins. A dead worker,
resume, leases and the cap on event streams are in ``test_hardening.py``."""

from __future__ import annotations

import json
import os
import re
import signal
import time
from concurrent.futures import ThreadPoolExecutor

import httpx
import pytest
from websockets.exceptions import ConnectionClosed
from websockets.sync.client import connect

from tests.app.conftest import alive, children, cmdline, health_s, log_text, pool_workers, rss_mb, wait_job
from tests.app.rawclients import DeafSocket, Upload

BIG = int("1" + "0" * 399)          # an integer of 400 digits
TINY = {"grid": [1, 1], "duration_s": 60}
TOKEN = "s3cret"
AUTH = {"Authorization": f"Bearer {TOKEN}"}
LONG = {"scenario": {"grid": [16, 16], "duration_s": 21600}, "runs": 4}   # ~5 s a run


@pytest.fixture(scope="module")
def server(module_server):
    return module_server(SOCSIM_MAX_LIVE_SESSIONS=8, SOCSIM_WORKERS=1, SOCSIM_LIVE_ORIGINS="http://good.example")


@pytest.fixture(scope="module")
def token_server(module_server):
    return module_server(SOCSIM_API_TOKEN=TOKEN, SOCSIM_WORKERS=1)


def post(server, path, raw: str, headers=None):
    return httpx.post(server.url + path, content=raw.encode("utf-8"), timeout=30,
                      headers={"Content-Type": "application/json", **(headers or {})})


def assert_safe(r, code, loc_prefix=None, words=()):
    """A 4xx in FastAPI's shape: strict UTF-8, short, naming the field; no long echo."""
    assert r.status_code == code, r.text[:500]
    text = r.content.decode("utf-8")     # strict: a lone surrogate would fail here
    assert len(r.content) < 2500, len(r.content)
    assert not re.search(r"(.)\1{80}", text), "a long run of the input is echoed"
    detail = json.loads(text)["detail"]
    if loc_prefix is not None:
        assert any(d["loc"][:len(loc_prefix)] == loc_prefix for d in detail), detail
    for word in words:
        assert any(word in d["msg"] for d in detail), (word, detail)
    return detail


def jobs_count(server):
    return httpx.get(server.url + "/api/jobs", timeout=10).json()["count"]


def new_session(server, headers=None, **body):
    r = httpx.post(server.url + "/api/live", json={"scenario": {"grid": [1, 1], "duration_s": 3600}, "speed": 5,
                                                   **body}, headers=headers, timeout=30)
    assert r.status_code == 201, r.text
    return r.json()["id"]


def ws_url(server, sid, query=""):
    return server.url.replace("http://", "ws://") + f"/api/live/{sid}{query}"


def reply(ws, kinds=("error", "ack", "history")):
    """The next message that is not a frame (or hello)."""
    for _ in range(500):
        msg = json.loads(ws.recv(timeout=10))
        if msg["type"] in kinds:
            return msg
    raise AssertionError("no reply")


# -- row 1: integers of 400 digits in every numeric field ------------------------------------
NUMERIC = [
    ({"scenario": {**TINY, "q": BIG}}, 422, ["body", "scenario", "q"], "between 0 and 3600"),
    ({"scenario": {**TINY, "duration_s": BIG}}, 422, ["body", "scenario", "duration_s"], "between 1 and"),
    ({"scenario": {**TINY, "seed": BIG}}, 422, ["body", "scenario", "seed"], "between 0 and"),
    ({"scenario": {**TINY, "link_cells": BIG}}, 422, ["body", "scenario", "link_cells"], "between 3 and 1000"),
    ({"scenario": {**TINY, "controller_params": {"cycle_s": BIG}}}, 422,
     ["body", "scenario", "controller_params", "cycle_s"], "between"),
    ({"scenario": {**TINY, "controller": "soc2m", "controller_params": {"t_crit_s": -BIG}}}, 422,
     ["body", "scenario", "controller_params", "t_crit_s"], "between"),
    ({"scenario": TINY, "vary": {"q": [180, BIG]}}, 422, ["body", "vary", "q"], "between 0 and 3600"),
    ({"scenario": TINY, "vary": {"link_cells": [BIG]}}, 422, ["body", "vary", "link_cells"], "between"),
    ({"scenario": TINY, "runs": BIG}, 413, ["body", "runs"], "SOCSIM_MAX_RUNS_PER_JOB"),
]


@pytest.mark.parametrize("body, code, loc, words", NUMERIC, ids=[".".join(map(str, n[2][1:])) for n in NUMERIC])
def test_integers_of_400_digits_are_refused_naming_the_field(server, body, code, loc, words):
    before = jobs_count(server)
    detail = assert_safe(post(server, "/api/jobs", json.dumps(body)), code, loc, [words])
    assert any("400 digits" in d["msg"] or "401 digits" in d["msg"] for d in detail), detail
    assert jobs_count(server) == before


def test_a_live_speed_of_400_digits_is_refused(server):
    body = json.dumps({"scenario": TINY, "speed": BIG})
    assert_safe(post(server, "/api/live", body), 422, ["body", "speed"], ["speed: must be a number above 0"])


def test_websocket_speed_and_set_of_400_digits_get_error_replies(server):
    sid = new_session(server)
    with connect(ws_url(server, sid)) as ws:
        for cmd, loc, word in (({"cmd": "speed", "value": BIG}, ["speed"], "speed: must be a number"),
                               ({"cmd": "set", "q": BIG}, ["q"], "q: must be between 0 and 3600"),
                               ({"cmd": "set", "controller": "fixed", "controller_params": {"cycle_s": BIG}},
                                ["controller_params", "cycle_s"], "between"),
                               ({"cmd": "step", "n": BIG}, ["n"], "n: must be an integer between 1 and 3600"),
                               ({"cmd": "history", "intersection": BIG}, ["intersection"], "intersection")):
            ws.send(json.dumps(cmd))
            msg = reply(ws)
            assert msg["type"] == "error" and msg["loc"] == loc and word in msg["msg"], msg
            assert len(msg["msg"]) < 300, msg
        ws.send(json.dumps({"cmd": "speed", "value": 20}))
        assert reply(ws)["type"] == "ack"     # the socket is still there


# -- row 2: grids as text, ASCII digits only -------------------------------------------------
GRIDS = ["²x²", "٤x٤", "1" * 5000 + "x1", "4x" + "9" * 4400, "４x４"]


@pytest.mark.parametrize("grid", GRIDS, ids=["superscript", "arabic-indic", "5000 digits", "4400 digits",
                                             "fullwidth"])
def test_a_grid_is_ascii_digits_within_the_limit(server, grid):
    before = jobs_count(server)
    msg = "must look like ROWSxCOLS in ASCII digits"
    assert_safe(post(server, "/api/jobs", json.dumps({"scenario": {**TINY, "grid": grid}})), 422,
                ["body", "scenario", "grid"], [msg])
    assert_safe(post(server, "/api/jobs", json.dumps({"scenario": TINY, "vary": {"grid": ["1x1", grid]}})), 422,
                ["body", "vary", "grid"], [msg])
    assert_safe(post(server, "/api/live", json.dumps({"scenario": {**TINY, "grid": grid}})), 422,
                ["body", "scenario", "grid"], [msg])
    assert jobs_count(server) == before
    ok = post(server, "/api/jobs", json.dumps({"scenario": {**TINY, "grid": " 1 x 1 "}}))
    assert ok.status_code == 202 and ok.json()["scenario"]["grid"] == [1, 1]


# -- row 3: lone surrogates in field names (valid JSON) at any level --------------------------
SURROGATE = [
    (r'{"\ud800": 1}', "/api/jobs", ["body"]),
    (r'{"scenario": {"\ud800": 1}}', "/api/jobs", ["body", "scenario"]),
    (r'{"scenario": {"grid": [1, 1]}, "vary": {"\ud800": [1]}}', "/api/jobs", ["body", "vary"]),
    (r'{"scenario": {"controller_params": {"\udfff": 1}}}', "/api/jobs", ["body", "scenario", "controller_params"]),
    (r'{"scenario": {"controller": "\ud800"}}', "/api/jobs", ["body", "scenario", "controller"]),
    (r'{"scenario": {"grid": "\ud800x1"}}', "/api/jobs", ["body", "scenario", "grid"]),
    (r'{"scenario": {"\ud800": 1}}', "/api/live", ["body", "scenario"]),
    (r'{"scenario": {"grid": [1, 1]}, "compare": {"\ud800": 1}}', "/api/live", ["body", "compare"]),
    (r'{"scenario": {"grid": [1, 1]}, "speed": "\ud800"}', "/api/live", ["body", "speed"]),
]


@pytest.mark.parametrize("raw, path, loc", SURROGATE, ids=[f"{p} {'.'.join(loc[1:]) or 'top'}"
                                                           for _, p, loc in SURROGATE])
def test_a_lone_surrogate_anywhere_gets_a_422_that_encodes(server, raw, path, loc):
    before = jobs_count(server)
    assert_safe(post(server, path, raw), 422, loc)
    assert jobs_count(server) == before


@pytest.mark.slow
def test_a_50_mb_value_is_never_echoed(module_server):
    big = module_server(SOCSIM_MAX_BODY_BYTES=64 * 2**20, SOCSIM_WORKERS=1)
    for body in ({"scenario": {"controller": "a" * 50_000_000}}, {"scenario": {"a" * 50_000_000: 1}},
                 {"scenario": {"grid": [1, 1], "q": "x" * 50_000_000}}):
        detail = assert_safe(post(big, "/api/jobs", json.dumps(body)), 422, ["body", "scenario"])
        assert any("characters)" in d["msg"] or "characters)" in str(d["loc"]) for d in detail), detail


# -- row 4: the body size and the token, before the body is read ----------------------------
def test_a_55_mb_body_is_refused_before_it_is_read_and_health_stays_fast(live_server):
    server = live_server(SOCSIM_API_TOKEN=TOKEN, SOCSIM_WORKERS=1)
    rss = rss_mb(server.proc.pid)
    cases = [(None, False, 401), (None, True, 401), (TOKEN, False, 413), (TOKEN, True, 413)]
    for token, chunked, code in cases:
        upload = Upload(server.port, 55_000_000, token=token, chunked=chunked)
        upload.start()
        slowest = max(health_s(server.url) for _ in range(10))
        upload.join(30)
        assert upload.status == code, (token, chunked, upload.response[:200])
        assert upload.seconds < 5 and upload.sent < 20 * 2**20, (upload.seconds, upload.sent)
        assert slowest < 1.0, slowest
        body = upload.response.split(b"\r\n\r\n", 1)[1]
        if code == 413:
            assert b"SOCSIM_MAX_BODY_BYTES" in body
    assert rss_mb(server.proc.pid) - rss < 60, "the bodies were not held in memory"
    big = httpx.post(server.url + "/api/jobs", headers=AUTH, timeout=30,
                     json={"scenario": {"controller": "x" * 50_000_000}})
    assert big.status_code == 413 and len(big.content) < 1000
    assert big.json()["detail"][0]["loc"] == ["body"] and "max_body_bytes = 262144" in big.json()["detail"][0]["msg"]


# -- row 5: a WebSocket client that never reads: bounded memory, dropped with 4408 ----------
@pytest.mark.slow
def test_a_websocket_client_that_never_reads_is_dropped_with_4408_and_memory_stays_bounded(live_server):
    server = live_server(SOCSIM_WORKERS=1)
    sid = httpx.post(server.url + "/api/live", timeout=30, json={
        "scenario": {"grid": [4, 4], "duration_s": 21600, "controller": "soc2m"}, "speed": "max"}).json()["id"]
    deaf = DeafSocket(server.port, f"/api/live/{sid}")
    time.sleep(2.0)       # > 600 decisions per intersection: every history reply is full
    rss = rss_mb(server.proc.pid)
    command = json.dumps({"cmd": "history", "intersection": 0, "limit": 600})
    peak = rss
    for _ in range(60):
        for _ in range(32):
            deaf.send(command)
        time.sleep(0.1)
        peak = max(peak, rss_mb(server.proc.pid))
    print(f"server memory {rss:.0f} MB, peak {peak:.0f} MB")
    assert peak - rss < 100, f"server memory grew {peak - rss:.0f} MB"
    assert health_s(server.url) < 1.0
    code, _ = deaf.read_until_close()
    deaf.close()
    assert code == 4408
    assert "a client is dropped: the client does not read" in log_text(server)
    assert all(s["clients"] == 0 for s in httpx.get(server.url + "/api/live", timeout=10).json())


# -- row 6: SIGKILL of the server mid-job: its pool dies with it ---------------------------
@pytest.mark.slow
def test_after_sigkill_of_the_server_no_process_of_its_pool_lives_10_s_on(live_server):
    server = live_server(SOCSIM_WORKERS=2, SOCSIM_MAX_DURATION_S=21600)
    job = httpx.post(server.url + "/api/jobs", json=LONG, timeout=30).json()["id"]
    wait_job(server.url, job, lambda j: j["status"] == "running")
    deadline = time.monotonic() + 60
    while len(pool_workers(server.proc.pid)) < 2:
        assert time.monotonic() < deadline, "the pool did not start"
        time.sleep(0.1)
    time.sleep(1.0)                                   # the workers are mid-run
    family = children(server.proc.pid)
    assert any("resource_tracker" in cmdline(p) for p in family), [cmdline(p) for p in family]
    os.kill(server.proc.pid, signal.SIGKILL)          # the server only, not its process group
    server.proc.wait(10)
    deadline = time.monotonic() + 10
    while [p for p in family if alive(p)]:
        assert time.monotonic() < deadline, [(p, cmdline(p)) for p in family if alive(p)]
        time.sleep(0.1)



# -- row 7: the queue's limit taken atomically ----------------------------------------------
def test_40_simultaneous_submissions_fill_a_queue_of_5_exactly(live_server):
    server = live_server(SOCSIM_MAX_QUEUED_JOBS=5, SOCSIM_MAX_CONCURRENT_JOBS=1, SOCSIM_WORKERS=1,
                         SOCSIM_MAX_DURATION_S=21600)
    first = httpx.post(server.url + "/api/jobs", json=LONG, timeout=30).json()["id"]
    wait_job(server.url, first, lambda j: j["status"] == "running")   # it holds the one place to run

    def submit(_):
        return httpx.post(server.url + "/api/jobs", json={"scenario": {"grid": [1, 1], "duration_s": 60}},
                          timeout=60).status_code

    with ThreadPoolExecutor(40) as pool:
        codes = list(pool.map(submit, range(40)))
    assert sorted(codes) == [202] * 5 + [429] * 35, codes
    assert httpx.get(server.url + "/api/jobs", params={"status": "queued"}, timeout=10).json()["count"] == 5
    for job in httpx.get(server.url + "/api/jobs", timeout=10).json()["data"]:
        httpx.delete(f"{server.url}/api/jobs/{job['id']}", timeout=10)

# -- row 8: WebSocket message parsing ---------------------------------------------------------
def test_websocket_binary_deep_and_odd_messages_get_error_replies(server):
    sid = new_session(server)
    with connect(ws_url(server, sid), max_size=None) as ws:
        for message, word in ((b"\x00\x01binary", "not binary"),
                              ("[" * 20_000 + "]" * 20_000, "nested too deeply"),
                              ("[" * 100_000 + "]" * 100_000, "at most 65536 characters"),
                              ('{"cmd": {"a": ' * 2_000 + "1" + "}" * 4_000, "nested too deeply"),
                              ("{not json", "must be a JSON object"),
                              (json.dumps([1, 2]), "a command is an object"),
                              ('{"cmd": "\\ud800"}', "unknown command"),
                              ('{"cmd": "set", "\\udfff": 1}', "cannot be changed"),
                              (json.dumps({"cmd": "x" * 60_000}), "unknown command")):
            ws.send(message)
            msg = reply(ws)
            assert msg["type"] == "error" and msg["loc"][0] in ("cmd", "\\udfff") and word in msg["msg"], msg
            json.dumps(msg, ensure_ascii=False).encode("utf-8")   # strictly encodable
            assert len(msg["msg"]) < 300
        ws.send(json.dumps({"cmd": "pause"}))
        assert reply(ws)["type"] == "ack"     # the socket is still there


def test_a_lone_surrogate_or_binary_auth_closes_with_4401(token_server):
    headers = {"Authorization": f"Bearer {TOKEN}"}
    sid = new_session(token_server, headers=headers)
    for first in ('{"cmd": "auth", "token": "\\ud800"}', b"\x00binary", "[" * 20_000 + "]" * 20_000,
                  '{"cmd": "auth", "token": ' + "[" * 5000 + "]" * 5000 + "}"):
        with connect(ws_url(token_server, sid)) as ws:
            ws.send(first)
            with pytest.raises(ConnectionClosed) as closed:
                ws.recv(timeout=10)
            assert closed.value.rcvd.code == 4401, first[:40]
    for query in ("?token=%ED%A0%80", "?token=" + "%FF" * 10):
        with connect(ws_url(token_server, sid, query)) as ws:
            with pytest.raises(ConnectionClosed) as closed:
                ws.recv(timeout=10)
            assert closed.value.rcvd.code == 4401
    with connect(ws_url(token_server, sid)) as ws:
        ws.send(json.dumps({"cmd": "auth", "token": TOKEN}))
        assert json.loads(ws.recv(timeout=10))["type"] == "hello"


# -- row 9: an unknown session closes with 4404 after the handshake --------------------------
@pytest.mark.parametrize("sid", ["nosuch", "x" * 300, "%ED%A0%80", "a%20b"])
def test_an_unknown_session_closes_with_4404(server, sid):
    with connect(ws_url(server, sid)) as ws:
        with pytest.raises(ConnectionClosed) as closed:
            ws.recv(timeout=10)
    assert closed.value.rcvd.code == 4404


# -- the live socket's allowed origins --------------------------------------------------------
def test_the_live_socket_honours_the_allowed_origins(server, module_server):
    sid = new_session(server)
    for origin, code in (("http://evil.example", 4403), ("http://127.0.0.1:1", 4403), ("null", 4403),
                         ("http://good.example", None), (server.url, None)):
        with connect(ws_url(server, sid), origin=origin) as ws:
            if code is None:
                assert json.loads(ws.recv(timeout=10))["type"] == "hello", origin
            else:
                with pytest.raises(ConnectionClosed) as closed:
                    ws.recv(timeout=10)
                assert closed.value.rcvd.code == code, origin
    with connect(ws_url(server, sid)) as ws:   # no Origin: not a browser
        assert json.loads(ws.recv(timeout=10))["type"] == "hello"
    anyone = module_server(SOCSIM_LIVE_ORIGINS="*", SOCSIM_WORKERS=1)
    sid = new_session(anyone)
    with connect(ws_url(anyone, sid), origin="http://evil.example") as ws:
        assert json.loads(ws.recv(timeout=10))["type"] == "hello"


@pytest.fixture(autouse=True)
def no_tracebacks(module_server):
    """After every test: no server of this module logged a traceback or answered a 500."""
    yield
    for s in module_server.servers:
        s.log.flush()
        text = open(s.log.name, errors="replace").read()
        assert "Traceback" not in text and '" 500' not in text, text[-3000:]
