"""Who may cross a stop line this step (SPEC §1 intersection rules; docs/model.md, "Turning
movements"): the junction's admission rule, per stop line and for the movement of its front
vehicle (:func:`stopline_open`). A line is closed while the movement is red or in setup time,
while the first cell after the junction on its way is taken ("don't block the box",
:func:`exit_has_room`), while the junction holds a vehicle of a conflicting movement, and, by the
gap rule (:func:`apply_gap_rule`), while a conflicting movement of higher priority may go and its
front vehicle is near; a left-turn pocket's line also waits for its own approach's straight and
right-turning front (:func:`pocket_yields`). :mod:`core.ca` moves the vehicles by these states."""

from __future__ import annotations

from core.jit import inline_kernel, kernel
from core.network import LEFT
from core.signals import movement_green


@kernel
def stopline_open(int_box, int_lines, line_mv, line_appr, appr_pocket, stage_mv, mv_exit, int_kind, kind_conflict,
                  kind_rank, kind_yield, kind_stop, lane_mv, occ, occ_mv, box_occ, appr_front, appr_front_gap, line_since,
                  turns, gap_cells, action, setup_left, appr_open, keep_room):
    """Which stop lines vehicles may cross this step (SPEC §1 intersection rules; module
    docstring): per line (an approach's, or its left-turn pocket's, :mod:`core.network.pockets`), for
    the movement of its front vehicle (straight without turns; a box vehicle's movement is then
    its lane's straight one, so ``occ_mv`` is kept with turns only; a pocket's: left). Also
    takes the box cells' occupancy at the start of the step (``box_occ``). At an all-way stop
    (``kind_stop``) a line is open only for a front vehicle that stands at it (``line_since``)."""
    n_appr = appr_pocket.shape[0]
    pockets = line_appr.shape[0] > n_appr
    for i in range(int_box.shape[0]):
        kind = int_kind[i]
        conflict = kind_conflict[kind]          # the junction's own right of way
        stop = kind_stop[kind]
        for j in range(int_box.shape[1]):       # a row's padding (-1) is at its end
            if int_box[i, j] < 0:
                break
            box_occ[int_box[i, j]] = occ[int_box[i, j]]
        for k in range(int_lines.shape[1]):
            line = int_lines[i, k]
            if line < 0:
                continue
            a = line_appr[line]
            turn = max(appr_front[line], 0) if turns else 0
            mu = line_mv[line, turn]
            is_open = (not stop or line_since[line] >= 0) and movement_green(action, setup_left, stage_mv, i, mu) and \
                exit_has_room(occ, occ_mv, lane_mv, int_box, i, mv_exit[a, turn], mu, turns, keep_room)
            for j in range(int_box.shape[1]):
                cell = int_box[i, j]
                if not is_open or cell < 0:
                    break
                lane = occ[cell]
                if lane >= 0 and conflict[mu, occ_mv[cell] if turns else lane_mv[lane]]:
                    is_open = False
            appr_open[line] = is_open
        if turns:
            if pockets:
                pocket_yields(n_appr, int_lines, i, appr_front, appr_front_gap, gap_cells, appr_open)
            apply_gap_rule(i, int_lines, line_mv, conflict, kind_rank[kind], kind_yield[kind], stop, line_since,
                           appr_front, appr_front_gap, gap_cells, appr_open)


@inline_kernel
def exit_has_room(occ, occ_mv, lane_mv, int_box, i, exit_cell, mu, turns, room):
    """Don't block the box, for a vehicle of movement ``mu`` at intersection ``i``'s line: the
    first cell after the box on its way (``exit_cell``) is free (SPEC §1); with ``room``
    (``Scenario.keep_clear = "room"``) also one more cell of the exit link for each vehicle of
    the same movement already in the box (at most three: a left turn's path), which will take
    those cells first (:class:`core.simulation.Simulation` asks the exit links to be longer than any
    path through the junction for it). The movement of a
    box vehicle is ``occ_mv`` with turns, its lane's straight one without."""
    if occ[exit_cell] >= 0:
        return False
    if not room:
        return True
    ahead = 0
    for j in range(int_box.shape[1]):
        cell = int_box[i, j]
        if cell < 0:                            # the row's padding, at its end
            break
        lane = occ[cell]
        if lane >= 0 and (occ_mv[cell] if turns else lane_mv[lane]) == mu:
            ahead += 1
    for k in range(1, ahead + 1):
        if occ[exit_cell + k] >= 0:
            return False
    return True


@inline_kernel
def apply_gap_rule(i, int_lines, line_mv, conflict, rank, yld, fcfs, since, appr_front, appr_front_gap, gap_cells,
                   appr_open):
    """The gap rule at intersection ``i``, its front movements in the order ``rank``: an open
    stop line closes while another approach's front vehicle with a foe it gives way to
    (``yld[μ, ν]``) is within ``gap_cells`` of its stop line and that stop line is open (a
    priority vehicle that cannot go, its exit blocked or its own way not clear, holds nobody up).
    ``gap_cells`` ≥ v_max: a priority vehicle farther away cannot reach the box this step.
    Lines are the approaches' and their pockets' (:mod:`core.network.pockets`; a pocket's movements
    conflict with no movement of its own approach, which :func:`pocket_yields` orders). At an
    all-way stop (``fcfs``) the vehicle that has stood at its line longer goes first (``since``),
    ``yld`` between those that stopped in the same second.
    The order puts every movement after those it gives way to, so a line reads their final
    states; in a cycle of yields (right before left, every arm taken) a line reads a later one's
    state as it stands (open unless closed by its own signal, exit or box), and so the cycle's
    last line in the order goes: a cycle never locks. ``conflict``, ``rank``, ``yld``: the
    tables of the intersection's kind (``kind_conflict``, ``kind_rank``, ``kind_yield``)."""
    n = int_lines.shape[1]
    done = 0  # bit k: line k's state is final
    for _ in range(n):
        best, best_rank = -1, 1 << 30
        for k in range(n):
            a = int_lines[i, k]
            if a < 0 or (done >> k) & 1:   # padding, or done
                continue
            r = rank[line_mv[a, max(appr_front[a], 0)]]
            if r < best_rank:
                best, best_rank = k, r
        if best < 0:
            break
        done |= 1 << best
        a = int_lines[i, best]
        if not appr_open[a] or appr_front[a] < 0:
            continue
        mu = line_mv[a, appr_front[a]]
        for k in range(n):
            b = int_lines[i, k]
            if b < 0 or b == a or appr_front[b] < 0 or appr_front_gap[b] > gap_cells or not appr_open[b]:
                continue
            nu = line_mv[b, appr_front[b]]
            first = since[b] < since[a] if fcfs and since[a] != since[b] else yld[mu, nu]
            if conflict[mu, nu] and first:
                appr_open[a] = False
                break


@inline_kernel
def pocket_yields(n_appr, int_lines, i, appr_front, appr_front_gap, gap_cells, appr_open):
    """The pockets of intersection ``i`` stay closed while a straight or right-turning vehicle of
    their own approach may go and is within ``gap_cells`` of its line (both enter the first box
    cell)."""
    for k in range(int_lines.shape[1]):
        line = int_lines[i, k]
        if line < n_appr:
            continue
        a = line - n_appr
        if appr_open[a] and appr_front[a] >= 0 and appr_front[a] != LEFT and appr_front_gap[a] <= gap_cells:
            appr_open[line] = False
