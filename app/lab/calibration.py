"""The saturation-flow experiment: what one lane discharges from a standing queue under a
permanent green, measured from the CA (the constant it gives lives in :mod:`core.calibration`).

The SOC controller needs the *saturation flow* s: vehicles per second that one lane discharges
through an intersection under a permanent green while it is fed by a standing queue.
:func:`measure_saturation_flow` measures it from the CA (``python -m app.lab.calibration``
reproduces the measured values quoted here and in ``docs/model.md``). Procedure, per seed:

1. A 1 × 1 grid with ``link_cells`` = 1000 (the largest allowed) and q = 3600 veh/h, i.e. an
   arrival every second at every entry, so entry queues never empty.
2. Permanent NS green: the scenario is the ``fixed`` plan with its largest valid cycle (600 s),
   whose cycle is then lengthened in the controller's state to twice the run length (its equal
   greens, :func:`core.controllers.fixed.equal_program`), so that
   the plan requests NS for the whole run (``cycle_s`` is capped at 600 s for users; the cap
   has no physical meaning here). The run checks that the signal never switched.
3. A standing queue: before the first step, both NS incoming links (north approach =
   southbound lane, south approach = northbound lane) are filled bumper to bumper with
   stopped vehicles, 1000 per link, classes drawn with P(slow) = f from
   ``numpy.random.default_rng(seed)`` (the same draws for every f: common random numbers).
4. Every second, the vehicles that crossed each NS stop line into the box are counted
   (vehicles past the stop line that were not past it a second before). After ``warmup_s``
   (start-up of the queue front) the count over ``duration_s`` seconds, divided by
   ``duration_s``, is the lane's discharge; a seed's value is the mean of the two NS lanes.
   WE stays red; its vehicles never enter the box, so the two NS lanes do not interact.
5. The queue check, every second of the measured window and for both lanes: the incoming
   link must still hold a standing queue, i.e. a block of at least ``MIN_JAM_CELLS`` = 100
   consecutive cells in which every 20-cell window is at least 80 % occupied (a jam; the
   discharge region between the queue's front and the stop line is about half full or less). If the
   queue has dissolved anywhere in the window, the measurement is refused (RuntimeError):
   what crosses the stop line would no longer come out of a queue.

What the check shows (reported, not tuned): under a permanent green the queue does *not* stay
at the stop line. Its front dissolves like an open-road jam front and recedes upstream
(≈ 0.8 cells/s for fast, ≈ 0.2 cells/s for slow vehicles), and the cell before the stop line
is occupied only 51 % (f = 0) to 18 % (f = 1) of the seconds, its vehicle halted 22 % to 8 %.
The stop line, green with a free box exit, does not restrict the flow below the outflow of a
jam, so s is the jam outflow through the box. A 1000-cell queue lasts ≈ 1200 s for fast
vehicles (longer for slow ones), hence the defaults warm-up 60 s and window 900 s.
"""

from __future__ import annotations

import math
from typing import Iterable

import numpy as np

from core.calibration import SOC_SATURATION_FLOW_VEH_S
from core.config import Scenario
from core.controllers.fixed import equal_program
from core.simulation import Simulation
from core.stats import t_interval

LINK_CELLS = 1000        # incoming link length, cells: the standing queue it holds lasts the window
JAM_WINDOW_CELLS = 20    # a "jam" cell: the 20-cell window starting there is >= 80 % occupied
JAM_DENSITY = 0.8
MIN_JAM_CELLS = 100      # the standing queue must span at least this many consecutive jam cells

def saturation_scenario(slow_fraction: float, seed: int, total_s: int) -> Scenario:
    """The validated scenario of one calibration run (its plan is lengthened afterwards)."""
    return Scenario(grid=(1, 1), link_cells=LINK_CELLS, controller="fixed",
                    controller_params={"cycle_s": 600}, q=3600.0, slow_fraction=float(slow_fraction),
                    duration_s=int(total_s), seed=int(seed))


def _ns_approaches(sim: Simulation) -> list[tuple[int, int]]:
    """(lane, stop index) of the north (southbound) and south (northbound) approach."""
    net = sim.network.arrays
    out = []
    for d in (0, 1):  # travel directions southbound, northbound: the NS approaches
        a = int(net.int_appr[0, d])
        assert net.appr_axis[a] == 0
        out.append((int(net.appr_lane[a]), int(net.appr_stop[a])))
    return out


def _longest_jam(occupied: np.ndarray) -> tuple[int, int]:
    """Length of the longest block of jam cells and the index just past its downstream end."""
    k = JAM_WINDOW_CELLS
    cum = np.concatenate(([0], np.cumsum(occupied)))
    jam = cum[k:] - cum[:-k] >= math.ceil(JAM_DENSITY * k)  # window starting at each cell
    if not jam.any():
        return 0, 0
    edges = np.diff(np.concatenate(([0], jam.astype(np.int8), [0])))
    starts, ends = np.nonzero(edges == 1)[0], np.nonzero(edges == -1)[0]
    j = int(np.argmax(ends - starts))
    return int(ends[j] - starts[j]), int(ends[j]) + k - 1


def discharge_one_seed(slow_fraction: float, seed: int, duration_s: int = 900, warmup_s: int = 60) -> dict:
    """One calibration run (module docstring, steps 1–5): discharge per NS lane and the checks."""
    total = warmup_s + duration_s
    sim = Simulation(saturation_scenario(slow_fraction, seed, total))
    state = sim.controller.state   # NS requested for the whole run (step 2): equal greens of a cycle of 2 × total
    state.cycle[0] = 2 * total
    state.order[0, :2], state.end[0, :2] = equal_program(2 * total, 2)
    approaches = _ns_approaches(sim)

    draws = np.random.default_rng(seed).random((len(approaches), LINK_CELLS))
    for k, (lane, stop) in enumerate(approaches):  # step 3, front vehicle first
        for pos in range(stop - 1, -1, -1):
            sim.place_vehicle(lane, pos, cls=int(draws[k, pos] < slow_fraction), vel=0)

    n = len(approaches)
    crossed = np.zeros(n, np.int64)
    prev_past = [np.zeros(0, np.int64) for _ in range(n)]
    min_jam = np.full(n, np.iinfo(np.int64).max)
    front_gap = np.zeros(n, np.int64)       # cells from the queue's front to the stop line, at the end
    line_occupied = np.zeros(n, np.int64)   # seconds with a vehicle in the cell before the stop line
    line_halted = np.zeros(n, np.int64)     # ... and that vehicle at v = 0
    while sim.t < total:
        sim.step(1)
        measuring = sim.t > warmup_s
        v = sim.vehicles()
        for k, (lane, stop) in enumerate(approaches):
            m = v["lane"] == lane
            pos, serial, vel = v["pos"][m], v["serial"][m], v["vel"][m]
            past = serial[pos >= stop]  # a prefix: vehicles are listed front to back
            if measuring:
                # new arrivals past the line = now past − (before past − the one that may have left:
                # only the front vehicle can leave in a step, and the exit link takes minutes)
                prev = prev_past[k]
                left = int(len(prev) > 0 and (len(past) == 0 or past[0] != prev[0]))
                crossed[k] += len(past) - (len(prev) - left)
                upstream = pos < stop
                occupied = np.zeros(stop, np.bool_)
                occupied[pos[upstream]] = True
                jam_len, jam_end = _longest_jam(occupied)
                min_jam[k] = min(min_jam[k], jam_len)
                front_gap[k] = stop - jam_end
                at_line = pos == stop - 1
                if at_line.any():
                    line_occupied[k] += 1
                    line_halted[k] += int(vel[at_line][0] == 0)
            prev_past[k] = past

    if sim.world.sig.switches.sum() != 0:
        raise RuntimeError("calibration: the signal switched; NS was not green for the whole run")
    if min_jam.min() < MIN_JAM_CELLS:
        raise RuntimeError(
            f"calibration: the standing queue dissolved (longest jam {int(min_jam.min())} < {MIN_JAM_CELLS} "
            f"cells) at f = {slow_fraction}, seed {seed}; shorten duration_s or warmup_s")
    return {
        "veh_per_s_per_lane": (crossed / duration_s).tolist(),
        "veh_per_s": float(crossed.mean() / duration_s),
        "min_jam_cells": min_jam.tolist(),
        "jam_front_to_stop_line_cells_at_end": front_gap.tolist(),
        "stop_line_cell_occupied_share": (line_occupied / duration_s).tolist(),
        "stop_line_vehicle_halted_share": (line_halted / duration_s).tolist(),
    }


def mean_ci95(values: Iterable[float]) -> tuple[float, float]:
    """Mean and 95 % confidence half-width (Student's t) of independent values."""
    x = np.asarray(list(values), float)
    if len(x) < 2:
        return float(x.mean()) if len(x) else math.nan, math.nan
    ci = t_interval(x)
    return ci["mean"], ci["half_width"]


def measure_saturation_flow(slow_fraction: float, seeds: Iterable[int] = range(1, 11),
                            duration_s: int = 900, warmup_s: int = 60) -> dict:
    """Saturation flow (veh/s per lane) at slow share ``slow_fraction``, averaged over seeds.

    Procedure and checks: module docstring. ``ci95`` is the half-width of the 95 % confidence
    interval of the mean over seeds (Student's t); ``per_seed`` holds each seed's value and
    ``queue_check`` what the standing-queue check saw (worst case over seeds and lanes).
    """
    if not 0.0 <= slow_fraction <= 1.0:
        raise ValueError(f"slow_fraction: must be between 0 and 1 (got {slow_fraction!r})")
    if duration_s < 1 or warmup_s < 0:
        raise ValueError("duration_s must be >= 1 and warmup_s >= 0")
    seeds = list(seeds)
    runs = [discharge_one_seed(slow_fraction, s, duration_s, warmup_s) for s in seeds]
    mean, ci = mean_ci95(r["veh_per_s"] for r in runs)
    return {
        "veh_per_s": mean,
        "ci95": ci,
        "n_seeds": len(seeds),
        "slow_fraction": float(slow_fraction),
        "veh_per_h": mean * 3600.0,
        "per_seed": [r["veh_per_s"] for r in runs],
        "duration_s": duration_s,
        "warmup_s": warmup_s,
        "queue_check": {
            "min_jam_cells": min(min(r["min_jam_cells"]) for r in runs),
            "required_jam_cells": MIN_JAM_CELLS,
            "max_jam_front_to_stop_line_cells_at_end": max(max(r["jam_front_to_stop_line_cells_at_end"])
                                                           for r in runs),
            "stop_line_cell_occupied_share": float(np.mean([r["stop_line_cell_occupied_share"] for r in runs])),
            "stop_line_vehicle_halted_share": float(np.mean([r["stop_line_vehicle_halted_share"] for r in runs])),
        },
    }


def main() -> None:
    import time

    t0 = time.perf_counter()
    results = {}
    print("saturation flow per lane: 1x1 grid, permanent NS green, 1000-vehicle standing queue, "
          "q = 3600 veh/h, seeds 1-10, warm-up 60 s, window 900 s")
    for f in (0.0, 0.2, 0.5, 1.0):
        r = measure_saturation_flow(f)
        results[f] = r
        qc = r["queue_check"]
        print(f"  f = {f:<4} {r['veh_per_s']:.4f} veh/s ± {r['ci95']:.4f} (95 % CI, {r['n_seeds']} seeds) "
              f"= {r['veh_per_h']:.0f} veh/h | queue: min jam {qc['min_jam_cells']} cells "
              f"(need {qc['required_jam_cells']}), front up to {qc['max_jam_front_to_stop_line_cells_at_end']} "
              f"cells upstream at the end; cell before the stop line occupied "
              f"{qc['stop_line_cell_occupied_share']:.0%}, halted {qc['stop_line_vehicle_halted_share']:.0%}")
    fast, slow = results[0.0], results[1.0]
    mean = (fast["veh_per_s"] + slow["veh_per_s"]) / 2
    ci = math.hypot(fast["ci95"], slow["ci95"]) / 2
    print(f"SOC saturation flow = (f=0 + f=1) / 2 = {mean:.4f} veh/s ± {ci:.4f} = {mean * 3600:.0f} veh/h "
          f"(module constant SOC_SATURATION_FLOW_VEH_S = {SOC_SATURATION_FLOW_VEH_S})")
    print(f"({time.perf_counter() - t0:.1f} s)")


if __name__ == "__main__":
    main()
