"""Labels follow the state: after a what-if change the chart legends, titles, glyph legends,
measures, the what-if form and the builder name only what runs now, the change is marked on the
charts, and Compare names both sides everywhere (issue 14, item 2)."""

from __future__ import annotations

import re

from tests.browser.helpers import CONTROLLERS, ready, server_scenarios, small, start, wait_t

# every place the page names a controller in words
LABELLED = ["#chart-delay .u-legend", "#chart-queue .u-legend", ".view h3", "#legends", "#measures"]


def named(page):
    """The controller names each labelled part mentions."""
    out = {}
    for sel in LABELLED:
        text = " ".join(page.locator(sel).all_inner_texts())
        out[sel] = {c for c in CONTROLLERS if re.search(rf"(?<![\w]){c}(?![\w])", text)}
    return out


def test_after_a_change_every_legend_names_the_running_controller(page, server):
    ready(page, server)
    small(page, controller="soc2m")
    page.select_option("#speed", "30")
    start(page)
    wait_t(page, 30)
    before = named(page)
    assert all(names <= {"soc2m"} for names in before.values()), before
    assert all("soc2m" in before[sel] for sel in LABELLED[:4]), before
    page.select_option("#whatif-controller", "maxpressure")
    sid = page.evaluate("window.socsim.session.id")
    assert server_scenarios(server, sid, until=lambda s: s[0]["controller"] == "maxpressure")[0]["controller"] == "maxpressure"
    page.wait_for_function("window.socsim.client.last.runs[0].controller === 'maxpressure'")
    page.wait_for_timeout(500)
    after = named(page)
    assert all(names <= {"maxpressure"} for names in after.values()), f"a legend names a controller that is not running: {after}"
    assert all("maxpressure" in after[sel] for sel in LABELLED[:4]), after
    # the form shows what runs, and the change is marked on both charts
    assert page.locator("#f-controller").input_value() == "maxpressure"
    assert page.locator("#whatif-controller").input_value() == "maxpressure"
    marks = page.evaluate("window.socsim.charts.marks")
    assert len(marks) == 1 and "soc2m → maxpressure" in marks[0]["text"], marks
    # maxpressure is never uncertain: soc2m's share does not carry over
    assert "never uncertain" in page.locator("#measures").text_content()
    # a demand change is marked too, and the form follows it
    page.evaluate("(() => { const el = document.getElementById('whatif-q'); el.value = '600';"
                  " el.dispatchEvent(new Event('input')); el.dispatchEvent(new Event('change')); })()")
    page.wait_for_function("window.socsim.client.last.runs[0].q === 600")
    page.wait_for_function("window.socsim.charts.marks.length === 2")
    assert "q 600" in page.evaluate("window.socsim.charts.marks[1].text")
    assert page.locator("#f-q").input_value() == "600"
    assert "q 600 veh/h" in page.locator(".view h3").text_content()


def test_compare_names_both_sides_everywhere_and_follows_a_change(page, server):
    ready(page, server, "/#compare")
    small(page, controller="fixed")
    page.select_option("#f-compare", "soc2m")
    page.select_option("#speed", "30")
    start(page)
    wait_t(page, 20)
    titles = page.locator(".view h3").all_text_contents()
    assert titles[0].startswith("left · fixed") and titles[1].startswith("right · soc2m"), titles
    delay_legend = page.locator("#chart-delay .u-legend").text_content()
    assert "left · fixed" in delay_legend and "right · soc2m" in delay_legend, delay_legend
    assert [o.strip() for o in page.locator("#whatif-side option").all_text_contents()] == ["left (fixed)", "right (soc2m)"]
    measures_head = page.locator("#measures thead, #measures tr").first.text_content()
    assert "left · fixed" in measures_head and "right · soc2m" in measures_head
    # change the right side: every label follows
    page.select_option("#whatif-side", "1")
    page.select_option("#whatif-controller", "sotl")
    page.wait_for_function("window.socsim.client.last.runs[1].controller === 'sotl'")
    page.wait_for_timeout(500)
    after = named(page)
    assert all(names <= {"fixed", "sotl"} and "sotl" in names for sel, names in after.items()
               if sel != "#legends"), after
    assert after["#legends"] == {"fixed", "sotl"}, after
    legend = page.locator("#chart-delay .u-legend").text_content()
    assert "right · sotl" in legend and "soc2m" not in legend, legend
    assert page.locator("#f-compare").input_value() == "sotl"
    assert "right: soc2m → sotl" in page.evaluate("window.socsim.charts.marks[0].text")
    assert [o.strip() for o in page.locator("#whatif-side option").all_text_contents()] == ["left (fixed)", "right (sotl)"]
