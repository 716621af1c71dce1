"""Why a grid stands still: the wait-for graph of its vehicles and the cycles that lock it.

A run reports a gridlock (``gridlock_s``, :mod:`core.metrics`) when no vehicle moved for 300 s.
This module says why, from the state of a :class:`~core.simulation.Simulation` (a diagnostic,
not part of the step loop). Every standing vehicle waits for at most one other vehicle, by the
rules of :mod:`core.ca` read from the state:

- ``queue``: its next cell on its lane is occupied (the vehicle there; inside a box that may be
  a vehicle of the crossing lane);
- ``exit full``: it stands at a stop line and the first cell after the box on its movement's
  way is occupied (don't block the box);
- ``box held``: it stands at a stop line and the box holds a vehicle of a conflicting movement
  (the first such one, in box-cell order);
- ``taper``: a left turner at its lane's taper while its pocket's first cell is occupied;
- ``none``: none of these (free to move, or held by the signal or the gap rule only).

Each vehicle then has at most one successor, so the graph's cycles are found by following the
successors (:func:`lock_cycles`). In a lock every vehicle's chain ends in a cycle or at a
signal; a cycle closes only with turns (on straight routes every chain ends at an exit link,
which drains). Two kinds are told apart (``kind``):

- ``block``: no ``box held`` wait (``queue``, ``exit full``, ``taper``) — full
  links around one or more blocks, each front turning into the next full link;
- ``box``: the cycle passes a ``box held`` wait — a vehicle trapped in a box (its exit filled
  while it crossed, e.g. by the vehicle ahead of it on its own lane) keeps the conflicting
  movements out of that box, whose links then fill back into the cycle.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from core.network.arrays import LEFT

TURN_NAMES = ("straight", "left", "right")
DIRECTION_NAMES = "SNEW"  # lane_dir: 0 southbound, 1 northbound, 2 eastbound, 3 westbound
WAITS = ("none", "queue", "exit full", "box held", "taper")
NONE, QUEUE, EXIT_FULL, BOX_HELD, TAPER = range(len(WAITS))


@dataclass(frozen=True)
class Cycle:
    """One cycle of the wait-for graph: its vehicles (indices into ``Simulation.vehicles()``),
    the links they stand on, its kind, and the waits that are not plain queueing, in order
    (intersection, direction and turn of the waiting vehicle, the wait)."""

    vehicles: tuple
    links: tuple
    kind: str
    steps: tuple

    def to_dict(self) -> dict:
        return {"vehicles": len(self.vehicles), "links": len(self.links), "kind": self.kind,
                "steps": [list(s) for s in self.steps]}


def wait_for(sim) -> tuple[np.ndarray, np.ndarray]:
    """Per vehicle of ``sim.vehicles()``: the index of the vehicle it waits for (-1: none) and
    the wait (an index into :data:`WAITS`)."""
    net = sim.network.arrays
    v = sim.vehicles()
    occ_mv, turns = sim.world.tr.occ_mv, bool(sim.world.env.turns[0])
    n = len(v["lane"])
    at = {int(c): k for k, c in enumerate(v["cell"])}
    n_appr = len(net.appr_int)
    succ, wait = np.full(n, -1, np.int64), np.zeros(n, np.int64)
    for k in range(n):
        lane, pos = int(v["lane"][k]), int(v["pos"][k])
        if pos + 1 >= int(net.lane_len[lane]):
            continue
        ahead = int(net.lane_cell[lane, pos + 1])
        if ahead in at:
            succ[k], wait[k] = at[ahead], QUEUE
            continue
        mv = int(v["movement"][k])
        a = int(net.lane_appr[lane, pos])
        if a >= 0 and net.appr_pocket[a] >= 0 and int(net.mv_turn[mv]) == LEFT and pos == int(net.mv_merge[a, LEFT]):
            first = int(net.lane_cell[int(net.appr_pocket[a]), 0])
            if first in at:
                succ[k], wait[k] = at[first], TAPER
            continue
        line = int(net.lane_stop[lane, pos + 1])
        if line < 0:
            continue
        a = line if line < n_appr else int(net.line_appr[line])
        turn = LEFT if line >= n_appr else int(net.mv_turn[mv])   # a pocket's line serves its left turn
        exit_cell = int(net.mv_exit[a, turn])
        if exit_cell in at:
            succ[k], wait[k] = at[exit_cell], EXIT_FULL
            continue
        mu = int(net.line_mv[a, turn])
        for cell in net.int_box[int(net.appr_int[a])]:
            j = at.get(int(cell), -1)
            if j < 0:
                continue
            # the occupant's movement as the CA reads it (stopline_open): occ_mv with turns, else straight
            nu = int(occ_mv[int(cell)]) if turns else int(net.lane_mv[int(v["lane"][j])])
            if net.kind_conflict[int(net.int_kind[int(net.appr_int[a])]), mu, nu]:
                succ[k], wait[k] = j, BOX_HELD
                break
    return succ, wait


def held_at_lines(sim, wait: np.ndarray) -> int:
    """Vehicles standing at a stop line that wait for no vehicle (:func:`wait_for`'s ``none``):
    held by the signal (or the gap rule) alone."""
    net = sim.network.arrays
    v = sim.vehicles()
    ahead = np.minimum(v["pos"] + 1, net.lane_stop.shape[1] - 1)
    at_line = net.lane_stop[v["lane"], ahead] >= 0
    return int(np.sum(at_line & (wait == NONE) & (v["vel"] == 0)))


def lock_cycles(sim) -> list[Cycle]:
    """The cycles of the wait-for graph (:func:`wait_for`) in the state of ``sim`` now."""
    net = sim.network.arrays
    v = sim.vehicles()
    succ, wait = wait_for(sim)
    box_of = {int(c): i for i in range(net.int_box.shape[0]) for c in net.int_box[i] if c >= 0}
    pocket_of = {int(p): a for a, p in enumerate(net.appr_pocket) if p >= 0}
    state = np.zeros(len(succ), np.int8)   # 0 unseen, 1 on the current walk, 2 done
    cycles = []
    for start in range(len(succ)):
        walk, x = [], start
        while x >= 0 and state[x] == 0:
            state[x] = 1
            walk.append(x)
            x = int(succ[x])
        if x >= 0 and state[x] == 1:
            members = walk[walk.index(x):]
            cycles.append(_describe(members, v, wait, net, box_of, pocket_of))
        for y in walk:
            state[y] = 2
    return cycles


def _describe(members, v, wait, net, box_of, pocket_of) -> Cycle:
    links, steps = [], []
    for k in members:
        cell = int(v["cell"][k])
        if cell not in box_of:
            link = int(net.cell_link[cell])
            if link not in links:
                links.append(link)
        if wait[k] != QUEUE or cell in box_of:
            lane, pos = int(v["lane"][k]), int(v["pos"][k])
            a = int(net.lane_appr[lane, pos]) if lane not in pocket_of else pocket_of[lane]
            where = box_of[cell] if cell in box_of else (int(net.appr_int[a]) if a >= 0 else -1)
            heading = net.appr_dir[a] if a >= 0 else net.lane_dir[lane]   # where it is: a lane may bend
            steps.append((where, DIRECTION_NAMES[int(heading)], TURN_NAMES[int(net.mv_turn[int(v["movement"][k])])],
                          "in box" if cell in box_of and wait[k] == QUEUE else WAITS[int(wait[k])]))
    kind = "box" if any(wait[k] == BOX_HELD for k in members) else "block"
    return Cycle(vehicles=tuple(int(k) for k in members), links=tuple(links), kind=kind, steps=tuple(steps))


__all__ = ["Cycle", "WAITS", "wait_for", "held_at_lines", "lock_cycles"]
