"""Browser tests: Debian's Chromium driven by Playwright (never ``playwright install``),
against a real uvicorn server on a free port. Screenshots go to tests/artifacts/."""

from __future__ import annotations

import shutil
from pathlib import Path

import pytest

from tests.app.conftest import LiveServer, free_port  # noqa: F401  (the server fixture's helpers)

CHROMIUM = "/usr/bin/chromium"
ARGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
        "--disable-background-networking", "--disable-component-update", "--disable-sync"]
ARTIFACTS = Path(__file__).resolve().parents[1] / "artifacts"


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


@pytest.fixture
def page(browser, request):
    context = browser.new_context(viewport={"width": 1500, "height": 1000})
    pg = context.new_page()
    pg.console_errors = []
    pg.on("console", lambda msg: pg.console_errors.append(msg.text) if msg.type == "error" else None)
    pg.on("pageerror", lambda err: pg.console_errors.append(str(err)))
    yield pg
    ARTIFACTS.mkdir(exist_ok=True)
    try:
        pg.screenshot(path=str(ARTIFACTS / f"{request.node.name}.png"), full_page=True)
    except Exception:
        pass
    context.close()
