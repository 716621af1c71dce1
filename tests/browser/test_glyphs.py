"""A decision glyph per controller family, inside its intersection's frame, on one labelled
scale, with a legend that says what it shows and the values on hover; distinct colours for the
setup signal and slow vehicles (issue 14, item 3)."""

from __future__ import annotations

import pytest

from tests.browser.helpers import ready, small, start, step_to

FAMILY = {"fixed": "none", "maxpressure": "pressure", "sotl": "counter", "soc": "number", "soc2": "interval",
          "socm": "interval", "soc2m": "interval"}
COLUMN = {"pressure": "pressure NS", "counter": "κ(NS)", "number": "C(NS)", "interval": "C(NS)"}

GEOMETRY = """(() => {
  const v = window.socsim.views[0], px = v.px, xy = v.hello.cell_xy;
  const roads = [];
  for (let k = 0; k < xy.length; k += 2) roads.push([xy[k] * px, xy[k + 1] * px, px, px]);
  return {glyphs: v.glyphs, roads, w: v.cssW, h: v.cssH, n: v.hello.n_intersections};
})()"""


def inside(r, f, tol=0.01):
    return r[0] >= f[0] - tol and r[1] >= f[1] - tol and r[0] + r[2] <= f[0] + f[2] + tol and r[1] + r[3] <= f[1] + f[3] + tol


def overlap(a, b):
    return a[0] < b[0] + b[2] and b[0] < a[0] + a[2] and a[1] < b[1] + b[3] and b[1] < a[1] + a[3]


# one of each glyph family in the fast loop (signed, counter, number, interval); the rest slow
@pytest.mark.parametrize("controller", ["maxpressure", "sotl", "soc", "soc2m",
                                        pytest.param("socm", marks=pytest.mark.slow),
                                        pytest.param("fixed", marks=pytest.mark.slow)])
def test_each_controller_draws_its_glyph_inside_its_frame(page, server, controller):
    ready(page, server)
    small(page, controller=controller)
    start(page)
    step_to(page, 150)
    page.wait_for_timeout(300)
    geo = page.evaluate(GEOMETRY)
    fam = FAMILY[controller]
    legend = page.locator(f'#legends .glyph-legend[data-family="{fam}"]')
    assert legend.count() == 1, page.locator("#legends").inner_text()
    if fam == "none":
        assert geo["glyphs"] == [], "fixed decides nothing: no glyph"
        assert "no decision glyph" in legend.inner_text()
        return
    glyphs = geo["glyphs"]
    assert len(glyphs) == geo["n"], "a glyph per intersection"
    assert len({g["scale"] for g in glyphs}) == 1, "one scale shared by every intersection"
    scale = glyphs[0]["scale"]
    frames = [g["frame"] for g in glyphs]
    for g in glyphs:
        f = g["frame"]
        assert 0 <= f[0] and 0 <= f[1] and f[0] + f[2] <= geo["w"] and f[1] + f[3] <= geo["h"], f"frame off the canvas: {f}"
        for m in g["marks"]:
            assert inside(m, f), f"intersection {g['i']}: a mark {m} outside its frame {f}"
        for road in geo["roads"]:
            assert not overlap(f, road), f"intersection {g['i']}: its frame {f} covers a road cell {road}"
    for a in range(len(frames)):
        for b in range(a + 1, len(frames)):
            assert not overlap(frames[a], frames[b]), "two frames overlap"
    marks = [m for g in glyphs for m in g["marks"]]
    assert marks, "no glyph drawn"
    # values become heights, not 2-px lines (sotl's counters, soc's costs, the pressures)
    assert max(m[3] for m in marks) > 6, marks
    if fam == "pressure":     # sign-aware: a positive pressure rises above the middle line, a negative one hangs below
        for g in glyphs:
            for (x, y, w, h), (_, v0, v1) in zip(g["marks"], g["shown"]):
                v = max(abs(v0), abs(v1)) * (1 if v1 >= 0 else -1)
                if v > scale * 0.05:
                    assert y + h <= g["base"] + 1.01, (g, v)
                if v < -scale * 0.05:
                    assert y >= g["base"] - 1.01, (g, v)
    # the legend names the scale and its unit; NS / WE are marked under the bars (drawn: the frames are tall enough)
    text = legend.inner_text()
    assert "frame" in text and ("veh·s" in text or "veh" in text) and str(int(scale)) in text.replace(" ", ""), text
    assert min(f[3] for f in frames) >= 28
    # hovering a glyph shows its values
    f = frames[0]
    box = page.locator("#views canvas").first.bounding_box()
    page.mouse.move(box["x"] + f[0] + f[2] / 2, box["y"] + f[1] + f[3] / 2)
    page.locator(".view .tip").first.wait_for(state="visible", timeout=5000)
    tip = page.locator(".view .tip").first.inner_text()
    assert "intersection 0" in tip and COLUMN[fam] in tip, tip


def test_setup_signal_and_slow_vehicles_have_distinct_colours(page, server):
    ready(page, server)
    colours = page.evaluate("import('/js/glyphs.js').then(m => m.COLORS)")
    rgb = lambda h: [int(h[k:k + 2], 16) for k in (1, 3, 5)]   # noqa: E731
    dist = lambda a, b: sum((x - y) ** 2 for x, y in zip(rgb(a), rgb(b))) ** 0.5   # noqa: E731
    for a, b in [("setup", "slow"), ("setup", "fast"), ("fast", "slow"), ("green", "setup"), ("red", "setup")]:
        assert dist(colours[a], colours[b]) > 120, (a, b, colours[a], colours[b])


def test_a_minimum_green_is_said_on_the_glyph_in_the_tip_and_in_the_history(page, server):
    """Under the agents' default ``in_min_green = skip`` nothing is decided while the minimum green
    refuses a switch: the glyph knows until when (the frame's ``sig_held_until``), the tip says
    "minimum green until t = …", and the history panel has a row for that green without a decision."""
    ready(page, server)
    small(page, controller="soc2")
    start(page)
    t = 120
    step_to(page, t)
    held = []
    while not held and t < 200:
        t += 1
        step_to(page, t)
        page.wait_for_timeout(50)
        held = page.evaluate("window.socsim.views[0].glyphs.filter(g => g.held >= 0).map(g => [g.i, g.held, g.frame])")
    assert held, "no minimum green between t = 120 and 200 s"
    i, until, f = held[0]
    frame_until = page.evaluate(f"window.socsim.client.last.runs[0].sig_held_until[{i}]")
    assert frame_until == until and t < until <= t + 5
    box = page.locator("#views canvas").first.bounding_box()
    page.mouse.move(box["x"] + f[0] + f[2] / 2, box["y"] + f[1] + f[3] / 2)
    page.locator(".view .tip").first.wait_for(state="visible", timeout=5000)
    tip = page.locator(".view .tip").first.inner_text()
    assert f"intersection {i}" in tip and f"minimum green until t = {until} s" in tip, tip
    page.mouse.click(box["x"] + f[0] + f[2] / 2, box["y"] + f[1] + f[3] / 2)
    page.wait_for_function("document.querySelector('#history tr.held') !== null", timeout=10000)
    rows = page.locator("#history tr.held").all_inner_texts()
    assert any(f"minimum green until t = {until} s" in r for r in rows), rows
