"""Builders of network descriptions (:mod:`core.network.description`): the paper's grid here;
the synthetic test networks (a T-junction, a five-arm junction, …) join it.

:func:`grid` writes the paper's network (SPEC §1) as a description, cell for cell the network
:meth:`core.network.Network.grid` builds: the same intersections (``J<i>``, i = r · cols + c,
row 0 the north edge), the same box cells (``J<i>:NW``, ``:NE``, ``:SW``, ``:SE``) at the same
drawing positions, every street cut into edges between boxes (``S<c>-<k>`` the k-th link of
column c southbound, ``N`` northbound, ``E<r>-<k>`` eastbound, ``W`` westbound; ``link_cells``
each), every movement a connection whose path is the box cells it crosses
(:func:`core.network.movement_paths`), the foes' priority (straight, then right, then left:
``kind_rank``) as yields, each stage set of :data:`core.network.STAGE_SETS` as each junction's
signal, and with pockets a second lane (lane 1, the left-turn pocket) on the last
``pocket_cells`` cells of every approach.
"""

from __future__ import annotations

from core.network.arrays import LEFT, TURN_NAMES
from core.network.compass import EASTBOUND, NORTHBOUND, SOUTHBOUND, TURNED, WESTBOUND, movement_paths
from core.network.stages import STAGE_SETS
from core.network.description import (
    Cell,
    Connection,
    Description,
    Edge,
    Junction,
    Lane,
    Program,
    Routing,
    Signal,
    Sink,
    Source,
    Stage,
    Transition,
    TurnRatio,
    Yield,
    lane_id,
)

BOX_CELLS = ("NW", "NE", "SW", "SE")     # box cell j = 2 · row + col inside the box
DIRECTION_LETTER = "SNEW"                # travel directions 0 … 3 (core.network.compass)


def _streets(rows: int, cols: int) -> list:
    """The directed streets as :meth:`Network.grid` orders its lanes: (direction, street,
    intersections in driving order)."""
    out = [(SOUTHBOUND, c, [r * cols + c for r in range(rows)]) for c in range(cols)]
    out += [(NORTHBOUND, c, [r * cols + c for r in reversed(range(rows))]) for c in range(cols)]
    out += [(EASTBOUND, r, [r * cols + c for c in range(cols)]) for r in range(rows)]
    out += [(WESTBOUND, r, [r * cols + c for c in reversed(range(cols))]) for r in range(rows)]
    return out


def _lane_xy(d: int, k: int, x0: int, width: int, height: int):
    """Drawing position of the k-th cell of a street's lane (x east, y south, in cells); ``x0``:
    the west column (north–south streets) or north row (west–east streets) of its boxes."""
    if d == SOUTHBOUND:
        return (x0, k)
    if d == NORTHBOUND:
        return (x0 + 1, height - 1 - k)
    if d == EASTBOUND:
        return (k, x0 + 1)
    return (width - 1 - k, x0)


def _links(name: str, given, n: int, link_cells: int) -> tuple:
    if given is None:
        return (int(link_cells),) * n
    given = tuple(int(v) for v in given)
    if len(given) != n or min(given) < 3:
        raise ValueError(f"{name}: {n} link lengths of at least 3 cells (got {list(given)})")
    return given


def grid(rows: int, cols: int, link_cells: int = 40, stages: str = "two-phase", pocket_cells: int = 0, *,
         q: float = 300.0, turn_left: float = 0.0, turn_right: float = 0.0, setup_time_s: int = 5,
         min_green_s: int = 5, cycle_s: int = 60, offset_we_s: int = 0, offset_ns_s: int = 0,
         we_links=None, ns_links=None) -> Description:
    """The paper's grid as a description (module docstring): ``q`` veh/h entering at every
    entry, ``turn_left`` / ``turn_right`` the turn shares at every approach, each junction's
    signal with the stages of ``stages``, a transition of ``setup_time_s`` all red between any
    two, ``min_green_s`` per stage and fixed time's equal-split program (``cycle_s``, offsets
    per column eastwards and per row southwards). Uneven blocks: ``we_links``, the cells of the
    ``cols`` + 1 links along every west–east street (west to east), and ``ns_links``, of the
    ``rows`` + 1 links along every north–south street (north to south); ``link_cells`` each by
    default (the paper's grid)."""
    if stages not in STAGE_SETS:
        raise ValueError(f"stages: one of {', '.join(STAGE_SETS)} (got {stages!r})")
    we = _links("we_links", we_links, cols + 1, link_cells)
    ns = _links("ns_links", ns_links, rows + 1, link_cells)
    shortest = min(we[:-1] + ns[:-1] + we[1:] + ns[1:]) if rows * cols else link_cells
    if not 0 <= pocket_cells < shortest:
        raise ValueError(f"pocket_cells: must be between 0 and the shortest link − 1 = {shortest - 1} "
                         f"(got {pocket_cells})")
    col_x = [sum(we[:c + 1]) + 2 * c for c in range(cols)]     # west column of each column's boxes
    row_y = [sum(ns[:r + 1]) + 2 * r for r in range(rows)]     # north row of each row's boxes
    width, height = sum(we) + 2 * cols, sum(ns) + 2 * rows
    n_int = rows * cols

    edges, approach, leaving = [], {}, {}     # approach[(i, d)] / leaving[(i, d)]: the edge into / out of i
    for d, street, ints in _streets(rows, cols):
        x0 = (col_x if d in (SOUTHBOUND, NORTHBOUND) else row_y)[street]
        lengths = {SOUTHBOUND: ns, NORTHBOUND: ns[::-1], EASTBOUND: we, WESTBOUND: we[::-1]}[d]
        for seg in range(len(ints) + 1):
            eid = f"{DIRECTION_LETTER[d]}{street}-{seg}"
            cells_here = lengths[seg]
            k0 = sum(lengths[:seg]) + 2 * seg
            shape = (_lane_xy(d, k0, x0, width, height), _lane_xy(d, k0 + cells_here - 1, x0, width, height))
            into = seg < len(ints)
            lanes = (Lane(), Lane(cells_here - pocket_cells)) if into and pocket_cells else (Lane(),)
            edges.append(Edge(eid, f"J{ints[seg - 1]}" if seg else None, f"J{ints[seg]}" if into else None,
                              cells_here, lanes, None, tuple(tuple(float(v) for v in p) for p in shape)))
            if into:
                approach[(ints[seg], d)] = eid
            if seg:
                leaving[(ints[seg - 1], d)] = eid

    paths = movement_paths()
    rank_of_turn = (0, 2, 1)                  # straight, then right, then left gives way (core.network)
    junctions, connections, signals, ratios = [], [], [], []
    for i in range(n_int):
        r, c = divmod(i, cols)
        jid = f"J{i}"
        cells = tuple(Cell(f"{jid}:{BOX_CELLS[j]}", (float(col_x[c] + j % 2), float(row_y[r] + j // 2)))
                      for j in range(4))
        x0, y0 = cells[0].position
        mine = {}                                  # (d, τ) → connection
        for d in range(4):
            for turn in range(3):
                lane_in = lane_id(approach[(i, d)], 1 if pocket_cells and turn == LEFT else 0)
                lane_out = lane_id(leaving[(i, TURNED[d][turn])], 0)
                mine[(d, turn)] = Connection(f"{lane_in}>{lane_out}", jid, lane_in, lane_out, TURN_NAMES[turn],
                                             tuple(f"{jid}:{BOX_CELLS[j]}" for j in paths[3 * d + turn]))
        connections.extend(mine.values())

        def rank(key):
            return (rank_of_turn[key[1]], key[0])

        yields = tuple(Yield(mine[a].id, mine[b].id) for a in sorted(mine) for b in sorted(mine)
                       if a[0] != b[0] and set(paths[3 * a[0] + a[1]]) & set(paths[3 * b[0] + b[1]])
                       and rank(a) > rank(b))
        junctions.append(Junction(jid, "signal", (x0 + 1.0, y0 + 1.0), cells,
                                  ((x0, y0), (x0 + 2.0, y0), (x0 + 2.0, y0 + 2.0), (x0, y0 + 2.0)), yields))
        foes_ahead = {(y.connection, y.to) for y in yields}
        stage_list = []
        for name, dirs, turns in STAGE_SETS[stages]:
            green = [mine[(d, t)].id for d in sorted(dirs) for t in sorted(turns)]
            permissive = [g for g in green if any((g, h) in foes_ahead for h in green)]
            stage_list.append(Stage(name, tuple(g for g in green if g not in permissive), tuple(permissive),
                                    min_green_s))
        names = [s.name for s in stage_list]
        transitions = tuple(Transition(a, b, setup_time_s) for a in names for b in names if a != b)
        m = len(names)
        program = Program(tuple(names), (cycle_s // m,) * (m - 1) + (cycle_s - (m - 1) * (cycle_s // m),),
                          (c * offset_we_s + r * offset_ns_s) % cycle_s)
        signals.append(Signal(f"S{i}", (jid,), tuple(stage_list), transitions, program))
        for d in range(4):
            shares = {TURN_NAMES[t]: s for t, s in enumerate((1.0 - turn_left - turn_right, turn_left, turn_right))}
            ratios.append(TurnRatio(approach[(i, d)], tuple((mine[(d, t)].id, shares[TURN_NAMES[t]])
                                                          for t in range(3))))

    entries = [e for e in edges if e.source is None]
    exits = [e for e in edges if e.target is None]
    return Description(
        name=(f"grid {rows}x{cols}, " + (f"{link_cells}-cell links" if set(we + ns) == {link_cells} else
                                          f"links {'-'.join(map(str, we))} west–east, {'-'.join(map(str, ns))} "
                                          "north–south") + f", {stages}" +
              (f", {pocket_cells}-cell pockets" if pocket_cells else "")),
        junctions=tuple(junctions), edges=tuple(edges), connections=tuple(connections), signals=tuple(signals),
        sources=tuple(Source(lane_id(e.id, 0), float(q)) for e in entries),
        sinks=tuple(Sink(lane_id(e.id, 0)) for e in exits),
        routing=Routing(turn_ratios=tuple(ratios)))
