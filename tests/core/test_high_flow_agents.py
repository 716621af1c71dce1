"""The paper's agents at high flow (SPEC §5): T(α) of SOC_2 / SOC_2M from the interval model,
SOTL's platoon rule on moving vehicles, gridlock as a measure."""

import numpy as np
import pytest

from core.config import Scenario
from core.controllers.frame import critical_action
from core.interval import endpoint_clear_time
from core.metrics import GRIDLOCK_WINDOW_S, record_stillness
from core.network import EASTBOUND
from core.simulation import Simulation


def _queue_on_red(controller, n, window):
    """1 × 1, VSN, NS green: ``n`` vehicles standing bumper to bumper at the (red) eastbound stop
    line; one step, so the agent decides once."""
    sim = Simulation(Scenario(grid=(1, 1), q=0, duration_s=10, controller=controller, detection="vsn",
                              controller_params={"window": window}))
    lane = 2 * 1 + 0  # eastbound lane of row 0
    stop = sim.network.arrays.appr_stop[EASTBOUND]
    for k in range(n):
        sim.place_vehicle(lane, stop - 1 - k, 0, vel=0)
    sim.step(1)
    return sim


@pytest.mark.parametrize("controller", ["soc2", "soc2m"])
def test_window_is_red_time_plus_setup_plus_the_interval_models_clear_time(controller):
    n = 12
    sim = _queue_on_red(controller, n, "interval")
    obs = sim.controller.state.obs
    a = EASTBOUND  # approach 4 · 0 + d
    assert obs.n[a] == n
    tau, stop = 5, sim.network.link_cells
    sx, sv = np.zeros((2, stop), np.int64), np.zeros((2, stop), np.int64)
    g = max(endpoint_clear_time(obs.xlo, obs.vlo, a, n, 1, stop, tau, 120, sx, sv),
            endpoint_clear_time(obs.xhi, obs.vhi, a, n, 2, stop, tau, 120, sx, sv))
    red_time = 5  # WE has been red for the minimum green at t = 0 (core.signals.make_signals)
    assert sim.world.dec.window[0, 1] == red_time + tau + g
    assert sim.world.dec.window[0, 0] == 0  # T(α^C) = 0


def test_a_full_link_is_critical_at_once_only_under_the_queue_window():
    """The artefact of the old reading: the queue model at the CA's saturation flow needs
    ≈ 4 s per vehicle, so 30 standing vehicles make WE critical (T ≥ 120 s) at once; the
    interval model clears them in well under T_crit."""
    interval = _queue_on_red("soc2m", 30, "interval").world.dec.window[0, 1]
    queue = _queue_on_red("soc2m", 30, "queue").world.dec.window[0, 1]
    assert queue >= 120 > interval


def test_without_t_crit_no_action_is_forced():
    window = np.array([[0.0, 1e9]])
    assert critical_action(window, 0, 0, 2, 120) == 1
    assert critical_action(window, 0, 0, 2, 0) == -1
    sim = Simulation(Scenario(grid=(2, 2), q=540, duration_s=600, controller="soc2m",
                              controller_params={"t_crit_s": 0}))
    sim.run()  # the clear times then run to their own cap, not to T_crit


def test_at_q_540_soc2m_switches_at_most_half_as_often_as_soc2_and_no_agent_every_20_s():
    """SPEC §5 / issue: 4 × 4, q = 540, f = 0.2, RVD, 1 h, seed 1."""
    switches = {c: Simulation(Scenario(q=540, duration_s=3600, seed=1, controller=c)).run().to_dict()
                ["switches_per_intersection_h"] for c in ("soc2", "soc2m", "socm")}
    assert switches["soc2m"] <= 0.5 * switches["soc2"]
    assert switches["soc2m"] <= 3600 / 20 and switches["socm"] <= 3600 / 20


def test_sotl_counting_standing_vehicles_locks_the_grid_and_the_run_says_so():
    """4 × 4, q = 360, RVD, seed 1, 3 h: counting every vehicle near the green signal (the old
    reading) stops SOTL switching behind blocked exits and the grid locks; gridlock_s reports
    it. Counting approaching (moving) vehicles, completions keep growing to the end."""
    base = Scenario(q=360, duration_s=10800, seed=1, controller="sotl")
    locked = Simulation(base.replace(controller_params={"platoon_count": "all"}))
    locked_result = locked.run().to_dict()
    assert locked_result["gridlock_s"] is not None and locked_result["gridlock_s"] < 10800 - GRIDLOCK_WINDOW_S
    done = locked.result().timeseries["vehicles_completed"]
    t_lock = locked_result["gridlock_s"] // 60
    assert done[-1] == done[t_lock + 1]  # nothing completed after the lock

    moving = Simulation(base)
    result = moving.run().to_dict()
    assert result["gridlock_s"] is None
    done = moving.result().timeseries["vehicles_completed"]
    assert done[-1] > done[-31] > done[-61]  # still growing in each of the last two half-hours


FIGURE_PAIRS = [(c, "rvd") for c in ("sotl", "soc", "soc2", "socm", "soc2m")] + \
               [(c, "vsn") for c in ("soc", "soc2", "socm", "soc2m")]


@pytest.mark.slow
@pytest.mark.parametrize("controller,detection", FIGURE_PAIRS)
def test_no_controller_of_figs_5_to_8_gridlocks(controller, detection):
    for q in (360.0, 540.0, 720.0):
        for seed in (1, 2):
            r = Simulation(Scenario(q=q, seed=seed, duration_s=10800, controller=controller,
                                    detection=detection)).run().to_dict()
            assert r["gridlock_s"] is None, (controller, detection, q, seed, r["gridlock_s"])


def test_stillness_needs_300_still_seconds_with_vehicles_in_the_network():
    still = np.full(2, -1, np.int64)
    for t in range(GRIDLOCK_WINDOW_S - 1):
        record_stillness(t, 5, 0, still)
    assert still[1] == -1 and still[0] == 0
    record_stillness(GRIDLOCK_WINDOW_S, 5, 3, still)        # something moved: the stretch ends
    assert still[0] == -1 and still[1] == -1
    for t in range(1000, 1000 + GRIDLOCK_WINDOW_S):
        record_stillness(t, 0 if t < 1100 else 4, 0, still)  # empty network first: no stretch
    assert still[1] == -1 and still[0] == 1100  # 200 s still so far, not yet a gridlock
    record_stillness(1999, 4, 2, still)
    for t in range(2000, 2000 + GRIDLOCK_WINDOW_S):
        record_stillness(t, 4, 0, still)
    assert still[1] == 2000
    for t in range(3000, 3000 + 2 * GRIDLOCK_WINDOW_S):
        record_stillness(t, 4, 0, still)
    assert still[1] == 2000  # the first gridlock is reported


def test_sotl_platoon_rule_counts_only_approaching_vehicles_within_25_m():
    """Front first: a standing vehicle at the line and a moving one 2 cells back are within the
    3 platoon cells; one 5 cells back is not. Moving only: 1; every vehicle: 2."""
    from core.controllers.sotl import approaching

    act_appr = np.array([[[0, 1], [2, 3]]])        # action NS shows approaches 0, 1 green; WE 2, 3
    appr_green = np.array([[7, 0], [7, 0], [0, 7], [0, 7]], np.int8)   # NS shows every turn of 0, 1; WE of 2, 3
    obs_n = np.array([3, 0, 0, 0])
    turn = np.zeros((4, 40), np.int8)
    xp = np.zeros((4, 40))
    vp = np.zeros((4, 40))
    xp[0, :3] = [39.0, 37.0, 35.0]                 # stop cell 40: cells 37 … 39 are within 3 cells
    vp[0, :3] = [0.0, 1.5, 1.5]
    args = (act_appr, appr_green, obs_n, turn, xp, vp, 40)
    assert approaching(0, 0, 3, *args, True) == 1
    assert approaching(0, 0, 3, *args, False) == 2
    assert approaching(0, 1, 3, *args, False) == 0
    appr_green[0, 0] = 0b101                       # a stage of straight and right only: the left turners wait
    turn[0, 0] = 1
    assert approaching(0, 0, 3, *args, False) == 1
