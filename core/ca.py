"""The stochastic cellular automaton (SPEC §1; Nagel–Schreckenberg as in BBSS).

Vehicles are stored per lane, in driving order: each lane is a FIFO ring buffer whose head
is its front-most vehicle (nobody overtakes, so a vehicle keeps its place in its lane's queue
while it stays on the lane). Vehicle ``(lane, m)`` is the m-th from the front. A turning
vehicle (``Scenario.turn_left`` / ``turn_right``, :mod:`core.network`) goes no further than
its merge cell in the box, the one cell its lane shares with the lane of its new direction,
and is handed over to that lane at the end of the step (:func:`core.turns.hand_over`), in its
place by position. The global occupancy array ``occ[cell]`` holds the lane of the vehicle in
each cell (-1 if empty); box cells are shared by two lanes, so one array serves every lane.

Rules, in the order of one step:

* stop lines (:func:`core.stoplines.stopline_open`), for the movement of the approach's front vehicle:
  closed while the movement is red (the stage served does not show it) or in setup time,
  while the first cell after the box on the movement's way is occupied ("don't block the
  box"; with ``keep_clear = "room"`` also while the vehicles of the movement already in the box
  would fill the exit link's next cells, :func:`core.stoplines.exit_has_room`), while the box holds
  a vehicle of a conflicting movement (``kind_conflict`` of the junction's kind: the box paths
  share a cell), and, by the gap rule, while a conflicting movement of higher priority
  (``kind_rank``) may go and its
  front vehicle is within ``turn_gap_cells`` of its stop line
  (:func:`core.stoplines.apply_gap_rule`); a vehicle already inside the box always continues
  (with turns, it also waits for box cells occupied at the start of the step);
* velocity (:func:`nasch_velocity`): accelerate, brake to the gap (:func:`gap_ahead`),
  randomize with the class's braking probability; then move. A vehicle that moves past
  the last cell of its lane leaves the network.

The update is parallel (every velocity from the state at the start of the step). It is done
in one pass per lane, from the back of the queue to the front: when a vehicle is updated,
its leader has not moved yet, so the gap is measured to the leader's position at the start
of the step, exactly as in a two-stage parallel update. Lanes interact only at boxes, and
only through the stop-line states and the box cells' occupancy at the start of the step
(``box_occ``), which are fixed before any vehicle moves: a vehicle crosses a stop line only
if no conflicting vehicle is in the box and none can enter with it, so two lanes never
compete for a box cell within a step and the order of lanes does not matter either.

Routes: a vehicle's turn at each intersection it reaches is a counter-based draw keyed by its
identity and the number of intersections it has passed (:func:`core.turns.plan_turn`), so its whole route
is fixed when it is generated, the same under every controller (common random numbers), and
no draw is made with both shares 0 (every result of the straight grid is unchanged).
"""

from __future__ import annotations

from collections import namedtuple

import numpy as np
from numba import prange

from core.demand import vehicle_serial
from core.jit import inline_kernel, kernel, nonneg, parallel_kernel, prange_index
from core.metrics import record_exit
from core.network import NO_MERGE
from core.rng import draw53
from core.turns import hand_over, plan_turn, turn_gap

Traffic = namedtuple(
    "Traffic",
    [
        "occ",          # [cell] lane of the vehicle in the cell, or -1
        "occ_mv",       # [cell] box cells, with turns: movement of the vehicle last moved in (read where occ >= 0)
        "box_occ",      # [cell] box cells: occ at the start of this step's movement (core.stoplines.stopline_open); -1 elsewhere
        "lane_head",    # [lane] ring index of the front-most vehicle
        "lane_count",   # [lane] vehicles on the lane
        "lv_pos",       # [lane, ring] cell index along the lane
        "lv_vel",       # [lane, ring] cells/step
        "lv_cls",       # [lane, ring] 0 fast, 1 slow
        "lv_gen",       # [lane, ring] second the vehicle was generated
        "lv_stopped",   # [lane, ring] seconds at v = 0 so far, entry queue included
        "lv_serial",    # [lane, ring] identity for the braking stream (core.demand.vehicle_serial)
        "lv_mv",        # [lane, ring] movement 3 d + τ at the vehicle's next (or current) box
        "lv_merge",     # [lane, ring] lane index of its merge cell there (NO_MERGE: it keeps its lane)
        "lv_origin",    # [lane, ring] lane index where its route would have started: cells travelled = pos - origin
        "lv_hops",      # [lane, ring] intersections passed (the index of its route's next draw)
        "n_veh",        # [1] vehicles in the network
        "q_gen",        # [entry, cap] entry queue ring buffers: generation second
        "q_cls",        # [entry, cap] class
        "q_head",       # [entry]
        "q_count",      # [entry]
        "link_count",   # [link] vehicles on each link (box cells belong to no link)
        "link_in",      # [link] vehicles that have entered each link so far (what a detector at its entrance counts)
        "appr_open",    # [line] stop line open this step (core.stoplines.stopline_open; lines: the approaches', then the pockets')
        "appr_front",   # [line] turn of the front vehicle before the line, -1 if none (with turns)
        "appr_front_gap",  # [line] cells from that vehicle to the stop line (1: adjacent)
        "line_since",   # [line] second since which its front vehicle stands at the line (v = 0, adjacent), else -1
        "clock",        # [1] seconds simulated so far = index of the next step
        "lane_exit",    # [lane, 8] scratch of advance_vehicles, this step's per lane: 1 if a vehicle
                        #   left, its class, travel time, stopped time; velocity sum; halted count;
                        #   the route length of the one that left; vehicles now on their merge cell
    ],
)

Env = namedtuple(
    "Env",
    [
        "keys",           # [4] uint64 stream keys: arrival, class, braking, turns
        "demand_prob",    # [entry] arrival probability per second (q / 3600)
        "slow_fraction",  # [1] f
        "cls_vmax",       # [class] v_max
        "cls_p53",        # [class] braking probability p as a threshold on draw53 (rng.threshold53(p))
        "ff_speed",       # [class] mean free-flow speed v_max - p (1.8 and 1.2 cells/s)
        "entry_drop",     # [1] 1: an arrival at a blocked entry is not generated (Scenario.entry = "drop")
        "threads",        # [1] threads the step may use (Simulation(threads=…)); > 1: lanes move side by side
        "turns",          # [1] True if vehicles turn (turn_left + turn_right > 0)
        "turn_p53",       # [2] thresholds on draw53: left below [0], right below [1], else straight
        "gap_cells",      # [1] the gap rule's distance (Scenario.turn_gap_cells)
        "keep_room",      # [1] True: don't block the box counts the vehicles in it (Scenario.keep_clear = "room")
    ],
)


def make_traffic(n_cells: int, lane_len: np.ndarray, n_entries: int, n_links: int, n_lines: int,
                 queue_cap: int = 64) -> Traffic:
    n_lanes, cap = len(lane_len), int(lane_len.max(initial=1))
    return Traffic(
        occ=np.full(n_cells, -1, np.int32),
        occ_mv=np.zeros(n_cells, np.int8),
        box_occ=np.full(n_cells, -1, np.int32),
        lane_head=np.zeros(n_lanes, np.int64),
        lane_count=np.zeros(n_lanes, np.int64),
        lv_pos=np.zeros((n_lanes, cap), np.int64),
        lv_vel=np.zeros((n_lanes, cap), np.int64),
        lv_cls=np.zeros((n_lanes, cap), np.int8),
        lv_gen=np.zeros((n_lanes, cap), np.int64),
        lv_stopped=np.zeros((n_lanes, cap), np.int64),
        lv_serial=np.zeros((n_lanes, cap), np.int64),
        lv_mv=np.zeros((n_lanes, cap), np.int8),
        lv_merge=np.full((n_lanes, cap), NO_MERGE, np.int64),
        lv_origin=np.zeros((n_lanes, cap), np.int64),
        lv_hops=np.zeros((n_lanes, cap), np.int64),
        n_veh=np.zeros(1, np.int64),
        q_gen=np.zeros((n_entries, queue_cap), np.int64),
        q_cls=np.zeros((n_entries, queue_cap), np.int8),
        q_head=np.zeros(n_entries, np.int64),
        q_count=np.zeros(n_entries, np.int64),
        link_count=np.zeros(n_links, np.int64),
        link_in=np.zeros(n_links, np.int64),
        appr_open=np.zeros(n_lines, np.bool_),
        appr_front=np.full(n_lines, -1, np.int64),
        appr_front_gap=np.zeros(n_lines, np.int64),
        line_since=np.full(n_lines, -1, np.int64),
        clock=np.zeros(1, np.int64),
        lane_exit=np.zeros((n_lanes, 8), np.int64),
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
def push_vehicle(tr, env, net, lane, pos, cls, vel, t_gen, serial):
    """Append a vehicle at the back of ``lane``'s queue, in the free cell ``pos``, with its
    route from there (:func:`plan_turn`; its first draw)."""
    lane_cell, cell_link = net.lane_cell, net.cell_link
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
    mv, merge = plan_turn(env.turns[0], env.keys[3], env.turn_p53, serial, 0, lane, pos, net.lane_mv, net.lane_appr,
                          net.line_mv, net.mv_merge)
    tr.lv_mv[lane, m] = mv
    tr.lv_merge[lane, m] = merge
    tr.lv_origin[lane, m] = 0
    tr.lv_hops[lane, m] = 0
    cell = lane_cell[lane, pos]
    tr.occ[cell] = lane
    tr.occ_mv[cell] = mv
    link = cell_link[cell]
    if link >= 0:
        tr.link_count[link] += 1
        tr.link_in[link] += 1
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
def insert_from_queues(t, tr, env, net):
    """The head of each entry queue enters its lane's first cell if that cell is free.

    It enters at v_max, as a vehicle arriving from outside at free-flow speed, and takes
    part in this step's update; its time in the queue counts as stopped time.
    """
    cap = tr.q_gen.shape[1]
    n_entries = tr.q_count.shape[0]
    for e in range(n_entries):
        if tr.q_count[e] == 0 or tr.occ[net.lane_cell[e, 0]] >= 0:
            continue
        h = tr.q_head[e]
        t_gen = tr.q_gen[e, h]
        cls = tr.q_cls[e, h]
        tr.q_head[e] = (h + 1) % cap
        tr.q_count[e] -= 1
        m = push_vehicle(tr, env, net, e, 0, cls, env.cls_vmax[cls], t_gen, vehicle_serial(t_gen, e, n_entries))
        tr.lv_stopped[e, m] = t - t_gen


@inline_kernel
def advance_lane(t, lane, length, wrap, head, n, tr, env, net):
    """Update and move the ``n`` vehicles of one lane, back of the queue first. Returns (velocity
    sum, halted count, whether the front vehicle left, and if so its class, travel time and
    stopped time, the ring slot of the front vehicle, and how many vehicles reached their
    merge cell).
    """
    pos, vel, cls, gen, stopped, serial = tr.lv_pos, tr.lv_vel, tr.lv_cls, tr.lv_gen, tr.lv_stopped, tr.lv_serial
    mvs, merges, hops = tr.lv_mv, tr.lv_merge, tr.lv_hops
    occ, occ_mv, box_occ, appr_open, link_count, link_in = (tr.occ, tr.occ_mv, tr.box_occ, tr.appr_open,
                                                           tr.link_count, tr.link_in)
    lane_stop, lane_stop_ahead, lane_cell, lane_appr, lane_mv, line_mv, mv_merge, cell_link = (
        net.lane_stop, net.lane_stop_ahead, net.lane_cell, net.lane_appr, net.lane_mv, net.line_mv, net.mv_merge,
        net.cell_link)
    brake_key, turn_key, turn_p53, turns, cls_vmax, cls_p53 = (env.keys[2], env.keys[3], env.turn_p53, env.turns[0],
                                                               env.cls_vmax, env.cls_p53)
    cap = pos.shape[1]
    r = head + n - 1  # ring index of the back vehicle (no modulo in the loop: divisions are slow)
    if r >= cap:
        r -= cap
    back_start = pos[lane, nonneg(r)]  # on a ring, the front vehicle's leader is the back vehicle
    speed_sum = 0
    halted = 0
    merging = 0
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
        if turns:
            gap = turn_gap(lane, x, gap, merges[lane, slot], length, lane_cell, box_occ)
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
            if turns and new_link < 0:
                occ_mv[nonneg(new_cell)] = mvs[lane, slot]
            if new_link != old_link:
                if old_link >= 0:
                    link_count[nonneg(old_link)] -= 1
                if new_link >= 0:
                    link_count[nonneg(new_link)] += 1
                    link_in[nonneg(new_link)] += 1
                    if old_link < 0:  # out of a box: its route's next movement (straight without turns)
                        h = hops[lane, slot] + 1
                        hops[lane, slot] = h
                        if turns:
                            mv, merge = plan_turn(turns, turn_key, turn_p53, serial[lane, slot], h, lane, new,
                                                  lane_mv, lane_appr, line_mv, mv_merge)
                            mvs[lane, slot] = mv
                            merges[lane, slot] = merge
            if turns and new == merges[lane, slot]:
                merging += 1
        r = r - 1 if r > 0 else cap - 1
    return speed_sum, halted, departed, exit_cls, exit_travel, exit_stopped, merging


@kernel
def advance_vehicles(t, tr, met, env, net, threads):
    """The vehicle update of one step on every lane; returns (velocity sum, halted count).
    Each lane moves by :func:`lane_step`; with ``threads`` :data:`core.jit.ON` the lanes move side
    by side first (:func:`move_lanes_parallel`: lanes share no vehicle and no cell a vehicle may enter
    this step, see the module docstring). Exits are recorded, and turning vehicles handed over
    (:func:`core.turns.hand_over`), in lane order either way, so the result is the serial loop's, bit for
    bit."""
    if threads is not None:  # compiled only where ON (core.jit.OFF prunes it)
        move_lanes_parallel(t, tr, env, net)
    speed_sum = 0
    halted = 0
    lane_exit = tr.lane_exit
    lane_len = net.lane_len
    merging = 0
    for lane in range(lane_len.shape[0]):
        if threads is None:
            lane_step(t, lane, tr, env, net)
        speed_sum += lane_exit[lane, 4]
        halted += lane_exit[lane, 5]
        merging += lane_exit[lane, 7]
        if lane_exit[lane, 0]:
            record_exit(met, env.ff_speed, lane_exit[lane, 1], lane_exit[lane, 2], lane_exit[lane, 3],
                        lane_exit[lane, 6])
            tr.n_veh[0] -= 1
    if merging > 0:
        for lane in range(lane_len.shape[0]):
            if lane_exit[lane, 7] > 0:
                hand_over(lane, tr, net)
    return speed_sum, halted


@inline_kernel
def lane_step(t, lane, tr, env, net):
    """One lane's step: :func:`advance_lane`, the front vehicle leaving the lane's queue if it
    left the network; ``lane_exit[lane]`` gets whether it left, its class, travel time and
    stopped time, the lane's velocity sum and halted count, the route length of the one that
    left and how many reached their merge cell."""
    n = tr.lane_count[lane]
    length = net.lane_len[lane]
    s, h, departed, exit_cls, exit_travel, exit_stopped, merging = 0, 0, False, 0, 0, 0, 0
    head = tr.lane_head[lane]
    if n > 0:
        s, h, departed, exit_cls, exit_travel, exit_stopped, merging = advance_lane(
            t, lane, length, net.lane_wrap[lane], head, n, tr, env, net)
    route = 0
    if departed:
        route = length - tr.lv_origin[lane, head]
        tr.lane_head[lane] = (head + 1) % tr.lv_pos.shape[1]
        tr.lane_count[lane] -= 1
    lane_exit = tr.lane_exit
    lane_exit[lane, 0] = 1 if departed else 0
    lane_exit[lane, 1] = exit_cls
    lane_exit[lane, 2] = exit_travel
    lane_exit[lane, 3] = exit_stopped
    lane_exit[lane, 4] = s
    lane_exit[lane, 5] = h
    lane_exit[lane, 6] = route
    lane_exit[lane, 7] = merging


@kernel
def move_lane(t, lane, tr, env, net):
    """:func:`lane_step` as a call of its own (the body of :func:`move_lanes_parallel`'s loop)."""
    lane_step(t, lane, tr, env, net)
    return 0


@parallel_kernel
def move_lanes_parallel(t, tr, env, net):
    """:func:`advance_vehicles`' lanes on numba's threads (:func:`move_lane` per lane), leaving
    each lane's results in ``lane_exit`` for the caller (no reduction: numba's would allocate)."""
    for lane in prange(net.lane_len.shape[0]):
        move_lane(t, prange_index(lane), tr, env, net)
    return 0


