"""The stochastic cellular automaton (SPEC §1; Nagel–Schreckenberg as in BBSS).

Vehicles are stored per lane, in driving order: each lane is a FIFO ring buffer whose head
is its front-most vehicle (routes are straight and nobody overtakes, so a vehicle keeps its
place in its lane's queue from entry to exit). Vehicle ``(lane, m)`` is the m-th from the
front. The global occupancy array ``occ[cell]`` holds the lane of the vehicle in each cell
(-1 if empty); box cells are shared by two lanes, so one array serves every lane.

Rules, in the order of one step:

* stop lines (:func:`stopline_open`): closed while the approach is red or in setup time,
  while the first cell after the box is occupied ("don't block the box"), and while the box
  holds a vehicle of the crossing stream; a vehicle already inside the box always continues;
* velocity (:func:`nasch_velocity`): accelerate, brake to the gap (:func:`gap_ahead`),
  randomize with the class's braking probability; then move. A vehicle that moves past
  the last cell of its lane leaves the network.

The update is parallel (every velocity from the state at the start of the step). It is done
in one pass per lane, from the back of the queue to the front: when a vehicle is updated,
its leader has not moved yet, so the gap is measured to the leader's position at the start
of the step, exactly as in a two-stage parallel update. Lanes interact only at boxes, and
only through the stop-line states, which are fixed before any vehicle moves: a vehicle
crosses a stop line only if no crossing vehicle is in the box, so two lanes never compete
for a box cell within a step and the order of lanes does not matter either.
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import prange

from core.demand import vehicle_serial
from core.jit import inline_kernel, kernel, nonneg, parallel_kernel
from core.metrics import record_exit
from core.rng import draw53
from core.signals import is_green

Traffic = namedtuple(
    "Traffic",
    [
        "occ",          # [cell] lane of the vehicle in the cell, or -1
        "lane_head",    # [lane] ring index of the front-most vehicle
        "lane_count",   # [lane] vehicles on the lane
        "lv_pos",       # [lane, ring] cell index along the lane
        "lv_vel",       # [lane, ring] cells/step
        "lv_cls",       # [lane, ring] 0 fast, 1 slow
        "lv_gen",       # [lane, ring] second the vehicle was generated
        "lv_stopped",   # [lane, ring] seconds at v = 0 so far, entry queue included
        "lv_serial",    # [lane, ring] identity for the braking stream (core.demand.vehicle_serial)
        "n_veh",        # [1] vehicles in the network
        "q_gen",        # [entry, cap] entry queue ring buffers: generation second
        "q_cls",        # [entry, cap] class
        "q_head",       # [entry]
        "q_count",      # [entry]
        "link_count",   # [link] vehicles on each link (box cells belong to no link)
        "appr_open",    # [approach] stop line open this step (stopline_open)
        "clock",        # [1] seconds simulated so far = index of the next step
        "lane_exit",    # [lane, 6] scratch of advance_vehicles, this step's per lane: 1 if a vehicle
                        #   left, its class, travel time, stopped time; velocity sum; halted count
    ],
)

Env = namedtuple(
    "Env",
    [
        "keys",           # [3] uint64 stream keys: arrival, class, braking
        "demand_prob",    # [entry] arrival probability per second (q / 3600)
        "slow_fraction",  # [1] f
        "cls_vmax",       # [class] v_max
        "cls_p53",        # [class] braking probability p as a threshold on draw53 (rng.threshold53(p))
        "ff_speed",       # [class] mean free-flow speed v_max - p (1.8 and 1.2 cells/s)
        "entry_drop",     # [1] 1: an arrival at a blocked entry is not generated (Scenario.entry = "drop")
        "threads",        # [1] threads the step may use (Simulation(threads=…)); > 1: lanes move side by side
    ],
)


def make_traffic(n_cells: int, lane_len: np.ndarray, n_entries: int, n_links: int, n_approaches: int,
                 queue_cap: int = 64) -> Traffic:
    n_lanes, cap = len(lane_len), int(lane_len.max(initial=1))
    return Traffic(
        occ=np.full(n_cells, -1, np.int32),
        lane_head=np.zeros(n_lanes, np.int64),
        lane_count=np.zeros(n_lanes, np.int64),
        lv_pos=np.zeros((n_lanes, cap), np.int64),
        lv_vel=np.zeros((n_lanes, cap), np.int64),
        lv_cls=np.zeros((n_lanes, cap), np.int8),
        lv_gen=np.zeros((n_lanes, cap), np.int64),
        lv_stopped=np.zeros((n_lanes, cap), np.int64),
        lv_serial=np.zeros((n_lanes, cap), np.int64),
        n_veh=np.zeros(1, np.int64),
        q_gen=np.zeros((n_entries, queue_cap), np.int64),
        q_cls=np.zeros((n_entries, queue_cap), np.int8),
        q_head=np.zeros(n_entries, np.int64),
        q_count=np.zeros(n_entries, np.int64),
        link_count=np.zeros(n_links, np.int64),
        appr_open=np.zeros(n_approaches, np.bool_),
        clock=np.zeros(1, np.int64),
        lane_exit=np.zeros((n_lanes, 6), np.int64),
    )


@inline_kernel
def nasch_velocity(v, gap, vmax, p53, brake_key, serial, t):
    """Nagel–Schreckenberg: v <- min(v+1, vmax); v <- min(v, gap); v <- max(v-1, 0) with
    probability p. The braking draw ``uniform(brake_key, serial, t) < p`` is made only when it
    can matter (v > 0): draws are counter-based, so skipping one changes no other. It is
    tested in integers, ``draw53(…) < p53`` with p53 = ``rng.threshold53(p)``: the same
    comparison, exactly, without the conversion to a double."""
    v = min(v + 1, vmax)
    v = min(v, gap)
    brake = draw53(brake_key, serial, t) < p53
    return v - np.int64(brake and v > 0)


@inline_kernel
def gap_ahead(lane_stop, lane_stop_ahead, lane, appr_open, pos, leader_gap, look):
    """Free cells ahead of the vehicle at ``pos``, counted up to ``look``.

    ``leader_gap`` is the number of free cells up to the vehicle ahead on the same lane (box
    cells hold no crossing vehicle while a stop line is open, see the module docstring).
    The count also stops at a stop line that is closed for the vehicle: ``lane_stop[lane, k]``
    names the approach whose stop line lies just before cell k, and
    ``lane_stop_ahead[lane, k]`` is the distance from k to the next such cell (so only the
    stop lines within reach are tested). Past the end of an open lane the road is free.
    """
    gap = min(leader_gap, look)
    d = lane_stop_ahead[lane, nonneg(pos)]
    while d <= gap:
        if not appr_open[nonneg(lane_stop[lane, nonneg(pos + d)])]:
            return d - 1
        d += lane_stop_ahead[lane, nonneg(pos + d)]
    return gap


@kernel
def stopline_open(int_box, int_appr, appr_axis, appr_serving, appr_lane, appr_stop, lane_cell, lane_axis,
                  occ, action, setup_left, appr_open):
    """Which stop lines vehicles may cross this step (SPEC §1 intersection rules)."""
    for i in range(int_box.shape[0]):
        box_axis_ns = False
        box_axis_we = False
        for j in range(4):
            lane = occ[int_box[i, j]]
            if lane >= 0:
                if lane_axis[lane] == 0:
                    box_axis_ns = True
                else:
                    box_axis_we = True
        for d in range(4):
            a = int_appr[i, d]
            axis = appr_axis[a]
            exit_cell = lane_cell[appr_lane[a], appr_stop[a] + 2]
            crossing_in_box = box_axis_we if axis == 0 else box_axis_ns
            appr_open[a] = (is_green(action, setup_left, appr_serving, i, a)
                            and occ[exit_cell] < 0 and not crossing_in_box)


@kernel
def push_vehicle(tr, lane_cell, cell_link, lane, pos, cls, vel, t_gen, serial):
    """Append a vehicle at the back of ``lane``'s queue, in the free cell ``pos``."""
    cap = tr.lv_pos.shape[1]
    m = (tr.lane_head[lane] + tr.lane_count[lane]) % cap
    tr.lane_count[lane] += 1
    tr.n_veh[0] += 1
    tr.lv_pos[lane, m] = pos
    tr.lv_vel[lane, m] = vel
    tr.lv_cls[lane, m] = cls
    tr.lv_gen[lane, m] = t_gen
    tr.lv_stopped[lane, m] = 0
    tr.lv_serial[lane, m] = serial
    cell = lane_cell[lane, pos]
    tr.occ[cell] = lane
    link = cell_link[cell]
    if link >= 0:
        tr.link_count[link] += 1
    return m


@kernel
def drop_blocked_arrivals(tr, met, lane_cell):
    """``entry = "drop"`` (BBSS's open boundary): an arrival whose entry's first cell is occupied
    is not generated. It leaves the entry queue (which so never holds a vehicle past its
    second) and is counted in ``met.not_generated`` instead of ``met.generated``."""
    cap = tr.q_gen.shape[1]
    for e in range(tr.q_count.shape[0]):
        if tr.q_count[e] == 0 or tr.occ[lane_cell[e, 0]] < 0:
            continue
        while tr.q_count[e] > 0:
            cls = tr.q_cls[e, tr.q_head[e]]
            met.generated[cls] -= 1
            met.not_generated[cls] += 1
            tr.q_head[e] = (tr.q_head[e] + 1) % cap
            tr.q_count[e] -= 1


@kernel
def insert_from_queues(t, tr, lane_cell, cell_link, cls_vmax):
    """The head of each entry queue enters its lane's first cell if that cell is free.

    It enters at v_max, as a vehicle arriving from outside at free-flow speed, and takes
    part in this step's update; its time in the queue counts as stopped time.
    """
    cap = tr.q_gen.shape[1]
    n_entries = tr.q_count.shape[0]
    for e in range(n_entries):
        if tr.q_count[e] == 0 or tr.occ[lane_cell[e, 0]] >= 0:
            continue
        h = tr.q_head[e]
        t_gen = tr.q_gen[e, h]
        cls = tr.q_cls[e, h]
        tr.q_head[e] = (h + 1) % cap
        tr.q_count[e] -= 1
        m = push_vehicle(tr, lane_cell, cell_link, e, 0, cls, cls_vmax[cls], t_gen,
                         vehicle_serial(t_gen, e, n_entries))
        tr.lv_stopped[e, m] = t - t_gen


@inline_kernel
def advance_lane(t, lane, length, wrap, head, n, pos, vel, cls, gen, stopped, serial, lane_stop, lane_stop_ahead,
                 lane_cell, occ, appr_open, link_count, cell_link, brake_key, cls_vmax, cls_p53):
    """Update and move the ``n`` vehicles of one lane, back of the queue first.

    ``pos`` … ``serial`` are the [lane, ring] buffers of :data:`Traffic`. Returns (velocity
    sum, halted count, whether the front vehicle left, and if so its class, travel time and
    stopped time).
    """
    cap = pos.shape[1]
    r = head + n - 1  # ring index of the back vehicle (no modulo in the loop: divisions are slow)
    if r >= cap:
        r -= cap
    back_start = pos[lane, nonneg(r)]  # on a ring, the front vehicle's leader is the back vehicle
    speed_sum = 0
    halted = 0
    departed = False
    exit_cls, exit_travel, exit_stopped = 0, 0, 0
    for m in range(n - 1, -1, -1):
        slot = nonneg(r)  # r ≥ 0: index without wraparound (core.jit.nonneg)
        x = pos[lane, slot]
        if m > 0:
            ahead = r - 1 if r > 0 else cap - 1
            leader_gap = pos[lane, nonneg(ahead)] - x - 1   # leader not moved yet: start-of-step position
        elif wrap:
            leader_gap = back_start - x - 1 if n > 1 else length - 1
        else:
            leader_gap = length  # nobody ahead
        if leader_gap < 0:  # only on a ring, across its seam
            leader_gap += length
        if leader_gap == 0:
            vel[lane, slot] = 0
            halted += 1
            stopped[lane, slot] += 1
            r = r - 1 if r > 0 else cap - 1
            continue
        c = cls[lane, slot]
        vmax = cls_vmax[nonneg(c)]
        gap = gap_ahead(lane_stop, lane_stop_ahead, lane, appr_open, x, leader_gap, vmax)
        v = nasch_velocity(vel[lane, slot], gap, vmax, cls_p53[nonneg(c)], brake_key, serial[lane, slot], t)
        vel[lane, slot] = v
        speed_sum += v
        still = np.int64(v == 0)
        halted += still
        stopped[lane, slot] += still
        old_cell = lane_cell[lane, nonneg(x)]
        occ[nonneg(old_cell)] = -1
        old_link = cell_link[nonneg(old_cell)]
        new = x + v
        if new >= length and wrap:
            new -= length
        if new >= length:  # leaves the network; only the front vehicle can (m == 0)
            if old_link >= 0:
                link_count[nonneg(old_link)] -= 1
            exit_cls, exit_travel, exit_stopped = c, t + 1 - gen[lane, slot], stopped[lane, slot]
            departed = True
        else:
            pos[lane, slot] = new
            new_cell = lane_cell[lane, nonneg(new)]
            occ[nonneg(new_cell)] = lane
            new_link = cell_link[nonneg(new_cell)]
            if new_link != old_link:
                if old_link >= 0:
                    link_count[nonneg(old_link)] -= 1
                if new_link >= 0:
                    link_count[nonneg(new_link)] += 1
        r = r - 1 if r > 0 else cap - 1
    return speed_sum, halted, departed, exit_cls, exit_travel, exit_stopped


@kernel
def advance_vehicles(t, tr, met, env, lane_cell, lane_len, lane_stop, lane_stop_ahead, lane_wrap, cell_link):
    """The vehicle update of one step on every lane; returns (velocity sum, halted count).
    Each lane moves by :func:`lane_step`; with ``env.threads`` > 1 the lanes move side by side
    first (:func:`move_lanes_parallel`: lanes share no vehicle and no cell a vehicle may enter
    this step, see the module docstring). Exits are recorded in lane order either way, so the
    measures are the serial loop's, bit for bit."""
    parallel = env.threads[0] > 1
    if parallel:
        move_lanes_parallel(
            t, tr.occ, tr.appr_open, tr.link_count, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel, tr.lv_cls,
            tr.lv_gen, tr.lv_stopped, tr.lv_serial, tr.lane_exit, lane_cell, lane_len, lane_stop, lane_stop_ahead,
            lane_wrap, cell_link, env.keys[2], env.cls_vmax, env.cls_p53)
    speed_sum = 0
    halted = 0
    lane_exit = tr.lane_exit
    for lane in range(lane_len.shape[0]):
        if not parallel:
            lane_step(t, lane, tr.occ, tr.appr_open, tr.link_count, tr.lane_head, tr.lane_count, tr.lv_pos, tr.lv_vel,
                      tr.lv_cls, tr.lv_gen, tr.lv_stopped, tr.lv_serial, lane_exit, lane_cell, lane_len, lane_stop,
                      lane_stop_ahead, lane_wrap, cell_link, env.keys[2], env.cls_vmax, env.cls_p53)
        speed_sum += lane_exit[lane, 4]
        halted += lane_exit[lane, 5]
        if lane_exit[lane, 0]:
            record_exit(met, env.ff_speed, lane_exit[lane, 1], lane_exit[lane, 2], lane_exit[lane, 3], lane_len[lane])
            tr.n_veh[0] -= 1
    return speed_sum, halted


@inline_kernel
def lane_step(t, lane, occ, appr_open, link_count, lane_head, lane_count, lv_pos, lv_vel, lv_cls, lv_gen, lv_stopped,
              lv_serial, lane_exit, lane_cell, lane_len, lane_stop, lane_stop_ahead, lane_wrap, cell_link, brake_key,
              cls_vmax, cls_p53):
    """One lane's step: :func:`advance_lane`, the front vehicle leaving the lane's queue if it
    left the network; ``lane_exit[lane]`` gets whether it left, its class, travel time and
    stopped time, and the lane's velocity sum and halted count."""
    n = lane_count[lane]
    s, h, departed, exit_cls, exit_travel, exit_stopped = 0, 0, False, 0, 0, 0
    if n > 0:
        s, h, departed, exit_cls, exit_travel, exit_stopped = advance_lane(
            t, lane, lane_len[lane], lane_wrap[lane], lane_head[lane], n, lv_pos, lv_vel, lv_cls, lv_gen,
            lv_stopped, lv_serial, lane_stop, lane_stop_ahead, lane_cell, occ, appr_open, link_count, cell_link,
            brake_key, cls_vmax, cls_p53)
    if departed:
        lane_head[lane] = (lane_head[lane] + 1) % lv_pos.shape[1]
        lane_count[lane] -= 1
    lane_exit[lane, 0] = 1 if departed else 0
    lane_exit[lane, 1] = exit_cls
    lane_exit[lane, 2] = exit_travel
    lane_exit[lane, 3] = exit_stopped
    lane_exit[lane, 4] = s
    lane_exit[lane, 5] = h


@kernel
def move_lane(t, lane, occ, appr_open, link_count, lane_head, lane_count, lv_pos, lv_vel, lv_cls, lv_gen, lv_stopped,
              lv_serial, lane_exit, lane_cell, lane_len, lane_stop, lane_stop_ahead, lane_wrap, cell_link, brake_key,
              cls_vmax, cls_p53):
    """:func:`lane_step` as a call of its own (the body of :func:`move_lanes_parallel`'s loop)."""
    lane_step(t, lane, occ, appr_open, link_count, lane_head, lane_count, lv_pos, lv_vel, lv_cls, lv_gen, lv_stopped,
              lv_serial, lane_exit, lane_cell, lane_len, lane_stop, lane_stop_ahead, lane_wrap, cell_link, brake_key,
              cls_vmax, cls_p53)
    return 0


@parallel_kernel
def move_lanes_parallel(t, occ, appr_open, link_count, lane_head, lane_count, lv_pos, lv_vel, lv_cls, lv_gen,
                        lv_stopped, lv_serial, lane_exit, lane_cell, lane_len, lane_stop, lane_stop_ahead, lane_wrap,
                        cell_link, brake_key, cls_vmax, cls_p53):
    """:func:`advance_vehicles`' lanes on numba's threads (:func:`move_lane` per lane), leaving
    each lane's results in ``lane_exit`` for the caller (no reduction: numba's would allocate)."""
    for lane in prange(lane_len.shape[0]):
        move_lane(t, lane, occ, appr_open, link_count, lane_head, lane_count, lv_pos, lv_vel, lv_cls, lv_gen,
                  lv_stopped, lv_serial, lane_exit, lane_cell, lane_len, lane_stop, lane_stop_ahead, lane_wrap,
                  cell_link, brake_key, cls_vmax, cls_p53)
    return 0
