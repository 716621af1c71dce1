"""Measures (SPEC §6), gathered by their own collector, apart from the update rules.

The kernels only accumulate: :func:`record_exit` when a vehicle leaves, :func:`record_step`
once per step (vehicle-steps, the per-minute series). :func:`summarize` turns the
accumulators plus the vehicles still in the network or in entry queues into the result.

Delay of a vehicle = time in the system − free-flow travel time of the distance concerned
at its class's mean free-flow speed (v_max − p: 1.8 and 1.2 cells/s). A completed vehicle
counts its whole route; a vehicle still in the network at the end counts the delay accrued
so far (elapsed time − free-flow time of the cells it covered), one still in an entry queue
its whole waiting time. Average delay per vehicle = total delay / vehicles generated, so a
controller that jams the network is not rewarded by leaving vehicles out.

Gridlock is measured, never silent (SPEC §5): ``gridlock_s`` is the first second after which
no vehicle moved for :data:`GRIDLOCK_WINDOW_S` seconds while vehicles were in the network
(:func:`record_stillness`), None if that never happened.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np

from core.demand import CLASS_NAMES
from core.jit import inline_kernel, kernel

SERIES_COLUMNS = (
    "t_s",                    # end of the minute
    "vehicles_in_network",
    "vehicles_in_entry_queues",
    "vehicles_generated",     # cumulative
    "vehicles_completed",     # cumulative
    "mean_speed_cells_s",     # over the vehicle-steps of the minute
    "stopped_share",          # share of the minute's vehicle-steps at v = 0
    "avg_delay_completed_s",  # of the vehicles that left during the minute (NaN if none)
    "halted_vehicles",        # vehicles at v = 0 at the end of the minute
    "switches",               # cumulative, all intersections
)

GRIDLOCK_WINDOW_S = 300  # seconds without any movement, vehicles in the network: a gridlock

MetricArrays = namedtuple(
    "MetricArrays",
    [
        "generated",     # [class]
        "completed",     # [class]
        "delay_done",    # [class] summed delay of completed vehicles, s
        "stopped_done",  # [class] summed stopped time of completed vehicles, s
        "travel_done",   # [class] summed travel time of completed vehicles, s
        "veh_steps",     # [1] vehicle updates performed
        "minute_acc",    # [5] speed sum, vehicle-steps, stopped vehicle-steps, exits, exit delay sum
        "series",        # [minute, len(SERIES_COLUMNS)]
        "not_generated",  # [class] arrivals dropped at a blocked entry (Scenario.entry = "drop")
        "still",         # [2] first second of the current stretch without movement (-1: moving), gridlock_s (-1: none)
    ],
)


def make_metrics(duration_s: int) -> MetricArrays:
    return MetricArrays(
        generated=np.zeros(2, np.int64),
        completed=np.zeros(2, np.int64),
        delay_done=np.zeros(2),
        stopped_done=np.zeros(2),
        travel_done=np.zeros(2),
        veh_steps=np.zeros(1, np.int64),
        minute_acc=np.zeros(5),
        series=np.full((duration_s // 60, len(SERIES_COLUMNS)), np.nan),
        not_generated=np.zeros(2, np.int64),
        still=np.full(2, -1, np.int64),
    )


@inline_kernel
def record_exit(met, ff_speed, cls, travel_s, stopped_s, route_cells):
    """A vehicle of class ``cls`` left after ``travel_s`` seconds on a route of ``route_cells``."""
    delay = travel_s - route_cells / ff_speed[cls]
    met.completed[cls] += 1
    met.delay_done[cls] += delay
    met.stopped_done[cls] += stopped_s
    met.travel_done[cls] += travel_s
    met.minute_acc[3] += 1.0
    met.minute_acc[4] += delay


@kernel
def record_step(t, n_updated, n_veh, speed_sum, halted, minute_acc, series, veh_steps, generated,
                completed, q_count, switches):
    """End of step ``t``: ``n_updated`` vehicles were updated, ``n_veh`` are in the network now.
    Counts vehicle-steps; closes a minute of the series."""
    veh_steps[0] += n_updated
    acc = minute_acc
    acc[0] += speed_sum
    acc[1] += n_updated
    acc[2] += halted
    if (t + 1) % 60 == 0 and (t + 1) // 60 <= series.shape[0]:
        row = series[(t + 1) // 60 - 1]
        row[0] = t + 1
        row[1] = n_veh
        row[2] = q_count.sum()
        row[3] = generated.sum()
        row[4] = completed.sum()
        row[5] = acc[0] / acc[1] if acc[1] > 0 else np.nan
        row[6] = acc[2] / acc[1] if acc[1] > 0 else np.nan
        row[7] = acc[4] / acc[3] if acc[3] > 0 else np.nan
        row[8] = halted
        row[9] = switches.sum()
        acc[:] = 0.0


@kernel
def record_stillness(t, n_updated, speed_sum, still):
    """End of step ``t``: a step in which vehicles were in the network and none moved (every
    velocity 0) extends the current still stretch; any movement, or an empty network, ends
    it. The first stretch to last :data:`GRIDLOCK_WINDOW_S` seconds sets gridlock_s to its
    first second (``still[1]``)."""
    if n_updated > 0 and speed_sum == 0:
        if still[0] < 0:
            still[0] = t
        if still[1] < 0 and t - still[0] + 1 >= GRIDLOCK_WINDOW_S:
            still[1] = still[0]
    else:
        still[0] = -1


def lane_queue_mask(head: np.ndarray, count: np.ndarray, cap: int) -> np.ndarray:
    """[lane, ring] mask of the ring-buffer entries that hold a vehicle."""
    offset = (np.arange(cap)[None, :] - head[:, None]) % cap
    return offset < count[:, None]


def _mean(total: float, n: int):
    return float(total) / n if n > 0 else None


def summarize(tr, env, met, sig, dec, t_now: int, n_intersections: int) -> dict:
    """The measures of SPEC §6 at time ``t_now``, overall and per class."""
    n = int(tr.n_veh[0])
    in_net = lane_queue_mask(tr.lane_head, tr.lane_count, tr.lv_pos.shape[1])
    cls_net = tr.lv_cls[in_net].astype(np.int64)
    accrued_net = (t_now - tr.lv_gen[in_net]) - (tr.lv_pos[in_net] - tr.lv_origin[in_net]) / env.ff_speed[cls_net]
    stopped_net = tr.lv_stopped[in_net]

    cap = tr.q_gen.shape[1]
    q_cls, q_elapsed = [], []
    for e in range(tr.q_count.shape[0]):
        idx = (tr.q_head[e] + np.arange(tr.q_count[e])) % cap
        q_cls.append(tr.q_cls[e, idx])
        q_elapsed.append(t_now - tr.q_gen[e, idx])
    q_cls = np.concatenate(q_cls).astype(np.int64) if q_cls else np.zeros(0, np.int64)
    q_elapsed = np.concatenate(q_elapsed) if q_elapsed else np.zeros(0)

    hours = t_now / 3600.0
    by_class = {}
    for c, name in enumerate(CLASS_NAMES):
        gen = int(met.generated[c])
        done = int(met.completed[c])
        in_net = cls_net == c
        in_q = q_cls == c
        delay_total = met.delay_done[c] + accrued_net[in_net].sum() + q_elapsed[in_q].sum()
        stopped_total = met.stopped_done[c] + stopped_net[in_net].sum() + q_elapsed[in_q].sum()
        by_class[name] = {
            "vehicles_generated": gen,
            "vehicles_not_generated": int(met.not_generated[c]),
            "vehicles_completed": done,
            "vehicles_in_network": int(in_net.sum()),
            "vehicles_in_entry_queues": int(in_q.sum()),
            "avg_delay_s": _mean(delay_total, gen),
            "avg_stopped_s": _mean(stopped_total, gen),
            "avg_travel_time_s": _mean(met.travel_done[c], done),
            "avg_delay_completed_s": _mean(met.delay_done[c], done),
            "throughput_veh_h": done / hours if hours > 0 else None,
            "_delay_total": float(delay_total),
            "_stopped_total": float(stopped_total),
        }

    gen = int(met.generated.sum())
    done = int(met.completed.sum())
    decisions = int(dec.n_decisions.sum())
    out = {
        "avg_delay_s": _mean(sum(b["_delay_total"] for b in by_class.values()), gen),
        "avg_stopped_s": _mean(sum(b["_stopped_total"] for b in by_class.values()), gen),
        "avg_travel_time_s": _mean(met.travel_done.sum(), done),
        "avg_delay_completed_s": _mean(met.delay_done.sum(), done),
        "vehicles_generated": gen,
        "vehicles_not_generated": int(met.not_generated.sum()),
        "vehicles_completed": done,
        "vehicles_in_network": n,
        "vehicles_in_entry_queues": int(tr.q_count.sum()),
        "throughput_veh_h": done / hours if hours > 0 else None,
        "switches_per_intersection_h": (float(sig.switches.sum()) / (n_intersections * hours)
                                        if n_intersections > 0 and hours > 0 else None),
        "setup_share": (float(sig.setup_steps.sum()) / (n_intersections * t_now)
                        if n_intersections > 0 and t_now > 0 else None),
        "gridlock_s": int(met.still[1]) if met.still[1] >= 0 else None,
        "decisions": decisions,
        "uncertain_decision_share": _mean(dec.n_uncertain.sum(), decisions),
        "vehicle_updates": int(met.veh_steps[0]),
        "simulated_s": int(t_now),
    }
    for b in by_class.values():
        del b["_delay_total"], b["_stopped_total"]
    out["by_class"] = by_class
    return out
