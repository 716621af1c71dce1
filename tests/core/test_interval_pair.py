"""The interval model of an approach with a left-turn pocket, lane and pocket coupled at the taper
(core/interval_pair.py; the reading ``pocket_queues = coupled``, docs/model.md "Turn pockets").

Rows: 0 the lane's straight and right turns, 1 the approach's left turns (the pocket's first,
then those still on the lane), front first, link coordinates; the taper is cell stop − P.
"""

from __future__ import annotations

import numpy as np
import pytest

from core.config import Scenario
from core.interval import endpoint_clear_time, endpoint_waiting, endpoint_zeros
from core.interval_pair import pair_clear_time, pair_standing, pair_step, pair_zeros, pocket_split
from core.simulation import Simulation

STOP, P = 20, 4
TAPER = STOP - P
NEVER = 1 << 30


def _rows(lane, pocket, v_lane=None, v_pocket=None, width=STOP + 8):
    x = np.zeros((2, width), np.int64)
    v = np.zeros((2, width), np.int64)
    x[0, :len(lane)], x[1, :len(pocket)] = lane, pocket
    v[0, :len(lane)] = v_lane if v_lane is not None else 0
    v[1, :len(pocket)] = v_pocket if v_pocket is not None else 0
    return x, v


def _scratch(width=STOP + 8):
    return np.zeros((2, width), np.int64), np.zeros((2, width), np.int64)


def _random_apart_state(rng):
    """A random approach whose left turns are all in the pocket (nothing couples the rows)."""
    nl, nk = int(rng.integers(0, 10)), int(rng.integers(0, P + 1))
    lane = sorted(rng.choice(STOP, nl, replace=False).tolist(), reverse=True)
    pocket = sorted(rng.choice(np.arange(TAPER, STOP), nk, replace=False).tolist(), reverse=True)
    return _rows(lane, pocket, rng.integers(0, 3, nl), rng.integers(0, 3, nk)), nl, nk


@pytest.mark.parametrize("vmax", [1, 2])
def test_without_a_left_turn_on_the_lane_the_rows_move_apart_exactly(vmax):
    """Where every left turn is in the pocket the coupled model is the apart one: S under any two
    plans, the clear time of the open rows and the waiting count of the red ones are the
    single-row kernels' (core.interval), on random states."""
    rng = np.random.default_rng(7)
    sx, sv = _scratch()
    checked = 0
    for _ in range(400):
        (x0, v0), nl, nk = _random_apart_state(rng)
        assert pocket_split(x0, 1, nk, TAPER) == nk
        g_lane, g_pocket = (int(g) for g in rng.choice([0, 3, 5, NEVER], 2))
        h_lane, h_pocket = (int(h) for h in rng.integers(0, 12, 2))
        apart = endpoint_zeros(x0, v0, 0, nl, vmax, STOP, g_lane, h_lane, sx, sv) + \
            endpoint_zeros(x0, v0, 1, nk, vmax, STOP, g_pocket, h_pocket, sx, sv)
        assert pair_zeros(x0, v0, 0, 1, nl, nk, vmax, STOP, TAPER, g_lane, g_pocket, h_lane, h_pocket, sx, sv) == apart
        open_lane, open_pocket = bool(rng.integers(2)), bool(rng.integers(2))
        green_from = int(rng.choice([0, 5]))
        clear = max(endpoint_clear_time(x0, v0, 0, nl, vmax, STOP, green_from, 120, sx, sv) if open_lane else 0,
                    endpoint_clear_time(x0, v0, 1, nk, vmax, STOP, green_from, 120, sx, sv) if open_pocket else 0)
        assert pair_clear_time(x0, v0, 0, 1, nl, nk, vmax, STOP, TAPER, open_lane, open_pocket, green_from, 120,
                               sx, sv) == clear
        steps = int(rng.integers(0, 40))
        waiting = (0 if open_lane else endpoint_waiting(x0, v0, 0, nl, vmax, STOP, steps, sx, sv)) + \
            (0 if open_pocket else endpoint_waiting(x0, v0, 1, nk, vmax, STOP, steps, sx, sv))
        assert pair_standing(x0, v0, 0, 1, nl, nk, vmax, STOP, TAPER, green_from if open_lane else NEVER,
                             green_from if open_pocket else NEVER, steps, not open_lane, not open_pocket,
                             sx, sv) == waiting
        checked += nl > 0 and nk > 0
    assert checked > 100


def test_a_full_pocket_spills_back_onto_the_lane_in_the_prediction():
    """Pocket full and standing, a left turn waiting on the taper, two through vehicles behind it
    (v_max = 2). With the lane green and the pocket red nobody moves: all five stand at every
    step of a 5 s horizon (30 zero pairs), and the lane is served to nobody (clear time 0: the
    two are held for good); apart, the two through vehicles would drive off at once."""
    pocket = [STOP - 1 - j for j in range(P)]            # 19, 18, 17, 16 = the taper's neighbour
    x0, v0 = _rows([TAPER - 1, TAPER - 2], pocket + [TAPER])
    sx, sv = _scratch()
    nl, nk = 2, P + 1
    assert pocket_split(x0, 1, nk, TAPER) == P       # the fifth is on the lane, on the taper
    assert pair_zeros(x0, v0, 0, 1, nl, nk, 2, STOP, TAPER, 0, NEVER, 5, 5, sx, sv) == (nl + nk) * 6
    assert endpoint_zeros(x0, v0, 0, nl, 2, STOP, 0, 5, sx, sv) == 1  # apart: only the second waits, once
    assert pair_clear_time(x0, v0, 0, 1, nl, nk, 2, STOP, TAPER, True, False, 0, 120, sx, sv) == 0
    # the pocket green too: it discharges, the waiting left turn moves in, and the lane follows
    both = pair_clear_time(x0, v0, 0, 1, nl, nk, 2, STOP, TAPER, True, True, 0, 120, sx, sv)
    lane_alone = endpoint_clear_time(x0, v0, 0, nl, 2, STOP, 0, 120, sx, sv)
    assert lane_alone < both < 120


def test_the_worked_discharge_of_a_spilled_back_approach():
    """The state above, stop = 10, a 2-cell pocket (taper 8), both lines green from t = 0, by hand:
    t = 0 the pocket's front leaves (the second, the left turn on the taper and both through
    vehicles stand: 4); t = 1 the pocket's second moves and the left turn moves in at the end of
    the update (it, and the through vehicles behind it, stood: 3); t = 2 the first through
    vehicle drives off, the pocket's new last and the second through vehicle stand (2); from
    t = 3 everyone moves. S = 9 over t = 0 … 5."""
    x = np.zeros((2, 8), np.int64)
    v = np.zeros((2, 8), np.int64)
    x[0, :2], x[1, :3] = [7, 6], [9, 8, 8]
    zeros, kp = [], 2
    for _ in range(6):
        zl, zk, kp = pair_step(x, v, 0, 2, 1, 3, kp, 2, 10, 8, False, False)
        zeros.append(zl + zk)
    assert zeros == [4, 3, 2, 0, 0, 0]
    sx, sv = np.zeros((2, 8), np.int64), np.zeros((2, 8), np.int64)
    x0 = np.zeros((2, 8), np.int64)
    x0[0, :2], x0[1, :3] = [7, 6], [9, 8, 8]
    assert pair_zeros(x0, np.zeros_like(x0), 0, 1, 2, 3, 2, 10, 8, 0, 0, 5, 5, sx, sv) == 9


def test_a_left_turn_moves_into_a_free_pocket_and_the_lane_passes_it():
    """A left turn two cells before the taper, a through vehicle right behind it, the pocket
    empty and red, the lane green: the left turn drives to the taper, moves into the pocket and
    stops at its line; the through vehicle follows it to the taper, then passes it on the lane."""
    x, v = _rows([TAPER - 3], [TAPER - 2], [1], [1])
    kp = 0
    for _ in range(12):
        kp = pair_step(x, v, 0, 1, 1, 1, kp, 2, STOP, TAPER, False, True)[2]
        assert kp == 0 or x[1, 0] >= TAPER
        if kp == 0:
            assert x[0, 0] < x[1, 0] <= TAPER  # behind it while it is on the lane
    assert kp == 1 and x[1, 0] == STOP - 1          # in the pocket, at its line
    assert x[0, 0] >= STOP                          # the through vehicle is across its own line


def test_a_left_turn_ahead_in_the_same_cell_is_the_leader():
    """An RVD estimate may put a lane left turn and a through vehicle in one cell (two rows
    estimated apart): the left turn counts as the one ahead, and the through vehicle waits."""
    x, v = _rows([TAPER - 5], [TAPER - 5], [0], [0])
    zl, zk, kp = pair_step(x, v, 0, 1, 1, 1, 0, 2, STOP, TAPER, False, True)
    assert (zl, zk, kp) == (1, 0, 0) and x[1, 0] == TAPER - 4 and x[0, 0] == TAPER - 5


def _spilled_back_agent(controller, pocket_queues, P=4):
    """One intersection, protected-lefts, NS green (its minimum green over): the north pocket full
    and standing, a left turn waiting on its taper, three through vehicles standing behind it."""
    sim = Simulation(Scenario(grid=(1, 1), q=0, controller=controller, stages="protected-lefts", turn_left=0.2,
                              pocket_cells=P, detection="vsn", duration_s=60, record_decisions=True,
                              controller_params={"pocket_queues": pocket_queues}))
    net = sim.network.arrays
    pocket, lane, stop = int(net.appr_pocket[0]), int(net.appr_lane[0]), int(net.appr_stop[0])
    for pos in range(P - 1, -1, -1):
        sim.place_vehicle(pocket, pos, vel=0)
    sim.place_vehicle(lane, stop - P, vel=0, turn="left")
    for k in range(1, 4):
        sim.place_vehicle(lane, stop - P - k, vel=0, turn="straight")
    sim.step(1)
    rec = sim.decisions(0)
    assert rec["current"][0, 0] == 0  # NS
    return {n: (float(rec[f"cost_lo_{n}"][0, 0]), float(rec[f"cost_hi_{n}"][0, 0]), float(rec[f"window_{n}"][0, 0]))
            for n in sim.network.action_names}, rec


def test_an_agent_predicts_the_spill_back_it_sees():
    """SOC_2 through its decision record: coupled, keeping NS costs every vehicle of the approach
    standing for its stream's whole horizon (the pocket's five for τ + min green = 10 s, the
    three held through vehicles for the 5 s minimum green: 5 × 11 + 3 × 6 = 73 zero pairs),
    apart less, as if the through vehicles drove off; either way NS-left is chosen."""
    coupled, rec = _spilled_back_agent("soc2", "coupled")
    apart, _ = _spilled_back_agent("soc2", "apart")
    assert coupled["NS"][:2] == (73.0, 73.0)
    assert apart["NS"][1] < coupled["NS"][0]
    assert rec["chosen"][0, 0] == 1


def test_socm_serves_nobody_the_spill_back_holds():
    """SOC_M's G of keeping NS counts only the vehicles NS can serve: none (the three through
    vehicles are held for good behind the left turn on the taper), so G = 1 s and eq. 12 gives
    N (τ_α + G) = 5 × 1 (the five left turns wait); apart, G is the three's clear time."""
    coupled, _ = _spilled_back_agent("socm", "coupled")
    apart, _ = _spilled_back_agent("socm", "apart")
    assert coupled["NS"][:2] == (5.0, 5.0)
    assert apart["NS"][0] > coupled["NS"][1]
