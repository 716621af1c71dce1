"""The arrays the kernels read (:class:`NetArrays`) and the constants of their encoding: turns,
movements, stop lines. What a kernel may import of the network; the builders that fill the arrays
(:mod:`core.network`, :mod:`core.network.pockets`, :mod:`core.network.stages`) and the compass of
the grid's four-leg junction (:mod:`core.network.compass`) live beside it."""

from __future__ import annotations

from collections import namedtuple

import numpy as np

STRAIGHT, LEFT, RIGHT = 0, 1, 2                              # turns
ALL_TURNS = 7                                                # bits 1 << τ of all three turns
TURN_NAMES = ("straight", "left", "right")
ACTION_NAMES = ("NS", "WE")
N_MOVEMENTS = 12           # 3 d + τ
NO_MERGE = 1 << 20         # lv_merge of a vehicle that keeps its lane: beyond every lane's end


NO_STOP = 1 << 20  # "no stop line ahead": farther than any vehicle looks


def stop_distances(lane_stop: np.ndarray) -> np.ndarray:
    """For every lane cell k, the distance d ≥ 1 to the next cell k + d before which a stop
    line lies (``lane_stop[lane, k + d] >= 0``), or NO_STOP: lets the vehicle update look
    up the one stop line within reach instead of testing every cell ahead."""
    out = np.full(lane_stop.shape, NO_STOP, np.int32)
    ks = np.arange(lane_stop.shape[1])
    for lane in range(lane_stop.shape[0]):
        stops = np.flatnonzero(lane_stop[lane] >= 0)
        nxt = np.searchsorted(stops, ks, side="right")   # the first stop line after each k
        ahead = nxt < len(stops)
        out[lane, ahead] = stops[nxt[ahead]] - ks[ahead]
    return out



NetArrays = namedtuple(
    "NetArrays",
    [
        "lane_cell",      # [lane, k] global cell id of the k-th cell along the lane (-1 past its end)
        "lane_len",       # [lane] number of cells
        "lane_stop",      # [lane, k] the stop line (an approach id, or a pocket's line) before cell k, else -1
        "lane_stop_ahead",  # [lane, k] cells from k to the next stop line ahead (lane_stop >= 0), else NO_STOP
        "lane_appr",      # [lane, k] approach whose incoming link holds cell k, else -1
        "lane_apprs",     # [lane, j] the approaches along the lane in driving order, -1 padded
        "lane_axis",      # [lane] 0 NS, 1 WE
        "lane_wrap",      # [lane] True for a ring road (tests): positions wrap, nobody exits
        "cell_link",      # [cell] link id, -1 for box cells
        "link_lane",      # [link] lane the link belongs to
        "link_entry",     # [link] entry id if the link is a network entry link, else -1
        "appr_int",       # [approach] intersection
        "appr_axis",      # [approach] 0 NS, 1 WE
        "appr_lane",      # [approach] lane
        "appr_stop",      # [approach] lane index of the first box cell (stop line just before it)
        "appr_box",       # [approach] junction cells its lane crosses after the stop line (the grid's box: 2)
        "appr_first",     # [approach] lane index of the first cell of its incoming link
        "appr_origin",    # [approach] lane index of cell 0 of the agents' view of it (core.detection): its stop line
                          # less the longest incoming link (Network.link_cells); appr_first where all are as long
        "appr_link_in",   # [approach] incoming link
        "appr_link_out",  # [approach] link right after the box
        "int_box",        # [intersection, k] global ids of its junction cells, -1 padded (the grid: NW, NE, SW, SE)
        "int_appr",       # [intersection, k] its approach ids, -1 padded; column k numbers its movements 3 k + τ
                          # (the grid: by direction, 4 i + d)
        # The actions of each intersection and what they serve (network data, so that a network
        # with more actions per intersection changes no kernel's shape):
        "int_n_actions",  # [intersection] number of actions m_i (the grid: 2, NS and WE)
        "act_appr",       # [intersection, action, k] approaches green under the action, -1 padded
        "act_wait",       # [intersection, action, k] approaches red under the action, -1 padded
        "appr_serving",   # [approach, action] True if the action (of the approach's intersection) serves it
        # Turning movements (module docstring): per approach and turn τ, and per movement μ = 3 d + τ.
        "lane_dir",       # [lane] travel direction of its first edge (0 S, 1 N, 2 E, 3 W; a lane may bend: a name)
        "appr_dir",       # [approach] travel direction of its lane
        "mv_lane",        # [approach, τ] lane the vehicle drives on after the box
        "mv_merge",       # [approach, τ] index on the approach's lane of the merge cell (NO_MERGE: straight; with
                          # pockets a left turn's is its taper, core.network.pockets)
        "mv_join",        # [approach, τ] index of the merge cell on the new lane
        "mv_exit",        # [approach, τ] global id of the first cell after the box (don't block the box)
        # Right of way, junction-local (issue 29): each junction is of a kind, each kind has its tables.
        "int_kind",       # [intersection] its kind: which row of the kind_* tables it reads
        "kind_conflict",  # [kind, μ, ν] True if the movements are foes there (their paths share a cell; different
                          # approaches); μ = 3 k + τ junction-local, k the approach's column in int_appr
        "kind_rank",      # [kind, μ] the order the gap rule takes the movements in, 0 first: every one that gives
                          # way after the one it gives way to (the paper's box: straight, then right, then left;
                          # core.network.compass.four_leg_priority); a cycle (right before left) broken by that order
        "kind_yield",     # [kind, μ, ν] True if μ gives way to its foe ν (core.network.junctions.right_of_way)
        "kind_stop",      # [kind] True at an all-way stop: every vehicle stops at the line, then first come, first go
        "stage_mv",       # [intersection, action, μ] True if the action (stage) shows the movement green
        "appr_green",     # [approach, action] bit τ set if the action shows the approach's turn τ green (7: all)
        "appr_plain",     # [approach] True if each action shows all of its movements or none, and one action at most
                          # serves it (two-phase): the agents' models need no vehicle's turn there
        # Stop lines (core.network.pockets): one per approach (line a), one per left-turn pocket (line n_approaches + a).
        "appr_pocket",    # [approach] its pocket's lane, -1 without pockets
        "int_lines",      # [intersection, k] its stop lines: the approaches', then the pockets'
        "line_dir",       # [line] travel direction at the line
        "line_appr",      # [line] the approach it belongs to
        # What each action shows on each line (core.network.stages.line_stage_tables; without pockets the approach tables):
        # the agents' and SOTL's view, one queue per line.
        "line_green",     # [line, action] appr_green of the turns the line carries (7: every one it carries)
        "line_serving",   # [line, action] True if the action shows the line any green
        "line_plain",     # [line] appr_plain of the line
        "act_line",       # [intersection, action, k] lines green under the action, -1 padded
        "act_line_wait",  # [intersection, action, k] lines red under the action, -1 padded
        # Movement ids (issue 29: the kernels read them, no compass arithmetic; core.network.compass.movement_ids):
        "line_mv",        # [line, τ] the movement of turn τ at the line (the grid's 3 d + τ)
        "lane_mv",        # [lane] the movement of the lane's vehicles that keep it through a box (without turns)
        "mv_turn",        # [μ] the turn τ of movement μ (0 straight, 1 left, 2 right)
    ],
    defaults=(None,) * 8,  # filled in by Network.grid / ring from the other tables
)


def identity_lines(int_appr: np.ndarray, appr_dir: np.ndarray) -> dict:
    """The stop-line tables of a network without pockets: one line per approach."""
    n_appr = int((np.asarray(int_appr) >= 0).sum())
    return {"appr_pocket": np.full(n_appr, -1, np.int32), "int_lines": np.asarray(int_appr).astype(np.int32),
            "line_dir": np.asarray(appr_dir).astype(np.int8), "line_appr": np.arange(n_appr, dtype=np.int32)}
