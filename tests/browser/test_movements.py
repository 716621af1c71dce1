"""Turning movements and stage sets on the dashboard's live canvas (issue 16, item 4): a signal
head per movement, coloured by the hello's stage_mv of the current stage, one labelled bar per
stage, turning vehicles drawn once at their cells in the boxes; and the two-phase grid as before."""

from __future__ import annotations

from tests.browser.helpers import click_intersection, ready, small, start, wait_t

N_MOVEMENTS = 12

# what the canvas shows now: the heads drawn (with the pixel at each one's probe point), the
# vehicles in a box (with the pixel at their cell's centre) and the frame they were drawn from
CANVAS = """(() => {
  const v = window.socsim.views[0], hello = v.hello, run = v.lastFrame.runs[0], px = v.px, xy = hello.cell_xy;
  const g = v.canvas.getContext('2d');
  const rgb = (x, y) => Array.from(g.getImageData(Math.floor(x * v.dpr), Math.floor(y * v.dpr), 1, 1).data.slice(0, 3));
  const boxed = [];
  run.veh_cell.forEach((c, k) => {
    const x = xy[2 * c] + 0.5, y = xy[2 * c + 1] + 0.5;
    if (hello.int_xy.some(([cx, cy]) => Math.abs(x - cx) < 1 && Math.abs(y - cy) < 1))
      boxed.push({cell: c, cls: run.veh_cls[k], rgb: rgb(x * px, y * px)});
  });
  return {actions: hello.actions, stage_mv: Array.from(hello.stage_mv), appr_serving: hello.appr_serving,
          sig_action: Array.from(run.sig_action), sig_setup: Array.from(run.sig_setup),
          veh_cell: Array.from(run.veh_cell), boxed, n_int: hello.n_intersections,
          heads: v.heads.map((h) => ({i: h.i, a: h.a, turn: h.turn, mv: h.mv, state: h.state, rgb: rgb(...h.probe)}))};
})()"""


def colours(page):
    hexes = page.evaluate("import('/js/glyphs.js').then(m => m.COLORS)")
    return {k: [int(h[j:j + 2], 16) for j in (1, 3, 5)] for k, h in hexes.items() if h.startswith("#")}


def nearest(rgb, palette, names):
    return min(names, key=lambda n: sum((a - b) ** 2 for a, b in zip(rgb, palette[n])))


def check_canvas(snap, palette):
    """Every head's state and colour follow stage_mv of its intersection's current stage; every
    vehicle is drawn once, those in a box in their class's colour at their cell."""
    m = len(snap["actions"])
    assert len(snap["heads"]) == N_MOVEMENTS * snap["n_int"], "three heads per approach"
    for h in snap["heads"]:
        i = h["i"]
        shown = snap["stage_mv"][(i * m + snap["sig_action"][i]) * N_MOVEMENTS + h["mv"]] == 1
        want = "setup" if snap["sig_setup"][i] > 0 else ("green" if shown else "red")
        assert h["state"] == want, (h, snap["sig_action"][i])
        assert nearest(h["rgb"], palette, ("green", "red", "setup")) == want, (h, palette[want])
    assert len(set(snap["veh_cell"])) == len(snap["veh_cell"]), "a vehicle drawn twice"
    for v in snap["boxed"]:
        assert nearest(v["rgb"], palette, ("fast", "slow", "box", "road")) == ("slow" if v["cls"] else "fast"), v


def check_labels(glyphs, names):
    """One bar per stage, labelled by its name under it, in order, inside the frame, no two overlapping."""
    assert glyphs, "no glyph drawn"
    for gl in glyphs:
        fx, fy, fw, fh = gl["frame"]
        assert [lab[1] for lab in gl["labels"]] == names, gl["labels"]
        assert len(gl["marks"]) == len(names), "a bar per stage"
        xs = [lab[2] for lab in gl["labels"]]
        for (_, name, x, _, w), (bx, _, bw, _) in zip(gl["labels"], gl["marks"]):
            assert fx <= x - w / 2 and x + w / 2 <= fx + fw, f"label {name} outside its frame"
            assert abs(x - (bx + bw / 2)) < 0.5, f"label {name} not under its bar"
        for a in range(len(xs) - 1):
            w0, w1 = gl["labels"][a][4], gl["labels"][a + 1][4]
            assert xs[a] + w0 / 2 <= xs[a + 1] - w1 / 2 + 0.5, "two stage labels overlap"


def test_lead_lefts_with_turns_heads_per_movement_and_three_labelled_stages(page, server):
    ready(page, server)
    small(page, controller="fixed", stages="lead-lefts", turn_left="0.2", turn_right="0.1", q="600")
    page.select_option("#speed", "30")
    start(page)
    palette = colours(page)
    hello = page.evaluate("window.socsim.client.hello.actions")
    assert hello == ["NS-left", "NS", "WE"]
    served, split, boxed = set(), False, 0
    for _ in range(40):                        # ≥ 3 stage changes of the fixed cycle at 30 × real time
        page.wait_for_timeout(250)
        snap = page.evaluate(CANVAS)
        check_canvas(snap, palette)
        served |= {a for a, s in zip(snap["sig_action"], snap["sig_setup"]) if s == 0}
        by_appr = {}
        for h in snap["heads"]:
            by_appr.setdefault(h["a"], set()).add(h["state"])
        split |= any(states == {"green", "red"} for states in by_appr.values())
        boxed += len(snap["boxed"])
        if served == {0, 1, 2} and split and boxed >= 5:
            break
    assert served == {0, 1, 2}, f"not every stage was seen served: {served}"
    assert split, "no approach showed one movement green and another red (NS-left: only the left turns go)"
    assert boxed >= 5, "hardly any vehicle drawn in a box"
    # the hover tip names the stage running
    page.mouse.move(*page.evaluate("(() => { const v = window.socsim.views[0]; const [x, y] = v.hello.int_xy[0];"
                                   " const r = v.canvas.getBoundingClientRect(); return [r.left + x * v.px, r.top + y * v.px]; })()"))
    page.locator(".view .tip").first.wait_for(state="visible", timeout=5000)
    tip = page.locator(".view .tip").first.inner_text()
    assert "fixed cycle:" in tip and any(f"serving {a}" in tip or f"setting up {a}" in tip for a in hello), tip
    # a controller with costs: one bar per stage, labelled by its name inside the glyph's frame
    page.select_option("#whatif-controller", "maxpressure")
    page.wait_for_function("(() => { const gs = window.socsim.views[0].glyphs; return gs.length === 4 &&"
                           " gs.every((g) => g.shown && g.shown.length === 3); })()", timeout=30000)
    check_labels(page.evaluate("window.socsim.views[0].glyphs"), hello)
    check_canvas(page.evaluate(CANVAS), palette)
    # the history panel: a pressure column per stage
    click_intersection(page, 0)
    page.locator("#history table").wait_for(timeout=10000)
    page.wait_for_function("document.querySelectorAll('#history thead th').length >= 6", timeout=10000)
    heads = page.locator("#history thead th").all_text_contents()
    assert [h for h in heads if h.startswith("pressure")] == [f"pressure {a} (veh)" for a in hello], heads


def test_two_phase_default_heads_of_a_served_approach_are_green_together(page, server):
    ready(page, server)
    small(page)
    page.select_option("#speed", "30")
    start(page)
    wait_t(page, 60)
    palette = colours(page)
    for _ in range(6):
        page.wait_for_timeout(300)
        snap = page.evaluate(CANVAS)
        assert snap["actions"] == ["NS", "WE"]
        check_canvas(snap, palette)
        for h in snap["heads"]:
            i = h["i"]
            want = "setup" if snap["sig_setup"][i] > 0 else \
                ("green" if snap["appr_serving"][h["a"]][snap["sig_action"][i]] else "red")
            assert h["state"] == want, h
    page.wait_for_function("window.socsim.views[0].glyphs.length === 4", timeout=30000)
    for gl in page.evaluate("window.socsim.views[0].glyphs"):
        assert [lab[1] for lab in gl["labels"]] == ["NS", "WE"]


def test_protected_lefts_four_labelled_bars_and_heads(page, server):
    ready(page, server)
    small(page, controller="maxpressure", stages="protected-lefts", turn_left="0.2", turn_right="0.1")
    page.select_option("#speed", "30")
    start(page)
    names = page.evaluate("window.socsim.client.hello.actions")
    assert names == ["NS", "NS-left", "WE", "WE-left"]
    page.wait_for_function("(() => { const gs = window.socsim.views[0].glyphs; return gs.length === 4 &&"
                           " gs.every((g) => g.shown && g.shown.length === 4); })()", timeout=30000)
    check_labels(page.evaluate("window.socsim.views[0].glyphs"), names)
    check_canvas(page.evaluate(CANVAS), colours(page))
