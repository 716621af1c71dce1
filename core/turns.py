"""Turning movements in the cellular automaton (docs/model.md, "Turning movements"): a
vehicle's route draws, the front vehicles the gap rule reads (:mod:`core.stoplines`), and the hand-over of a turning vehicle
from its lane to the lane of its new direction at their shared box cell (its merge cell), and
the two rules of left-turn pockets (:mod:`core.network.pockets`). :mod:`core.ca` calls these only with
turns on (``Env.turns``), except :func:`plan_turn`, which is straight without them and makes
no draw."""

from __future__ import annotations

import numpy as np

from core.detection import lane_in_box, lane_lead_count
from core.jit import inline_kernel, kernel, nonneg
from core.network import LEFT, NO_MERGE, RIGHT, STRAIGHT
from core.rng import draw53


@kernel
def find_fronts(lane_cell, lane_apprs, appr_stop, appr_box, appr_first, appr_link_in, appr_pocket, lane_len, link_count,
                occ, lane_head, lane_count, lv_pos, lv_vel, lv_mv, mv_turn, t, appr_front, appr_front_gap, line_since):
    """The front vehicle of every incoming link: its turn, its distance to the stop line, and
    the second ``t`` since which it stands at the line (``line_since``: adjacent, v = 0; -1 while
    it does not; an all-way stop's rule); read by :func:`core.stoplines.stopline_open`; and of every pocket
    (:func:`pocket_fronts`). A lane's queue holds, from its back, the vehicles of
    its first link, of its first box, of its second link, … (as in
    :func:`core.detection.count_links`), so the link counts say where each one sits."""
    cap = lv_pos.shape[1]
    for lane in range(lane_count.shape[0]):
        behind = lane_lead_count(occ, lane_cell, lane_apprs, appr_first, lane)
        n = lane_count[lane]
        for j in range(lane_apprs.shape[1]):
            a = lane_apprs[lane, j]
            if a < 0:
                break
            c = link_count[appr_link_in[a]]
            if c > 0:
                r = (lane_head[lane] + n - behind - c) % cap
                appr_front[a] = mv_turn[lv_mv[lane, r]]
                appr_front_gap[a] = appr_stop[a] - lv_pos[lane, r]
                standing = appr_front_gap[a] == 1 and lv_vel[lane, r] == 0
            else:
                appr_front[a] = -1
                standing = False
            line_since[a] = (line_since[a] if line_since[a] >= 0 else t) if standing else -1
            behind += c + lane_in_box(occ, lane_cell, lane, appr_stop[a], appr_box[a])
    pocket_fronts(appr_pocket, lane_len, lane_head, lane_count, lv_pos, appr_front, appr_front_gap)


@inline_kernel
def plan_turn(turns, turn_key, turn_p53, serial, hops, lane, pos, lane_mv, lane_appr, line_mv, mv_merge):
    """A vehicle's movement at the next box of its lane from ``pos`` on, and the lane index of
    its merge cell there: its route's draw number ``hops`` (module docstring) against the
    approach's thresholds (``turn_p53[a]``: left below the first, right below the second);
    straight past the last box, and always without turns (no draw)."""
    turn = STRAIGHT
    a = lane_appr[lane, nonneg(pos)]
    if turns and a >= 0:
        k = draw53(turn_key, serial, hops)
        turn = LEFT if k < turn_p53[a, 0] else (RIGHT if k < turn_p53[a, 1] else STRAIGHT)
    mv = line_mv[nonneg(a), turn] if a >= 0 else lane_mv[lane]   # past the last box: straight (turn is)
    merge = mv_merge[nonneg(a), turn] if a >= 0 else NO_MERGE
    return np.int8(mv), merge


@inline_kernel
def turn_gap(lane, x, gap, merge, length, lane_cell, box_occ):
    """With turns, a vehicle's gap also ends at its merge cell (it reaches it and is handed over,
    :func:`hand_over`) and before a box cell occupied at the start of the step (by a vehicle
    handed over from or to another lane, whom the lane's own queue does not hold)."""
    gap = min(gap, merge - x)
    for k in range(1, gap + 1):
        if x + k >= length:
            break
        if box_occ[nonneg(lane_cell[lane, nonneg(x + k)])] >= 0:
            return k - 1
    return gap


@kernel
def hand_over(lane, tr, net):
    """The turning vehicles of ``lane`` standing on their merge cell leave its queue and join
    the queue of their new lane, in place by position (the merge cell is a box cell of both
    lanes, so nobody else moves and no cell changes hands; or, at the taper of a left-turn
    pocket, the vehicle moves sideways into the pocket's first cell if it is free,
    :mod:`core.network.pockets`). Front to back; the cells travelled so far carry over (``lv_origin``)."""
    cap = tr.lv_pos.shape[1]
    k = 0
    while k < tr.lane_count[lane]:
        r = (tr.lane_head[lane] + k) % cap
        x = tr.lv_pos[lane, r]
        if x != tr.lv_merge[lane, r]:
            k += 1
            continue
        turn = net.mv_turn[tr.lv_mv[lane, r]]
        taper = net.lane_appr[lane, x]   # a merge cell on a link: the taper of the approach's pocket
        if taper >= 0:
            lane2, join, merge2 = net.appr_pocket[taper], 0, net.lane_len[net.appr_pocket[taper]] - 1
            if tr.occ[net.lane_cell[lane2, 0]] >= 0:  # the pocket is full: it waits at the taper
                k += 1
                continue
        else:
            a = box_approach(net.lane_stop, net.line_appr, lane, x)   # whose box it is in
            lane2, join, merge2 = net.mv_lane[a, turn], net.mv_join[a, turn], NO_MERGE
        old_cell, new_cell = net.lane_cell[lane, x], net.lane_cell[lane2, join]
        # take it out of this lane (the vehicles behind it close up by one slot)
        pos, vel, cls, gen = x, tr.lv_vel[lane, r], tr.lv_cls[lane, r], tr.lv_gen[lane, r]
        stopped, serial, mv = tr.lv_stopped[lane, r], tr.lv_serial[lane, r], tr.lv_mv[lane, r]
        origin = tr.lv_origin[lane, r]
        hops = tr.lv_hops[lane, r]
        for j in range(k, tr.lane_count[lane] - 1):
            _copy_slot(tr, lane, (tr.lane_head[lane] + j + 1) % cap, lane, (tr.lane_head[lane] + j) % cap)
        tr.lane_count[lane] -= 1
        # into the new lane behind every vehicle ahead of the merge cell there
        n2 = tr.lane_count[lane2]
        ahead = 0
        while ahead < n2 and tr.lv_pos[lane2, (tr.lane_head[lane2] + ahead) % cap] > join:
            ahead += 1
        for j in range(n2 - 1, ahead - 1, -1):
            _copy_slot(tr, lane2, (tr.lane_head[lane2] + j) % cap, lane2, (tr.lane_head[lane2] + j + 1) % cap)
        s = (tr.lane_head[lane2] + ahead) % cap
        tr.lane_count[lane2] = n2 + 1
        tr.lv_pos[lane2, s] = join
        tr.lv_vel[lane2, s] = vel
        tr.lv_cls[lane2, s] = cls
        tr.lv_gen[lane2, s] = gen
        tr.lv_stopped[lane2, s] = stopped
        tr.lv_serial[lane2, s] = serial
        tr.lv_mv[lane2, s] = mv
        tr.lv_merge[lane2, s] = merge2
        tr.lv_origin[lane2, s] = join - (pos - origin)
        tr.lv_hops[lane2, s] = hops
        tr.occ[old_cell] = -1
        tr.occ[new_cell] = lane2
        old_link, new_link = net.cell_link[old_cell], net.cell_link[new_cell]
        if old_link != new_link:  # into a pocket: from the approach's link to the pocket's
            tr.link_count[old_link] -= 1
            tr.link_count[new_link] += 1
            tr.link_in[new_link] += 1


@inline_kernel
def box_approach(lane_stop, line_appr, lane, x):
    """The approach whose junction cells hold lane index ``x`` of ``lane``: the one whose stop
    line the lane last crossed (a merge cell lies on the path from that line on)."""
    k = x
    while lane_stop[lane, k] < 0:
        k -= 1
    return line_appr[lane_stop[lane, k]]


@inline_kernel
def _copy_slot(tr, lane_from, r_from, lane_to, r_to):
    tr.lv_pos[lane_to, r_to] = tr.lv_pos[lane_from, r_from]
    tr.lv_vel[lane_to, r_to] = tr.lv_vel[lane_from, r_from]
    tr.lv_cls[lane_to, r_to] = tr.lv_cls[lane_from, r_from]
    tr.lv_gen[lane_to, r_to] = tr.lv_gen[lane_from, r_from]
    tr.lv_stopped[lane_to, r_to] = tr.lv_stopped[lane_from, r_from]
    tr.lv_serial[lane_to, r_to] = tr.lv_serial[lane_from, r_from]
    tr.lv_mv[lane_to, r_to] = tr.lv_mv[lane_from, r_from]
    tr.lv_merge[lane_to, r_to] = tr.lv_merge[lane_from, r_from]
    tr.lv_origin[lane_to, r_to] = tr.lv_origin[lane_from, r_from]
    tr.lv_hops[lane_to, r_to] = tr.lv_hops[lane_from, r_from]


# -- left-turn pockets (core/network/pockets.py: the geometry and the rules) ------------------------

@inline_kernel
def pocket_fronts(appr_pocket, lane_len, lane_head, lane_count, lv_pos, appr_front, appr_front_gap):
    """The front vehicle of every pocket before its stop line (line ``n_approaches + a``): a left
    turn, and its distance to the line; -1 where the pocket holds none. A left turn at the front
    of an approach's own link is no front of that line (it leaves the lane at the taper and never
    crosses it), so it takes no part in the gap rule there."""
    n_appr = appr_pocket.shape[0]
    cap = lv_pos.shape[1]
    for a in range(n_appr):
        lane = appr_pocket[a]
        if lane < 0:
            continue
        if appr_front[a] == LEFT:
            appr_front[a] = -1
        stop = lane_len[lane] - 2
        appr_front[n_appr + a] = -1
        for k in range(lane_count[lane]):
            x = lv_pos[lane, (lane_head[lane] + k) % cap]
            if x < stop:
                appr_front[n_appr + a] = LEFT
                appr_front_gap[n_appr + a] = stop - x
                break


@kernel
def retry_tapers(tr, net):
    """With pockets, after the step's hand-overs: the lanes whose taper holds one of their
    vehicles hand over again (:func:`hand_over`): a left turn standing there right behind its
    leader is skipped by the vehicle update, which so does not count it as merging, yet may be
    waiting only for its pocket to free."""
    for a in range(net.appr_pocket.shape[0]):
        lane = np.int64(net.appr_lane[a])  # as the vehicle update's lane index: one compiled hand_over
        if tr.occ[net.lane_cell[lane, net.mv_merge[a, LEFT]]] == lane:
            hand_over(lane, tr, net)
