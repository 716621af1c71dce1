"""What the browser tests do again and again: open the dashboard, fill the builder, start a live
run, wait for simulated time, read where things are on the screen."""

from __future__ import annotations

import time

import httpx

CONTROLLERS = ("fixed", "maxpressure", "sotl", "soc", "soc2", "socm", "soc2m")


def ready(page, server, path="/"):
    page.goto(server.url + path)
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")


def fill(page, **fields):
    """Builder fields by name: text for inputs, an option for selects."""
    for name, value in fields.items():
        sel = f"#f-{name}"
        if page.locator(sel).evaluate("el => el.tagName") == "SELECT":
            page.select_option(sel, str(value))
        else:
            page.fill(sel, str(value))


def small(page, grid="2x2", duration="1200", **more):
    fill(page, grid=grid, link_cells="20", duration_s=duration, **more)


def start(page, frames=3, timeout=30000):
    page.click("#btn-start")
    page.wait_for_function(f"window.socsim.client && window.socsim.client.frames > {frames}", timeout=timeout)


def wait_t(page, t, timeout=30000):
    page.wait_for_function(f"window.socsim.client.last && window.socsim.client.last.t >= {t}", timeout=timeout)


def step_to(page, t, timeout=30000):
    """Pause the running session and step it to simulated second ``t`` exactly (the state
    there is the seeded run's, whatever the wall clock did); waits for that frame."""
    page.evaluate("window.socsim.client.send({cmd: 'pause'})")
    page.wait_for_function("window.socsim.client.last && window.socsim.client.last.paused", timeout=timeout)
    now = page.evaluate("window.socsim.client.last.t")
    assert now <= t, f"the session was already at t = {now} s, past {t} s"
    if now < t:
        page.evaluate(f"window.socsim.client.send({{cmd: 'step', n: {t - now}}})")
    wait_t(page, t, timeout)
    assert page.evaluate("window.socsim.client.last.t") == t


def set_range(page, sel, value):
    page.evaluate("([sel, v]) => { const el = document.querySelector(sel); el.value = v;"
                  " el.dispatchEvent(new Event('input')); el.dispatchEvent(new Event('change')); }", [sel, str(value)])


def rects(page, selector):
    """Bounding rectangles (viewport coordinates) of every element matching ``selector``."""
    return page.evaluate("sel => [...document.querySelectorAll(sel)].map(e => { const r = e.getBoundingClientRect();"
                         " return {left: r.left, top: r.top, right: r.right, bottom: r.bottom, width: r.width,"
                         " height: r.height}; })", selector)


def viewport(page):
    return page.evaluate("[window.innerWidth, window.innerHeight]")


def page_size(page):
    """The document's scrollable size: wider than the viewport means sideways scrolling."""
    return page.evaluate("[document.documentElement.scrollWidth, document.documentElement.scrollHeight]")


def visible_without_scrolling(page, selector):
    """Whether every element of ``selector`` lies entirely in the viewport as the page opens (no scrolling)."""
    w, h = viewport(page)
    out = rects(page, selector)
    assert out, f"nothing matches {selector}"
    return all(r["left"] >= -0.5 and r["top"] >= -0.5 and r["right"] <= w + 0.5 and r["bottom"] <= h + 0.5
               and r["width"] > 0 and r["height"] > 0 for r in out), out


def click_intersection(page, i, view=0):
    x, y = page.evaluate("([i, k]) => { const v = window.socsim.views[k]; const [x, y] = v.hello.int_xy[i];"
                         " const r = v.canvas.getBoundingClientRect(); return [r.left + x * v.px, r.top + y * v.px]; }",
                         [i, view])
    page.mouse.click(x, y)


def server_scenarios(server, session_id, timeout=10.0, until=lambda scs: True):
    deadline = time.monotonic() + timeout
    while True:
        sessions = {s["id"]: s for s in httpx.get(server.url + "/api/live", timeout=5).json()}
        scs = sessions[session_id]["scenarios"]
        if until(scs) or time.monotonic() > deadline:
            return scs
        time.sleep(0.1)
