"""A kinder first run and honest forms (issue 14, items 4 and 5, the page side): the default
live scenario is not oversaturated, growing entry queues are explained with the saturation
flow, a finished run is summarised and its controls disabled; every bad field is reported at
once, echoing what was typed, against the service's limits, and runs < 3 are flagged."""

from __future__ import annotations

import json

from tests.app.conftest import REPO
from tests.browser.helpers import ready, small, start, wait_t


def test_the_default_live_scenario_is_the_shared_one_and_not_oversaturated(page, server):
    ready(page, server)
    defaults = json.loads((REPO / "static" / "live-defaults.json").read_text())["scenario"]
    assert page.locator("#f-q").input_value() == str(defaults["q"]) == "300"
    assert page.locator("#f-controller").input_value() == defaults["controller"]
    assert page.locator("#f-grid").input_value() == "4x4"
    assert page.locator("#whatif-q").input_value() == "300"
    sent = []
    page.on("request", lambda r: sent.append(r.post_data_json) if r.url.endswith("/api/live") and r.method == "POST" else None)
    page.select_option("#speed", "max")
    start(page)
    assert sent[0]["scenario"]["q"] == 300 and sent[0]["scenario"]["grid"] == [4, 4]
    wait_t(page, 900, timeout=60000)
    assert page.locator("#queue-note").count() == 0, "no entry-queue warning on the default scenario"
    queued = page.evaluate("window.socsim.client.last.runs[0].measures.vehicles_in_entry_queues")
    assert queued < 20, queued


def test_growing_entry_queues_are_explained(page, server):
    ready(page, server)
    small(page, q="1800")
    page.select_option("#speed", "max")
    start(page)
    page.locator("#queue-note").wait_for(timeout=60000)
    note = page.locator("#queue-note").inner_text()
    assert ("Entry queues are growing" in note or "Entry queues are long" in note) and "saturation flow" in note and "0.236" in note and "q = 1800" in note, note


def test_a_finished_run_is_summarised_and_its_controls_disabled(page, server):
    ready(page, server)
    small(page, duration="240")
    page.select_option("#speed", "max")
    start(page)
    page.locator("#summary").wait_for(timeout=60000)
    assert "Finished at t = 240 s" in page.locator("#summary").inner_text()
    assert "average delay" in page.locator("#summary").inner_text()
    assert page.locator("#btn-pause").is_disabled() and page.locator("#btn-step").is_disabled()
    assert "(finished)" in page.locator("#live-clock").text_content()


def test_the_delay_help_explains_an_early_negative_average(page, server):
    ready(page, server)
    small(page)
    page.select_option("#speed", "1")
    start(page, frames=1)
    help_text = page.locator("#measures th").first.get_attribute("title")
    assert "below 0" in help_text and "free-flow" in help_text, help_text


def test_every_bad_field_is_reported_at_once_and_nothing_is_sent(page, server):
    ready(page, server)
    posts = []
    page.on("request", lambda r: posts.append(r.url) if r.method == "POST" else None)
    page.fill("#f-grid", "0x0")
    page.fill("#f-q", "-5")
    page.fill("#f-p_fast", "abc")
    page.click("#btn-start")
    errors = {key: page.locator(f'.error[data-error="scenario.{key}"]').text_content() for key in ("grid", "q", "p_fast")}
    assert "got 0x0" in errors["grid"], errors
    assert errors["q"] == "q: must be between 0 and 3600 veh/h (got -5)", errors
    assert 'got "abc"' in errors["p_fast"], errors
    assert "3 fields need a change" in page.locator("#live-error").text_content()
    assert posts == [], "nothing is sent while a field is wrong"


def test_the_page_uses_the_service_limits_when_it_states_them(page, server):
    def add_limits(route):
        body = route.fetch().json()
        body["service"] = {"max_grid": 8, "max_duration_s": 3600, "max_runs_per_job": 50}
        route.fulfill(json=body)

    page.route("**/api/scenario", add_limits)
    ready(page, server)
    assert "1 … 8" in page.locator("#f-grid").get_attribute("title")
    assert "1 … 3600 s" in page.locator("#f-duration_s").get_attribute("title")
    assert page.locator("#whatif-q").get_attribute("max") == "3600", "the q slider reaches the field's maximum"
    page.fill("#f-grid", "9x9")
    page.fill("#f-duration_s", "7200")
    page.click("#btn-start")
    assert "between 1 and 8 on this service (got 9x9)" in page.locator('.error[data-error="scenario.grid"]').text_content()
    assert "(got 7200)" in page.locator('.error[data-error="scenario.duration_s"]').text_content()
    page.goto(server.url + "/#jobs")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    page.fill("#job-runs", "60")
    page.click("#btn-job")
    assert "runs: must be between 1 and 50 (got 60)" in page.locator('.error[data-error="runs"]').text_content()


def test_jobs_form_reports_every_bad_value_and_flags_too_few_runs(page, server):
    ready(page, server, "/#jobs")
    posts = []
    page.on("request", lambda r: posts.append(r.url) if r.method == "POST" else None)
    page.fill("#job-vary-values", "abc, -5")
    page.fill("#job-runs", "0")
    page.fill("#f-q", "-1")
    page.click("#btn-job")
    vary = page.locator('.error[data-error="vary"]').text_content()
    assert 'vary.q: must be a number (got "abc")' in vary and "vary.q: must be between 0 and 3600 veh/h (got -5)" in vary, vary
    assert "runs: must be between 1 and" in page.locator('.error[data-error="runs"]').text_content()
    assert "q: must be between 0 and 3600 veh/h (got -1)" in page.locator('.error[data-error="scenario.q"]').text_content()
    assert posts == []
    page.fill("#job-runs", "2")
    page.dispatch_event("#job-runs", "input")
    runs = page.locator('.error[data-error="runs"]')
    assert "3 or more" in runs.text_content() and "warn" in runs.get_attribute("class")
    # p fast / p slow say what they are
    assert "braking" in page.locator('label[for="f-p_fast"]').text_content()
    assert "probability" in page.locator("#f-p_slow").get_attribute("title")
