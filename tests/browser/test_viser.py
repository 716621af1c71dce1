"""The viser view in a real browser (issue 14, item 8): the scene is there at once, every
visitor's camera frames the whole grid from above at a readable angle, the legend says what the
bars show on which scale, its defaults are the dashboard's, and with SOCSIM_API_TOKEN set a
visitor without the token can neither start nor steer a session."""

from __future__ import annotations

import io
import math
import time
from pathlib import Path

import httpx
import numpy as np
import pytest

from tests.browser.conftest import ARTIFACTS


def _colours(png: bytes) -> int:
    from PIL import Image

    img = Image.open(io.BytesIO(png)).convert("RGB").resize((300, 200))
    return len(set(img.tobytes()[k:k + 3] for k in range(0, 300 * 200 * 3, 3)))


def _wait(pred, timeout=30.0, step=0.1):
    deadline = time.monotonic() + timeout
    while not pred():
        if time.monotonic() > deadline:
            return False
        time.sleep(step)
    return True


@pytest.mark.slow
def test_viser_page_connects_and_renders_a_scene(page, browser, server):
    page.goto(server.viser_url)
    page.locator("canvas").first.wait_for(timeout=30000)
    time.sleep(3.0)   # the static scene is built before anyone connects: it is there at once
    colours = _colours(page.screenshot(path=str(ARTIFACTS / "viser-at-once.png")))
    assert colours > 30, f"the viser page looks blank 3 s after it opened ({colours} colours)"
    session = None

    def started():
        nonlocal session
        session = next((s for s in httpx.get(server.url + "/api/live", timeout=5).json()
                        if s["t"] > 20 and s["clients"] >= 1), None)
        return session is not None
    assert _wait(started, step=0.3), "the viser view did not start a live session"
    # the dashboard's default live scenario (static/live-defaults.json)
    sc = session["scenarios"][0]
    assert (sc["controller"], sc["detection"], sc["q"], sc["grid"]) == ("soc2m", "rvd", 300.0, [4, 4]), sc
    assert "Legend" in page.locator("body").inner_text() and "veh·s" in page.locator("body").inner_text()
    # a second visitor joins the same session
    context = browser.new_context(viewport={"width": 1400, "height": 900})
    second = context.new_page()
    try:
        second.goto(server.viser_url)
        second.locator("canvas").first.wait_for(timeout=30000)
        time.sleep(2.0)
        for name, pg in (("viser", page), ("viser-second", second)):
            colours = _colours(pg.screenshot(path=str(ARTIFACTS / f"{name}.png")))
            assert colours > 50, f"{name}: the viser page looks blank ({colours} colours)"
        assert len(httpx.get(server.url + "/api/live", timeout=5).json()) == 1, "both visitors share one session"
    finally:
        context.close()


def test_the_viser_defaults_are_the_dashboards():
    """One default live scenario (static/live-defaults.json); the view's copy for an install without static/ agrees."""
    import json

    from app.live.viser_scene import FALLBACK, LIVE_DEFAULTS, default_scenario
    from tests.app.conftest import make_settings

    assert json.loads(LIVE_DEFAULTS.read_text())["scenario"] == FALLBACK
    sc = default_scenario(make_settings(Path("."), max_grid=16, max_duration_s=21600))
    assert (sc.grid, sc.q, sc.controller, sc.detection) == ((4, 4), 300.0, "soc2m", "rvd")


def _view(tmp_path, **settings):
    from app.live import LiveManager
    from app.live.viser_view import ViserView
    from tests.app.conftest import free_port, make_settings

    s = make_settings(tmp_path, viser_port=free_port(), viser_host="127.0.0.1", max_duration_s=3600, **settings)
    live = LiveManager(max_sessions=2, idle_s=1.0, connect_grace_s=60.0)
    return s, live, ViserView(s, live)


def _visit(browser, settings, contexts, n_clients, view):
    ctx = browser.new_context(viewport={"width": 1400, "height": 900})
    contexts.append(ctx)
    pg = ctx.new_page()
    pg.goto(f"http://127.0.0.1:{settings.viser_port}")
    assert _wait(lambda: len(view.server.get_clients()) >= n_clients)
    pg.locator("canvas").first.wait_for(timeout=30000)
    return pg


@pytest.mark.slow
def test_every_viser_visitor_sees_the_whole_grid_from_above(browser, tmp_path):
    from app.live.viser_scene import project
    from core.config import Scenario

    settings, live, view = _view(tmp_path)
    # the service is at its session limit: the visitors get no session (the GUI says why) but a framed camera
    busy = [live.create([Scenario(grid=(1, 1), duration_s=600)], paused=True) for _ in range(2)]
    contexts = []
    try:
        pages = [_visit(browser, settings, contexts, k + 1, view) for k in range(2)]
        time.sleep(1.5)   # the clients report their cameras back after applying the server's pose
        box = pages[0].locator("canvas").first.bounding_box()
        aspect = box["width"] / box["height"]          # the scene's part of the screen, beside the docked panel
        assert box["width"] < 1300, "the control panel is docked beside the scene, not over it"
        w, h = view._extent
        corners = np.array([[0, 0, 0], [w, 0, 0], [0, -h, 0], [w, -h, 0]], float)
        for client in view.server.get_clients().values():
            cam = client.camera
            np.testing.assert_allclose(cam.look_at, view.camera_look_at, atol=1e-3)
            x, y = project(corners, cam.position, cam.look_at, cam.fov, aspect)
            assert x.min() >= -1 and x.max() <= 1 and y.min() >= -1 and y.max() <= 1, "the whole grid is in view"
            assert y.max() - y.min() > 1.2, "the grid fills most of the view's height"
            d = np.asarray(cam.position) - np.asarray(cam.look_at)
            elevation = math.degrees(math.atan2(d[2], math.hypot(d[0], d[1])))
            assert 50 <= elevation <= 75, f"a readable angle from above, not {elevation:.0f}°"
        assert "max_live_sessions" in view.gui_error.value
        # once a session can start, the next visitor starts it and is framed like the others
        for b in busy:
            b.stop()
            b.ended.wait(5)
        _visit(browser, settings, contexts, 3, view)
        assert _wait(lambda: view.session is not None and view.session.n_clients == 1)
        for client in view.server.get_clients().values():
            np.testing.assert_allclose(client.camera.look_at, view.camera_look_at, atol=1e-3)
    finally:
        for ctx in contexts:
            ctx.close()
        view.stop()
        live.stop()


@pytest.mark.slow
def test_with_a_token_a_viser_visitor_without_it_cannot_start_or_steer(browser, tmp_path):
    settings, live, view = _view(tmp_path, api_token="s3cret")
    contexts = []
    try:
        stranger = _visit(browser, settings, contexts, 1, view)
        stranger_id = next(iter(view.server.get_clients()))
        time.sleep(2.0)
        assert len(live) == 0 and view.session is None, "a visitor without the token started a session"
        assert stranger.get_by_text("API token", exact=False).first.is_visible()
        stranger.get_by_role("button", name="Step 1 s").click()
        time.sleep(0.5)
        assert len(live) == 0, "a locked visitor's button started a session"
        # a wrong token unlocks nothing
        assert view.unlock(view.server.get_clients()[stranger_id], "nope") is False
        assert len(live) == 0 and stranger_id not in view.authorized
        # the owner enters the token in their own Access folder: the session starts
        owner = _visit(browser, settings, contexts, 2, view)
        owner_id = next(i for i in view.server.get_clients() if i != stranger_id)
        field = owner.locator("div.mantine-Flex-root", has=owner.locator("label", has_text="API token")).locator("input")
        field.fill("s3cret")
        field.press("Tab")
        assert _wait(lambda: view._access[owner_id][1].value == "s3cret", timeout=10), "the token did not reach the server"
        owner.get_by_role("button", name="Unlock").click()
        assert _wait(lambda: view.session is not None and view.session.t > 5), "the owner could not start a session"
        assert owner_id in view.authorized and stranger_id not in view.authorized
        session = view.session
        # the stranger steers nothing: pause, step and a controller change are refused and undone
        stranger.get_by_role("button", name="Pause / resume").click()
        stranger.get_by_role("button", name="Step 1 s").click()
        view._gui(type("Event", (), {"client": view.server.get_clients()[stranger_id]})(),
                  {"cmd": "set", "controller": "fixed"})
        time.sleep(1.0)
        assert not session.paused, "a visitor without the token paused the session"
        assert session.runs[0].sim.scenario.controller == "soc2m"
        # the owner can
        owner.get_by_role("button", name="Pause / resume").click()
        assert _wait(lambda: session.paused, timeout=10), "the owner's pause did not arrive"
        for name, pg in (("viser-locked", stranger), ("viser-unlocked", owner)):
            pg.screenshot(path=str(ARTIFACTS / f"{name}.png"))
    finally:
        for ctx in contexts:
            ctx.close()
        view.stop()
        live.stop()
