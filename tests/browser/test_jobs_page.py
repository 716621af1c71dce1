"""The jobs page (issue 14, item 6): a sweep reaches 100 %, its card shows the base scenario,
human names for the measures, a warning for too few runs, CSV and PNG downloads and a readable
figure; a running job can be cancelled, a finished card removed; event streams are opened only
for jobs that are still running."""

from __future__ import annotations

import httpx

from tests.browser.helpers import ready, small

COUNT_STREAMS = """
  window.__streams = [];
  const ES = window.EventSource;
  window.EventSource = function (url, opts) { window.__streams.push(String(url)); return new ES(url, opts); };
  window.EventSource.prototype = ES.prototype;
"""


def test_a_sweep_card_explains_itself_and_offers_its_files(page, server):
    page.add_init_script(COUNT_STREAMS)
    ready(page, server, "/#jobs")
    small(page, duration="600", q="300", controller="fixed")
    page.fill("#job-vary-values", "180,300")
    page.fill("#job-runs", "2")
    page.click("#btn-job")
    card = page.locator(".job").first
    page.wait_for_function("document.querySelector('.job .job-pct') && "
                           "document.querySelector('.job .job-pct').textContent === '100 %'", timeout=120000)
    job_id = card.get_attribute("data-job")
    assert page.evaluate("window.__streams") == [f"/api/jobs/{job_id}/events"], "one stream, for the running job"
    card.locator("table.results tbody tr").nth(1).wait_for(timeout=20000)
    base = card.locator(".job-base").inner_text()
    assert "2×2 grid" in base and "q 300 veh/h" in base and "fixed · rvd" in base and "q = 180, 300" in base, base
    heads = card.locator("table.results th").all_inner_texts()
    assert "average delay (s)" in heads and "throughput (veh/h)" in heads, heads
    assert not any("_" in h for h in heads), f"raw API names in the header: {heads}"
    assert "[" in card.locator("table.results tbody tr").first.inner_text()
    assert card.locator("td[data-gridlocked]").first.inner_text().startswith("0 of 2")
    assert "only 2 runs per point" in card.locator(".job-warn").inner_text()
    # downloads: the CSV of every run and the figure
    csv = card.locator("a.job-csv")
    png = card.locator("a.job-png")
    assert csv.is_visible() and png.is_visible() and card.locator(".job-cancel").is_hidden()
    r = httpx.get(server.url + csv.get_attribute("href"), timeout=10)
    assert r.status_code == 200 and "avg_delay_s" in r.text.splitlines()[0]
    r = httpx.get(server.url + png.get_attribute("href"), timeout=30)
    assert r.status_code == 200 and r.content[:4] == b"\x89PNG"
    # the figure at its own size (its small print readable), not squeezed
    img = card.locator("img")
    img.wait_for(timeout=20000)
    page.wait_for_function("document.querySelector('.job img').complete && document.querySelector('.job img').naturalWidth > 0")
    natural, shown = img.evaluate("i => [i.naturalWidth, i.getBoundingClientRect().width]")
    assert shown >= min(natural, 900) - 1, (natural, shown)
    # after a reload the finished job is shown without opening a stream for it
    page.reload()
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    page.locator(f'.job[data-job="{job_id}"] table.results').wait_for(timeout=20000)
    assert page.evaluate("window.__streams") == [], "no event stream for a finished job"
    # remove the card: gone, and still gone after a reload
    page.locator(f'.job[data-job="{job_id}"] .job-remove').click()
    assert page.locator(f'.job[data-job="{job_id}"]').count() == 0
    page.reload()
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    assert page.locator(f'.job[data-job="{job_id}"]').count() == 0


def test_a_running_job_can_be_cancelled_from_its_card(page, server):
    ready(page, server, "/#jobs")
    small(page, grid="4x4", duration="3600")
    page.fill("#job-vary-values", "180,300,540")
    page.fill("#job-runs", "10")
    page.click("#btn-job")
    card = page.locator(".job").first
    card.locator(".job-cancel").wait_for(state="visible")
    card.locator(".job-cancel").click()
    page.wait_for_function("document.querySelector('.job').dataset.status === 'cancelled'", timeout=60000)
    assert card.locator(".job-cancel").is_hidden() and card.locator(".job-remove").is_visible()
    job = httpx.get(f"{server.url}/api/jobs/{card.get_attribute('data-job')}", timeout=5).json()
    assert job["status"] == "cancelled"
