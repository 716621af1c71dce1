"""The signal object alone enforces setup time (all red), minimum green and the decision cadence."""

import numpy as np

from core.config import Scenario
from core.signals import apply_requests, make_signals
from core.simulation import Simulation


def _trace(scenario):
    sim = Simulation(scenario)
    sig, dec = sim.world.sig, sim.world.dec
    shown, decided = [], []
    for _ in range(scenario.duration_s):
        sim.step(1)
        green = (sig.setup_left == 0) & (sig.green_time >= 1)  # green during the step just done
        shown.append(np.where(green, sig.action, -1))  # -1: all red (setup time)
        decided.append(dec.decided.copy())
    return sim, np.array(shown), np.array(decided)


def test_fixed_cycle_gives_setup_time_all_red_and_equal_greens():
    scenario = Scenario(grid=(1, 2), q=300, duration_s=600, controller="fixed", controller_params={"cycle_s": 30})
    sim, shown, decided = _trace(scenario)
    for i in range(shown.shape[1]):
        runs = []  # (state, length) of consecutive steps
        for state in shown[:, i]:
            if runs and runs[-1][0] == state:
                runs[-1][1] += 1
            else:
                runs.append([state, 1])
        inner = runs[1:-1]
        assert all(length == 5 for state, length in inner if state == -1), "setup time is 5 s all red"
        assert all(length == 10 for state, length in inner if state >= 0), "green = cycle/2 − setup"
        states = [state for state, _ in inner]
        assert all(b == -1 for a, b in zip(states, states[1:]) if a >= 0), "every change goes through all red"
        # the switch is decided at the first all-red step; no decisions during the rest of the setup
        red = shown[:, i] == -1
        assert not decided[1:, i][red[1:] & red[:-1]].any()
        assert decided[1:, i][red[1:] & ~red[:-1]].all()
        assert decided[shown[:, i] >= 0, i].all()
    assert sim.world.sig.switches.tolist() == [600 // 15 - 1] * shown.shape[1]  # at t = 15, 30, …, 585


def test_requests_refused_during_minimum_green_and_setup():
    sig = make_signals(np.array([0, 0, 1], np.int8), setup_time=5, min_green=5)
    sig.green_time[:] = [4, 5, 9]
    sig.request[:] = [1, 1, 1]  # third already serves 1
    apply_requests(sig.action, sig.setup_left, sig.green_time, sig.request, sig.switches, sig.deciding, sig.timing)
    assert sig.action.tolist() == [0, 1, 1]          # 4 s of green < minimum green: refused
    assert sig.setup_left.tolist() == [0, 5, 0]
    assert sig.switches.tolist() == [0, 1, 0]
    sig.request[:] = [1, 0, 0]
    sig.deciding[:] = [True, False, True]          # in setup time: not deciding
    sig.green_time[:] = [5, 0, 5]
    apply_requests(sig.action, sig.setup_left, sig.green_time, sig.request, sig.switches, sig.deciding, sig.timing)
    assert sig.action.tolist() == [1, 1, 0]
    assert sig.switches.tolist() == [1, 1, 1]
