"""Browser tests: Debian's Chromium driven by Playwright (never ``playwright install``),
against a real uvicorn server on a free port. Every test runs at 1400 × 900 unless it is
parametrised with ``size`` (``"1400x900"``, ``"390x844"``); a JavaScript error on the page
fails it (``page.expected_errors`` lists the substrings a test provokes on purpose).
Screenshots go to tests/artifacts/, named after the test (and its size)."""

from __future__ import annotations

import re
import shutil
from pathlib import Path

import pytest

from tests.app.conftest import LiveServer, free_port  # noqa: F401  (the server fixture's helpers)

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"
SIZES = {"1400x900": (1400, 900), "390x844": (390, 844)}


def pytest_collection_modifyitems(config, items):
    if not Path(CHROMIUM).exists() and shutil.which("chromium") is None:
        skip = pytest.mark.skip(reason=f"Chromium not installed at {CHROMIUM} (apt-get install -y chromium; "
                                       ".ci/run installs it)")
        for item in items:
            if "tests/browser" in str(item.fspath):
                item.add_marker(skip)


@pytest.fixture(scope="module")
def browser():
    from playwright.sync_api import sync_playwright

    with sync_playwright() as p:
        b = p.chromium.launch(executable_path=CHROMIUM, args=ARGS, headless=True)
        yield b
        b.close()


@pytest.fixture(scope="module")
def server(tmp_path_factory):
    tmp = tmp_path_factory.mktemp("browser")
    viser_port = free_port()
    srv = LiveServer(tmp, SOCSIM_VISER_PORT=viser_port, SOCSIM_WORKERS=1, SOCSIM_MAX_LIVE_SESSIONS=4,
                     SOCSIM_LIVE_IDLE_S=1, SOCSIM_MAX_GRID=8).start()
    srv.viser_url = f"http://127.0.0.1:{viser_port}"
    yield srv
    srv.stop()


def open_page(browser, size="1400x900"):
    width, height = SIZES[size]
    context = browser.new_context(viewport={"width": width, "height": height})
    pg = context.new_page()
    pg.console_errors = []
    pg.expected_errors = []
    pg.on("console", lambda msg: pg.console_errors.append(msg.text) if msg.type == "error" else None)
    pg.on("pageerror", lambda err: pg.console_errors.append(f"pageerror: {err}"))
    return context, pg


def unexpected_errors(pg) -> list:
    return [e for e in pg.console_errors if not any(s in e for s in pg.expected_errors)]


@pytest.fixture
def page(browser, request):
    size = getattr(request.node, "callspec", None) and request.node.callspec.params.get("size") or "1400x900"
    context, pg = open_page(browser, size)
    yield pg
    ARTIFACTS.mkdir(exist_ok=True)
    name = re.sub(r"[^\w.]+", "-", request.node.name).strip("-")
    try:
        pg.screenshot(path=str(ARTIFACTS / f"{name}.png"), full_page=True)
    except Exception:
        pass
    errors = unexpected_errors(pg)
    context.close()
    assert errors == [], f"JavaScript errors on the page: {errors}"
