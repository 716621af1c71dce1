"""Nobody waits unseen (issue 27): a live run started while the kernels compile shows "Preparing
the simulator for first use" with a progress bar fed from /api/health instead of an empty
canvas, and its frames start once the kernels are ready. The server's warm-up is a fake
(tests.app.fake_warmup.gated: it reports soc2m compiling until the test opens its gate); the
kernels themselves are the test session's, already compiled."""

from __future__ import annotations

import pytest

from tests.app.conftest import LiveServer
from tests.app.fake_warmup import GATE_ENV
from tests.browser.helpers import ready, small


@pytest.fixture
def warming(tmp_path):
    gate = tmp_path / "gate"
    srv = LiveServer(tmp_path, SOCSIM_WARMUP="all", SOCSIM_WARMUP_FUNCTION="tests.app.fake_warmup:gated",
                     SOCSIM_WORKERS=1, SOCSIM_MAX_GRID=8, **{GATE_ENV: gate}).start()
    srv.gate = gate
    yield srv
    gate.touch()
    srv.stop()


@pytest.mark.parametrize("size", ["1400x900", "390x844"])
def test_a_run_started_while_the_kernels_compile_shows_the_preparation_then_its_frames(page, warming, tmp_path,
                                                                                      size):
    ready(page, warming)
    small(page)
    polls = []
    page.on("request", lambda r: polls.append(r.url) if r.url.endswith("/api/health") else None)
    page.click("#btn-start")
    prepare = page.locator("#prepare")
    prepare.wait_for(state="visible", timeout=15000)
    page.wait_for_function("document.getElementById('prepare-text').textContent.includes('s left')", timeout=15000)
    text = page.locator("#prepare-text").text_content()
    assert text.startswith("Preparing the simulator for first use: compiling soc2m (about "), text
    bar = page.locator("#prepare-bar")
    assert bar.is_visible()
    page.wait_for_function("window.socsim.prepare.polls >= 2", timeout=10000)   # polled about once a second
    value = bar.evaluate("b => b.position")
    assert 0 <= value < 1, value
    box, views = prepare.bounding_box(), page.locator("#views").bounding_box()
    assert box["width"] > 200 and box["height"] > 150 and abs(box["x"] - views["x"]) < 1, (box, views)
    assert page.evaluate("window.socsim.client.frames") == 0, "no frame while the kernels compile"
    page.screenshot(path=str(tmp_path / f"preparing-{size}.png"), full_page=True)
    assert (tmp_path / f"preparing-{size}.png").stat().st_size > 5000
    assert len(polls) >= 2

    warming.gate.touch()   # the warm-up is done: the session starts, the frames come
    page.wait_for_function("window.socsim.client.frames > 3", timeout=30000)
    prepare.wait_for(state="hidden", timeout=5000)
    n = len(polls)
    page.wait_for_timeout(2500)
    assert len(polls) <= n + 1, "the polling stops once the kernels are ready"
    assert page.evaluate("window.socsim.client.last.t") > 0
    page.screenshot(path=str(tmp_path / f"running-{size}.png"), full_page=True)
