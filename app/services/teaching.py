"""The Teaching page's worked examples: Fig. 1's endpoint steps and Algorithm 2's traces."""

from __future__ import annotations






def _fig1_steps(cells: list[int], stop_cell: int, horizon: int, vmax: int, v_start: int) -> list[dict]:
    """One endpoint of a red approach stepped by the core kernel (:func:`core.interval.endpoint_step`):
    per update t = 0 … horizon the cells x(t) the vehicles stand in, the velocities v(t) the rule
    gives them there (eqs. 1–2), the vehicles at v = 0 and the running count S (eqs. 5–6)."""
    import numpy as np

    from core.interval import endpoint_step

    order = sorted(cells, reverse=True)             # front first, as the kernel wants
    n = len(order)
    x = np.array([order], np.int64)
    v = np.minimum(np.full((1, n), v_start, np.int64), vmax)
    steps, total = [], 0
    for t in range(horizon + 1):
        before = [int(c) for c in x[0]]
        zeros = int(endpoint_step(x, v, 0, n, vmax, stop_cell, True))
        total += zeros
        steps.append({"t": t, "cells": before, "velocity": [int(c) for c in v[0]], "next_cells": [int(c) for c in x[0]],
                      "zeros": zeros, "total": total})
    return steps


def _algorithm2_trace(lo, hi, current: int) -> list[dict]:
    """Algorithm 2's comparisons in its own order (:func:`core.interval.algorithm2`), each with its
    outcome from the core predicates: first every other action against the current one (is it
    certainly cheaper?), then, once one is, the remaining ones against it (possibly cheaper?)."""
    from core.interval import algorithm2, certainly_less, possibly_less

    m = len(lo)
    best, a, trace = current, 0, []
    while a < m and best == current:
        if a != current:
            certain = bool(certainly_less(lo[a], hi[a], lo[current], hi[current]))
            trace.append({"kind": "certainly", "action": a + 1, "against": current + 1, "result": certain,
                          "possibly": bool(possibly_less(lo[a], hi[a], lo[current], hi[current]))})
            if certain:
                best = a
        a += 1
    while a < m:
        possible = bool(possibly_less(lo[a], hi[a], lo[best], hi[best]))
        trace.append({"kind": "possibly", "action": a + 1, "against": best + 1, "result": possible})
        if possible:
            best = a
        a += 1
    if best != int(algorithm2(lo, hi, current)):   # the trace walks the kernel's own loop
        raise AssertionError("teaching trace disagrees with core.interval.algorithm2")
    return trace


def teaching() -> dict:
    """The guided example's numbers, computed by the model itself (never hardcoded in the page).

    Fig. 1: one red approach, stop line in cell 11, horizon 6 s, V_max = [1, 2]; two
    arrangements of three vehicles. Fig. 2: Algorithm 2 with three actions, action 1 current.
    """
    import numpy as np

    from core.interval import algorithm2, certainly_less, choice_is_certain, lane_cost, possibly_less

    from core.interval import VMAX_INTERVAL

    fig1 = []
    for label, cells in (("a", [1, 3, 10]), ("b", [0, 4, 8])):
        lo, hi = lane_cost(cells, stop_cell=11, horizon=6)
        # the same numbers step by step: each endpoint velocity (V_max = 1, 2) advanced by the kernel
        endpoints = [{"vmax": vm, "steps": _fig1_steps(cells, 11, 6, vm, VMAX_INTERVAL[1])} for vm in VMAX_INTERVAL]
        if sorted(e["steps"][-1]["total"] for e in endpoints) != [int(lo), int(hi)]:
            raise AssertionError("teaching steps disagree with core.interval.lane_cost")
        fig1.append({"label": label, "cells": cells, "stop_cell": 11, "horizon": 6, "vmax": list(VMAX_INTERVAL),
                     "cost": [int(lo), int(hi)], "endpoints": endpoints})
    fig2 = []
    for label, costs in (("a", [[10, 20], [8, 15], [15, 25]]), ("b", [[20, 30], [14, 22], [12, 18]])):
        lo = np.array([c[0] for c in costs], np.float64)
        hi = np.array([c[1] for c in costs], np.float64)
        chosen = int(algorithm2(lo, hi, 0))
        relations = []
        for a in range(1, len(costs)):
            relations.append({"action": a + 1,
                              "certainly_below_current": bool(certainly_less(lo[a], hi[a], lo[0], hi[0])),
                              "possibly_below_current": bool(possibly_less(lo[a], hi[a], lo[0], hi[0]))})
        extra = {}
        if chosen not in (0,):
            others = [b for b in range(len(costs)) if b not in (0, chosen)]
            extra["possibly_below"] = [b + 1 for b in others
                                       if possibly_less(lo[chosen], hi[chosen], lo[b], hi[b])]
        fig2.append({"label": label, "current": 1, "costs": costs, "chosen": chosen + 1,
                     "certain": bool(choice_is_certain(lo, hi, chosen)), "relations": relations,
                     "trace": _algorithm2_trace(lo, hi, 0), **extra})
    return {"fig1": fig1, "fig2": fig2}
