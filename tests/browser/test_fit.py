"""Live and Compare fit one 1400 × 900 screen while running (canvas, both charts, the measures
and the clicked intersection's live table, no scrolling), and every page fits a 390 × 844 phone
without sideways scrolling (issue 14, items 1 and 7)."""

from __future__ import annotations

import re

import pytest

from tests.browser.helpers import (click_intersection, page_size, ready, rects, start, visible_without_scrolling,
                                   viewport, wait_t)

RUNNING_PARTS = ["#views canvas", "#chart-delay .uplot", "#chart-queue .uplot", "#measures table", "#legends"]


def start_default(page, server, path="/"):
    """The dashboard's own default scenario (4 × 4), fast."""
    ready(page, server, path)
    page.select_option("#speed", "100")
    start(page)
    wait_t(page, 120)


@pytest.mark.parametrize("path", ["/#live", "/#compare"])
def test_running_view_fits_one_1400_by_900_screen(page, server, path):
    start_default(page, server, path)
    n = 2 if "compare" in path else 1
    assert page.locator("#views canvas").count() == n
    w, h = page_size(page)
    assert w <= 1400 and h <= 900, f"the running page scrolls: {w} × {h}"
    for sel in RUNNING_PARTS:
        ok, where = visible_without_scrolling(page, sel)
        assert ok, f"{sel} needs scrolling at 1400 × 900: {where}"
    canvas = rects(page, "#views canvas")
    assert min(r["width"] for r in canvas) >= (430 if n == 2 else 600), canvas   # sized to the screen, not a stamp
    for r in rects(page, "#chart-delay .uplot, #chart-queue .uplot"):
        assert r["width"] >= 280 and r["height"] >= 140, r
    # the clicked intersection: ringed on the canvas, its table beside the canvas, live ("as of t")
    click_intersection(page, 5)
    page.locator("#history table.decisions").wait_for(timeout=10000)
    assert page.evaluate("window.socsim.pick.i") == 5
    ok, where = visible_without_scrolling(page, "#history h3")
    assert ok, where
    heads = page.locator("#history thead th").all_text_contents()
    assert all(t.strip() for t in heads), f"a column without a header: {heads}"
    assert "t (s)" in heads and any("(veh·s)" in t for t in heads) and any(t.startswith("T(") and "(s)" in t for t in heads), heads
    first = int(re.search(r"as of t = (\d+)", page.locator("#history h3").text_content()).group(1))
    page.wait_for_function(f"(() => {{ const m = /as of t = (\\d+)/.exec(document.querySelector('#history h3').textContent);"
                           f" return m && Number(m[1]) > {first} + 20; }})()", timeout=15000)
    newest = int(page.locator("#history tbody tr").first.locator("td").first.text_content())
    assert newest > first, "the table follows the clock"
    # T(α) is shown in whole seconds or one decimal, never three
    for cell in page.locator("#history tbody td").all_text_contents():
        assert not re.search(r"\.\d\d", cell), cell


def test_before_start_the_page_says_what_will_appear(page, server):
    ready(page, server)
    assert page.locator("#live-empty").is_visible()
    assert "Start live" in page.locator("#live-empty").text_content()
    assert page.locator("#stage").is_hidden()
    assert page.locator("#empty-legend").text_content().count("vehicle") == 2


@pytest.mark.parametrize("size", ["390x844"])
@pytest.mark.parametrize("path", ["/#live", "/#compare", "/#jobs", "/#teaching"])
def test_every_page_fits_a_phone(page, server, size, path):
    ready(page, server, path)
    if path in ("/#live", "/#compare"):
        page.select_option("#speed", "100")
        start(page)
        wait_t(page, 60)
        click_intersection(page, 5)
        page.locator("#history table.decisions").wait_for(timeout=10000)
        canvas = rects(page, "#views canvas")
        assert all(330 <= r["width"] <= 390 and r["left"] >= 0 and r["right"] <= 390 for r in canvas), canvas
        charts = rects(page, "#chart-delay .uplot, #chart-queue .uplot")
        assert all(r["width"] >= 300 and r["right"] <= 390 for r in charts), charts
    if path == "/#teaching":
        page.locator("#teaching canvas").wait_for()
        page.click("#btn-teach-next")
        r = rects(page, "#teaching canvas")[0]
        assert r["right"] <= 390 and r["width"] >= 280, r     # the lane and its stop line on the screen
    w, _ = page_size(page)
    vw, _ = viewport(page)
    assert w <= vw, f"{path}: the page is {w} px wide on a {vw} px screen"
    wide = page.evaluate("""(() => [...document.querySelectorAll('body *')].filter(e => {
        const r = e.getBoundingClientRect(); if (!r.width) return false;
        let p = e.parentElement; while (p) { const s = getComputedStyle(p); if (['auto', 'scroll', 'hidden', 'clip'].includes(s.overflowX) && p !== document.body && p !== document.documentElement) return false; p = p.parentElement; }
        return r.right > window.innerWidth + 0.5; }).map(e => e.tagName + '#' + e.id + '.' + e.className).slice(0, 5))()""")
    assert wide == [], f"elements beyond the right edge: {wide}"
