"""Synthetic networks that are not grids, written as descriptions (issue 29, item 7): the test
fixtures and examples of junctions of any shape.

One general construction serves them all (:func:`network`): junctions at positions, roads
between them (two-way or one-way, of any length and lane count) and roads to the border. A
junction's cells are a *ring*, one cell per arm at the arm's mouth, in the order of the arms
around the junction (clockwise on the map under right-hand traffic, counter-clockwise under
left-hand); a movement from arm a to the arm k places further round crosses the k ring cells
from a's on (:func:`ring_path`): on a four-arm junction a right turn crosses one cell, a
straight two and a left three, as in the paper's 2 × 2 box. The turn's name comes from the
change of heading (within 45° straight). Two movements are foes when their
paths share a cell. The right of way follows the junction's kind:

* ``signal``: foes give way by turn (straight, then the near-side turn, then the far-side one;
  then by arm), and the
  signal shows opposite arms together on a four-arm junction, one arm at a time otherwise;
* ``priority``: the minor arms (``minor``) give way to the major ones, then by turn;
* ``unregulated``: priority with every arm major (foes still give way: never "ignore foes");
* ``right_before_left`` and ``all_way_stop``: no yields in the data; their rule is the kind's.
"""

from __future__ import annotations

import math
from typing import Optional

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

# who gives way among foes, by turn: straight first, then the near-side turn, then the far-side one
TURN_RANK = {"right": {"straight": 0, "right": 1, "left": 2, "uturn": 3},
             "left": {"straight": 0, "left": 1, "right": 2, "uturn": 3}}


def ring_path(a: int, b: int, n: int, prefix: str) -> tuple:
    """The ring cells crossed from arm ``a`` to arm ``b`` of an ``n``-arm ring junction."""
    k = (b - a) % n or n
    return tuple(f"{prefix}:{(a + s) % n}" for s in range(k))


def _direction(arm_in: float, arm_out: float) -> str:
    """The turn, as people name it, from the arm at map angle ``arm_in`` to the arm at
    ``arm_out`` (degrees clockwise from east: y runs south): the change of heading."""
    delta = (arm_out - (arm_in + 180.0) + 180.0) % 360.0 - 180.0
    if abs(delta) <= 45.0:
        return "straight"
    if abs(delta) >= 170.0:
        return "uturn"
    return "right" if delta > 0 else "left"


def network(name: str, junctions: dict, roads: list, *, drive: str = "right", rate_veh_h: float = 300.0,
            minor: Optional[dict] = None, joined: Optional[list] = None, setup_time_s: int = 5,
            min_green_s: int = 5) -> Description:
    """A description from ``junctions`` (id → (kind, (x, y))) and ``roads``: tuples ``(a, b,
    cells, lanes, one_way)`` where ``a`` / ``b`` are junction ids or border points (x, y);
    ``lanes`` is a lane count or a tuple of lane starts (a turn lane opening along the edge).
    ``minor``: priority junction → its minor neighbours (junction ids or border points);
    ``joined``: lists of signal junctions that one signal controls."""
    minor = minor or {}
    edges, cells_at = [], {}
    arms = {j: [] for j in junctions}           # junction → [(angle, neighbour key)]

    def key(end):
        return end if isinstance(end, str) else tuple(end)

    def pos(end):
        return junctions[end][1] if isinstance(end, str) else tuple(end)

    for a, b, cells, lanes, one_way in roads:
        starts = tuple(lanes) if isinstance(lanes, tuple) else (0,) * lanes
        for src, dst in ((a, b),) if one_way else ((a, b), (b, a)):
            eid = f"{src if isinstance(src, str) else 'in'}-{dst if isinstance(dst, str) else 'out'}" \
                  f"{len(edges)}"
            p0, p1 = pos(src), pos(dst)
            # a lane that opens along the edge is a turn lane before its junction: none on a road out of the network
            mine = starts if isinstance(dst, str) else tuple(s for s in starts if s == 0)
            edges.append(Edge(eid, src if isinstance(src, str) else None, dst if isinstance(dst, str) else None,
                              cells, tuple(Lane(s) for s in mine), None,
                              (tuple(map(float, p0)), tuple(map(float, p1)))))
        for here, there in ((a, b), (b, a)):
            if isinstance(here, str):
                dx, dy = pos(there)[0] - pos(here)[0], pos(there)[1] - pos(here)[1]
                angle = math.degrees(math.atan2(dy, dx)) % 360.0      # clockwise on the map (y south)
                # the ring runs the way a vehicle turns to its nearest exit: counter-clockwise under
                # right-hand traffic (the first arm round is a right turn), clockwise under left-hand
                arms[here].append(((-angle) % 360.0 if drive == "right" else angle, angle, key(there)))

    out_junctions, connections, signals, ratios = [], [], [], []
    by_arm, angle_of = {}, {}
    for j, (kind, (x, y)) in junctions.items():
        ring = sorted(arms[j])
        order = [k for _, _, k in ring]
        n = len(order)

        def mouth(k, ring=ring, n=n):
            """Between arm k and the next one round: where arm k's incoming lane meets the junction."""
            a0, a1 = ring[k][1], ring[(k + 1) % n][1]
            mid = a0 + (((a1 - a0) % 360.0) / 2 if n > 1 else 0.0) * (-1 if drive == "right" else 1)
            return (x + 0.7 * math.cos(math.radians(mid)), y + 0.7 * math.sin(math.radians(mid)))

        cells_at[j] = tuple(Cell(f"{j}:{k}", mouth(k)) for k in range(n))
        by_arm[j] = order
        angle_of[j] = [angle for _, angle, _ in ring]
    for j, (kind, _) in junctions.items():
        order, n, mine = by_arm[j], len(by_arm[j]), []
        into = [e for e in edges if e.target == j]
        for e in into:
            a = order.index(key(e.source) if e.source else _border(e, j))
            for f in (f for f in edges if f.source == j):
                b = order.index(key(f.target) if f.target else _border(f, j))
                k = (b - a) % n or n
                if k == n and n > 1:
                    continue                     # no U-turns
                direction = _direction(angle_of[j][a], angle_of[j][b])
                far = "left" if drive == "right" else "right"     # the turn across the oncoming traffic
                lane = len(e.lanes) - 1 if direction == far and len(e.lanes) > 1 else 0
                mine.append((a, direction, Connection(f"{lane_id(e.id, lane)}>{lane_id(f.id, 0)}", j,
                                                      lane_id(e.id, lane), lane_id(f.id, 0), direction,
                                                      ring_path(a, b, n, j))))
        connections.extend(c for _, _, c in mine)
        major = set(order) - {key(m) for m in minor.get(j, ())}

        def rank(item, major=major, order=order):
            a, direction, _ = item
            return (order[a] not in major, TURN_RANK[drive][direction], a)

        yields = () if kind in ("right_before_left", "all_way_stop") else tuple(
            Yield(p[2].id, q[2].id) for p in mine for q in mine
            if p[0] != q[0] and set(p[2].path) & set(q[2].path) and rank(p) > rank(q))
        x, y = junctions[j][1]
        out_junctions.append(Junction(j, kind, (float(x), float(y)), cells_at[j],
                                      tuple((x + 1.0 * math.cos(math.radians(45 + 90 * s)),
                                             y + 1.0 * math.sin(math.radians(45 + 90 * s))) for s in range(4)),
                                      yields))
        for e in into:
            mine_e = [c for _, _, c in mine if c.from_lane.startswith(f"{e.id}_")]
            if mine_e:
                ratios.append(TurnRatio(e.id, tuple((c.id, round(1.0 / len(mine_e), 12)) for c in mine_e)))
    for group in _signal_groups(junctions, joined):
        signals.append(_signal(group, out_junctions, connections, by_arm, setup_time_s, min_green_s))
    return Description(name, tuple(out_junctions), tuple(edges), tuple(connections), tuple(signals),
                       tuple(Source(lane_id(e.id, 0), float(rate_veh_h)) for e in edges if e.source is None),
                       tuple(Sink(lane_id(e.id, 0)) for e in edges if e.target is None),
                       Routing(turn_ratios=tuple(ratios)), drive=drive)


def _border(edge, j):
    """The arm key of a border edge at junction ``j``: the border point its shape starts or ends at."""
    return tuple(edge.shape[0]) if edge.target == j else tuple(edge.shape[-1])


def _signal_groups(junctions, joined):
    grouped = [list(g) for g in (joined or ())]
    inside = {j for g in grouped for j in g}
    return grouped + [[j] for j, (kind, _) in junctions.items() if kind == "signal" and j not in inside]


def _signal(group, junctions, connections, by_arm, setup_time_s, min_green_s):
    """A signal over ``group``: per junction, opposite arms together on four arms, else one arm
    per stage; joined junctions show their k-th stages together."""
    per_junction = []
    for j in group:
        order = by_arm[j]
        n = len(order)
        arm_sets = [(0, 2), (1, 3)] if n == 4 else [(a,) for a in range(n)]
        mine = [c for c in connections if c.junction == j]
        per_junction.append([[c for c in mine if int(c.path[0].rsplit(":", 1)[1]) in arms] for arms in arm_sets])
    yields = {(y.connection, y.to) for jn in junctions if jn.id in group for y in jn.yields}
    stages = []
    for k in range(max(len(p) for p in per_junction)):
        green = [c.id for p in per_junction for c in (p[k] if k < len(p) else [])]
        permissive = [g for g in green if any((g, h) in yields for h in green)]
        stages.append(Stage(f"stage{k}", tuple(g for g in green if g not in permissive), tuple(permissive),
                            min_green_s))
    names = [s.name for s in stages]
    return Signal(f"signal-{'+'.join(group)}", tuple(group), tuple(stages),
                  tuple(Transition(a, b, setup_time_s) for a in names for b in names if a != b),
                  Program(tuple(names), (30,) * len(names)))


# -- the fixtures (docs/network.md) -------------------------------------------------------------
def t_junction() -> Description:
    """A priority T: the major road west–east, the minor road from the south gives way."""
    return network("T-junction", {"T": ("priority", (0, 0))},
                   [((-30, 0), "T", 30, 1, False), ("T", (30, 0), 30, 1, False), ((0, 30), "T", 30, 1, False)],
                   minor={"T": [(0, 30)]})


def five_arm() -> Description:
    """A signalled five-arm junction, one arm per stage."""
    arms = [(round(30 * math.cos(math.radians(72 * k - 90))), round(30 * math.sin(math.radians(72 * k - 90))))
            for k in range(5)]
    return network("five-arm junction", {"F": ("signal", (0, 0))}, [(p, "F", 30, 1, False) for p in arms])


def one_way_pair() -> Description:
    """Two parallel one-way streets (southbound, northbound) crossing a two-way street."""
    return network("one-way pair", {"A": ("signal", (0, 0)), "B": ("signal", (20, 0))},
                   [((0, -30), "A", 30, 1, True), ("A", (0, 30), 30, 1, True),
                    ((20, 30), "B", 30, 1, True), ("B", (20, -30), 30, 1, True),
                    ((-30, 0), "A", 30, 1, False), ("A", "B", 20, 1, False), ("B", (50, 0), 30, 1, False)])


def mixed_lengths() -> Description:
    """A corridor of three signals with links of 12, 40 and 25 cells."""
    return network("mixed lengths", {"A": ("signal", (0, 0)), "B": ("signal", (12, 0)), "C": ("signal", (52, 0))},
                   [((-20, 0), "A", 20, 1, False), ("A", "B", 12, 1, False), ("B", "C", 40, 1, False),
                    ("C", (77, 0), 25, 1, False)] +
                   [((x, -20), j, 20, 1, False) for j, x in (("A", 0), ("B", 12), ("C", 52))] +
                   [(j, (x, 20), 20, 1, False) for j, x in (("A", 0), ("B", 12), ("C", 52))])


def split_approach() -> Description:
    """A signalled cross whose approaches have a left-turn lane opening 10 cells before the junction."""
    return network("two-lane approach with a turn lane", {"X": ("signal", (0, 0))},
                   [(p, "X", 30, (0, 20), False) for p in ((0, -30), (30, 0), (0, 30), (-30, 0))])


def priority_beside_right_before_left() -> Description:
    """A priority junction and a right-before-left one, 15 cells apart."""
    return network("priority beside right-before-left",
                   {"P": ("priority", (0, 0)), "R": ("right_before_left", (15, 0))},
                   [((-25, 0), "P", 25, 1, False), ("P", "R", 15, 1, False), ("R", (40, 0), 25, 1, False),
                    ((0, -25), "P", 25, 1, False), ((0, 25), "P", 25, 1, False),
                    ((15, -25), "R", 25, 1, False), ((15, 25), "R", 25, 1, False)],
                   minor={"P": [(0, -25), (0, 25)]})


def joined_signal() -> Description:
    """One signal for two junctions 3 cells apart (a divided road's two carriageways)."""
    return network("one signal, two joined junctions", {"W": ("signal", (0, 0)), "E": ("signal", (3, 0))},
                   [((-30, 0), "W", 30, 1, False), ("W", "E", 3, 1, False), ("E", (33, 0), 30, 1, False),
                    ((0, -30), "W", 30, 1, False), ((0, 30), "W", 30, 1, False),
                    ((3, -30), "E", 30, 1, False), ((3, 30), "E", 30, 1, False)], joined=[["W", "E"]])


def left_hand() -> Description:
    """A signalled cross under left-hand traffic."""
    return network("left-hand traffic", {"X": ("signal", (0, 0))},
                   [(p, "X", 30, 1, False) for p in ((0, -30), (30, 0), (0, 30), (-30, 0))], drive="left")


def skewed_cross() -> Description:
    """A signalled cross of two diagonal roads, each bending 10° through the junction across a
    compass line (45°): straight lanes whose compass heading changes on the way."""
    return network("a skewed cross", {"X": ("signal", (0, 0))},
                   [((-25, 21), "X", 30, 1, False), ((21, -25), "X", 30, 1, False), ((-22, -24), "X", 30, 1, False),
                    ((24, 22), "X", 30, 1, False)])


def t_beside_cross() -> Description:
    """A three-arm signal (a T, three stages) beside a four-arm one (two stages), 30 cells apart:
    signals of different sizes and stage counts in one network."""
    return network("a T beside a cross", {"T": ("signal", (0, 0)), "X": ("signal", (30, 0))},
                   [((-25, 0), "T", 25, 1, False), ((0, 25), "T", 25, 1, False), ("T", "X", 30, 1, False),
                    ((30, -25), "X", 25, 1, False), ((30, 25), "X", 25, 1, False), ("X", (55, 0), 25, 1, False)])


def corridor_with_nodes() -> Description:
    """A signalled cross whose east road passes two nodes that only join edges (a priority node
    and a right-before-left one, each with one road in and one out per direction), then bends
    south: the compiler folds both away into one road."""
    return network("a corridor with nodes", {"X": ("signal", (0, 0)), "N1": ("priority", (20, 0)),
                                             "N2": ("right_before_left", (35, 5))},
                   [((-25, 0), "X", 25, 1, False), ((0, -25), "X", 25, 1, False), ((0, 25), "X", 25, 1, False),
                    ("X", "N1", 20, 1, False), ("N1", "N2", 15, 1, False), ("N2", (35, 30), 25, 1, False)])


def all_way_stop() -> Description:
    """A four-arm all-way stop."""
    return network("all-way stop", {"X": ("all_way_stop", (0, 0))},
                   [(p, "X", 25, 1, False) for p in ((0, -25), (25, 0), (0, 25), (-25, 0))])


FIXTURES = {f.__name__: f for f in (t_junction, five_arm, one_way_pair, mixed_lengths, split_approach,
                                    priority_beside_right_before_left, joined_signal, left_hand, all_way_stop,
                                    skewed_cross, t_beside_cross, corridor_with_nodes)}
