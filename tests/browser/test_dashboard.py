"""The dashboard in a real browser: loads cleanly, the live canvas moves, the q control
changes the simulation on the server, compare and teaching modes render, the token reaches the
server. (The fit, labels, glyphs, first run and jobs: their own modules; viser: test_viser.py.)"""

from __future__ import annotations

import time

import httpx
import pytest

from tests.app.conftest import LiveServer


def fill_small_scenario(page, grid="2x2", duration="1200"):
    page.fill("#f-grid", grid)
    page.fill("#f-link_cells", "20")
    page.fill("#f-duration_s", duration)


def start_live(page, server, path="/"):
    page.goto(server.url + path)
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    fill_small_scenario(page)
    page.click("#btn-start")
    page.wait_for_function("window.socsim.client && window.socsim.client.frames > 2", timeout=20000)


def test_dashboard_loads_without_console_errors(page, server):
    page.goto(server.url + "/")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    assert page.locator("#f-q").input_value() == "300"          # the live default (static/live-defaults.json)
    assert page.locator("#p-t_crit_s").input_value() == "120"   # soc2m's default, from the API
    page.select_option("#f-controller", "fixed")
    assert page.locator("#p-cycle_s").input_value() == "60"


def test_the_rules_readings_are_left_to_the_network_unless_chosen(page, server):
    """keep_clear and the ruled controller options (core/readings.py) offer "by the network",
    selected by default and not sent, so the service's defaults rule decides them; a chosen
    value is sent as chosen."""
    page.goto(server.url + "/")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    assert page.locator("#f-keep_clear").input_value() == ""
    assert "by the network" in page.locator("#f-keep_clear option").first.text_content()
    assert page.locator("#p-pocket_queues").input_value() == ""          # soc2m's ruled option
    assert page.locator("#p-window").input_value() == "interval"          # not a ruled one
    sent = page.evaluate("window.socsim.builder.scenario()")
    assert "keep_clear" not in sent and "pocket_queues" not in sent["controller_params"]
    page.select_option("#f-keep_clear", "room")
    page.select_option("#p-pocket_queues", "apart")
    sent = page.evaluate("window.socsim.builder.scenario()")
    assert sent["keep_clear"] == "room" and sent["controller_params"]["pocket_queues"] == "apart"


def test_validation_message_is_shown_beside_the_field(page, server):
    page.goto(server.url + "/")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    page.fill("#f-q", "-5")
    page.click("#btn-start")
    err = page.locator('.error[data-error="scenario.q"]')
    err.wait_for()
    page.wait_for_function("document.querySelector('.error[data-error=\"scenario.q\"]').textContent !== ''")
    assert "q: must be between 0 and 3600 veh/h" in err.text_content()


def test_live_canvas_changes_between_frames(page, server):
    start_live(page, server)
    canvas = page.locator("#views canvas").first
    first = canvas.evaluate("c => c.toDataURL()")
    page.wait_for_function("window.socsim.client.frames > 10")
    time.sleep(0.5)
    second = canvas.evaluate("c => c.toDataURL()")
    assert first != second
    # the client decoded the frame by the layout the hello carried: every array field of a run
    # is a typed array of its wire dtype, of the length the network gives
    decoded = page.evaluate("""(() => {
      const c = window.socsim.client, run = c.last.runs[0], names = {i1: 'Int8Array', u1: 'Uint8Array',
        i2: 'Int16Array', i4: 'Int32Array', f4: 'Float32Array'};
      const out = {};
      for (const [name, type] of Object.entries(c.hello.layout.run)) {
        if (names[type]) out[name] = [run[name].constructor.name === names[type], run[name].length];
      }
      return {out, n_veh: run.n_veh, n_int: c.hello.n_intersections, n_act: c.hello.actions.length,
              cell_xy: c.hello.cell_xy.constructor.name};
    })()""")
    from app.live.frames import RUN_FIELDS

    assert set(decoded["out"]) == {f.name for f in RUN_FIELDS if f.is_array}
    assert all(ok for ok, _ in decoded["out"].values()), decoded
    assert decoded["out"]["veh_cell"][1] == decoded["n_veh"] and decoded["cell_xy"] == "Float32Array"
    assert decoded["out"]["dec_lo"][1] == decoded["n_int"] * decoded["n_act"]
    # clicking an intersection opens its decision history
    box = page.evaluate("(() => { const v = window.socsim.views[0]; const [x, y] = v.hello.int_xy[0];"
                        " const r = v.canvas.getBoundingClientRect();"
                        " return [r.left + x * v.px * r.width / v.canvas.width, r.top + y * v.px * r.height / v.canvas.height]; })()")
    page.mouse.click(box[0], box[1])
    page.locator("#history table").wait_for(timeout=10000)
    assert "Intersection 0" in page.locator("#history").text_content()
    assert page.locator("#history tbody tr").count() > 0


def test_moving_the_q_control_changes_what_the_server_simulates(page, server):
    start_live(page, server)
    sid = page.evaluate("window.socsim.session.id")
    page.evaluate("(() => { const el = document.getElementById('whatif-q'); el.value = '1080';"
                  " el.dispatchEvent(new Event('input')); el.dispatchEvent(new Event('change')); })()")
    deadline = time.monotonic() + 10
    while time.monotonic() < deadline:
        sessions = {s["id"]: s for s in httpx.get(server.url + "/api/live", timeout=5).json()}
        if sessions[sid]["scenarios"][0]["q"] == 1080:
            break
        time.sleep(0.1)
    assert sessions[sid]["scenarios"][0]["q"] == 1080
    page.wait_for_function("document.querySelector('.view h3').textContent.includes('q 1080')")


def start_compare(page, server):
    """Compare mode on the small scenario: fixed (left) against soc2m (right), running."""
    page.goto(server.url + "/#compare")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    fill_small_scenario(page)
    page.select_option("#f-controller", "fixed")
    page.select_option("#f-compare", "soc2m")
    page.click("#btn-start")
    page.wait_for_function("window.socsim.client && window.socsim.client.frames > 3", timeout=20000)


def test_compare_mode_shows_two_controllers_in_step(page, server):
    start_compare(page, server)
    titles = page.locator(".view h3").all_text_contents()
    assert len(titles) == 2 and titles[0].startswith("left · fixed") and titles[1].startswith("right · soc2m")


def test_compare_mode_what_if_changes_the_chosen_side_only(page, server):
    start_compare(page, server)
    assert page.locator("#whatif-side").is_visible()
    page.select_option("#whatif-side", "1")                  # the right side
    assert page.locator("#whatif-controller").input_value() == "soc2m"
    page.select_option("#whatif-controller", "sotl")
    page.wait_for_function("document.querySelectorAll('.view h3')[1].textContent.startsWith('right · sotl')", timeout=10000)
    assert page.locator(".view h3").first.text_content().startswith("left · fixed"), "the left side kept its controller"
    page.select_option("#whatif-side", "0")
    assert page.locator("#whatif-controller").input_value() == "fixed"
    page.select_option("#whatif-detection", "vsn")
    page.wait_for_function("document.querySelectorAll('.view h3')[0].textContent.includes('vsn')", timeout=10000)
    titles = page.locator(".view h3").all_text_contents()
    assert titles[0].startswith("left · fixed · vsn") and titles[1].startswith("right · sotl · rvd"), titles
    # q stays common to both sides
    page.evaluate("(() => { const el = document.getElementById('whatif-q'); el.value = '1080';"
                  " el.dispatchEvent(new Event('input')); el.dispatchEvent(new Event('change')); })()")
    page.wait_for_function("[...document.querySelectorAll('.view h3')].every(h => h.textContent.includes('q 1080'))",
                           timeout=10000)


def test_a_reading_option_is_a_choice_and_reaches_the_server(page, server):
    """The soc2m window reading is offered as a select with the API's choices, and a live run
    started with the alternative reports it back in its scenario."""
    page.goto(server.url + "/")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    page.select_option("#f-controller", "soc2m")
    options = page.locator("#p-window option").all_text_contents()
    assert options == ["interval", "queue"] and page.locator("#p-window").input_value() == "interval"
    assert page.locator("#f-entry option").all_text_contents() == ["queue", "drop"]
    page.select_option("#p-window", "queue")
    fill_small_scenario(page)
    page.click("#btn-start")
    page.wait_for_function("window.socsim.client && window.socsim.client.frames > 2", timeout=20000)
    sessions = httpx.get(server.url + "/api/live").json()
    assert any(sc["controller_params"].get("window") == "queue" for s in sessions for sc in s["scenarios"]), sessions


def test_teaching_mode_steps_through_fig1_and_fig2(page, server):
    page.goto(server.url + "/#teaching")
    page.wait_for_function("document.querySelector('#teaching h3')")
    text = lambda: page.locator("#teaching").text_content()
    assert page.locator("#btn-teach-prev").is_disabled()
    seen, counts, choices = [], [], []
    while True:
        seen.append(page.locator("#teaching h3").text_content())
        if page.locator("#teach-counts").count():
            counts.append((seen[-1].split(":")[1].split(",")[0], page.locator("#teach-counts").text_content()))
        if page.locator("#teach-choice").count():
            choices.append(page.locator("#teach-choice").text_content())
        if page.locator("#btn-teach-next").is_disabled():
            break
        page.click("#btn-teach-next")
    assert len(set(seen)) == len(seen) > 14, "every step is a new picture"
    a = [c for fig, c in counts if "(a)" in fig]
    b = [c for fig, c in counts if "(b)" in fig]
    assert len(a) == len(b) == 7, "t = 0 … 6 for each arrangement"
    parse = lambda s: tuple(int(x) for x in s.strip("()").split(","))
    for series, end in ((a, (8, 14)), (b, (7, 13))):
        values = [parse(c) for c in series]
        assert values[-1] == end
        assert all(p[0] <= q[0] and p[1] <= q[1] for p, q in zip(values, values[1:])), "counts accumulate"
        assert values[0] != end
    assert choices == ["keep action 1", "switch to action 3"]
    # Back returns to the previous step; the last step's sentence explains the choice
    assert "switches to action 3" in text()
    page.click("#btn-teach-prev")
    assert "certainly cheaper than action 1? [12, 18] < [20, 30] needs 18 < 20: yes" in text()


@pytest.fixture(scope="module")
def token_server(tmp_path_factory):
    srv = LiveServer(tmp_path_factory.mktemp("browser-token"), SOCSIM_API_TOKEN="s3cret", SOCSIM_WORKERS=1,
                     SOCSIM_MAX_LIVE_SESSIONS=2, SOCSIM_LIVE_IDLE_S=1, SOCSIM_MAX_GRID=8).start()
    yield srv
    srv.stop()


def test_with_a_token_the_dashboard_sends_it_on_post_and_on_the_websocket(page, token_server):
    page.goto(token_server.url + "/")
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    fill_small_scenario(page)
    page.expected_errors.append("401")
    page.click("#btn-start")      # no token entered: the POST is refused
    page.wait_for_function("document.getElementById('live-error').textContent.includes('Bearer')")
    page.fill("#api-token", "s3cret")
    page.dispatch_event("#api-token", "change")
    page.click("#btn-start")      # the POST carries the header, the WebSocket the first message
    page.wait_for_function("window.socsim.client && window.socsim.client.frames > 2", timeout=20000)
    assert page.locator("#views canvas").count() == 1
    # the token stays for this tab
    page.reload()
    page.wait_for_function("document.getElementById('status').textContent === 'ready'")
    assert page.locator("#api-token").input_value() == "s3cret"
    page.expected_errors.append("401")
