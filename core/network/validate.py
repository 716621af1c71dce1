"""Reading and checking a network description (:mod:`core.network.description`).

:func:`parse` turns the JSON form into the dataclasses and refuses what the JSON Schema
(``core/network/schema.json``) refuses — a missing or unknown key, a wrong type, a number out
of range — and :func:`check` the rules between elements that a schema cannot say: unique ids,
references to lanes, junctions, cells, connections and stages that exist, connections that
leave and reach the junction they cross, foes that yield acyclically, shares that sum to at
most 1, routes whose edges are joined. Every refusal is a :class:`DescriptionError` whose
``field`` names the element (``network.connections[3]`` with its id) and whose message the
rule, so a user finds the line of their file.
"""

from __future__ import annotations

from typing import Any

from core.network.description import (
    DIRECTIONS,
    DRIVES,
    FORMAT,
    JUNCTION_KINDS,
    VERSION,
    Cell,
    Connection,
    Description,
    Edge,
    Junction,
    Lane,
    Program,
    Route,
    Routing,
    Signal,
    Sink,
    Source,
    Stage,
    Transition,
    TurnRatio,
    Yield,
)
from core.params import ConfigError

MAX_CELLS = 100_000     # cells of one edge
MAX_LANES = 8           # lanes of one edge
MAX_SPEED = 5           # cells per step


class DescriptionError(ConfigError):
    """A network description breaks a rule; ``field`` names the element (``network.edges[2]``)."""

    def __reduce__(self):
        return (DescriptionError, (self.field, self.message))


def _fail(where: str, message: str):
    raise DescriptionError(f"network.{where}" if where else "network", message)


class UnsupportedNetwork(DescriptionError):
    """A valid description that today's kernels cannot run (:mod:`core.network.compiler`);
    ``field`` names the element, the message the limit."""

    def __reduce__(self):
        return (UnsupportedNetwork, (self.field, self.message))


def unsupported(where: str, message: str):
    """Refuse a valid description beyond today's kernels, naming the element ``where``."""
    raise UnsupportedNetwork(f"network.{where}" if where else "network", message)


# -- parse: the JSON form → dataclasses (the schema's rules) -----------------------------------
def _obj(value, where, required, optional=()):
    if not isinstance(value, dict):
        _fail(where, f"must be an object (got {type(value).__name__})")
    unknown = sorted(set(value) - set(required) - set(optional))
    if unknown:
        _fail(where, f"unknown key {unknown[0]!r} (allowed: {', '.join(sorted({*required, *optional}))})")
    missing = [k for k in required if k not in value]
    if missing:
        _fail(where, f"missing key {missing[0]!r}")
    return value


def _list(value, where):
    if not isinstance(value, list):
        _fail(where, f"must be an array (got {type(value).__name__})")
    return value


def _str(value, where):
    if not isinstance(value, str) or not value:
        _fail(where, f"must be a non-empty string (got {value!r})")
    return value


def _int(value, where, lo, hi=None):
    if isinstance(value, bool) or not isinstance(value, int) or value < lo or (hi is not None and value > hi):
        _fail(where, f"must be an integer {'≥ ' + str(lo) if hi is None else f'between {lo} and {hi}'} (got {value!r})")
    return value


def _num(value, where, lo, hi):
    if isinstance(value, bool) or not isinstance(value, (int, float)) or not lo <= value <= hi:
        _fail(where, f"must be a number between {lo} and {hi} (got {value!r})")
    return float(value)


def _choice(value, where, options):
    if value not in options:
        _fail(where, f"must be one of {', '.join(options)} (got {value!r})")
    return value


def _point(value, where):
    if not isinstance(value, list) or len(value) != 2:
        _fail(where, f"must be a point [x, y] (got {value!r})")
    return tuple(_num(v, f"{where}[{k}]", -1e9, 1e9) for k, v in enumerate(value))


def _points(value, where):
    return tuple(_point(p, f"{where}[{k}]") for k, p in enumerate(_list(value, where)))


def _ids(value, where):
    return tuple(_str(v, f"{where}[{k}]") for k, v in enumerate(_list(value, where)))


def _items(data, key, parse_one):
    return tuple(parse_one(v, f"{key}[{k}]") for k, v in enumerate(_list(data.get(key, []), key)))


def _junction(v, w):
    _obj(v, w, ("id", "kind", "position"), ("cells", "outline", "yields"))
    cells = tuple(Cell(_str(_obj(c, f"{w}.cells[{k}]", ("id", "position"))["id"], f"{w}.cells[{k}].id"),
                       _point(c["position"], f"{w}.cells[{k}].position"))
                  for k, c in enumerate(_list(v.get("cells", []), f"{w}.cells")))
    yields = tuple(Yield(_str(_obj(y, f"{w}.yields[{k}]", ("connection", "to"))["connection"], f"{w}.yields[{k}]"),
                         _str(y["to"], f"{w}.yields[{k}].to"))
                   for k, y in enumerate(_list(v.get("yields", []), f"{w}.yields")))
    return Junction(_str(v["id"], f"{w}.id"), _choice(v["kind"], f"{w}.kind", JUNCTION_KINDS),
                    _point(v["position"], f"{w}.position"), cells, _points(v.get("outline", []), f"{w}.outline"),
                    yields)


def _edge(v, w):
    _obj(v, w, ("id", "from", "to", "cells"), ("lanes", "speed", "shape"))
    ends = [None if v[k] is None else _str(v[k], f"{w}.{k}") for k in ("from", "to")]
    lanes = tuple(Lane(_int(_obj(ln, f"{w}.lanes[{k}]", (), ("start",)).get("start", 0), f"{w}.lanes[{k}].start", 0))
                  for k, ln in enumerate(_list(v.get("lanes", [{}]), f"{w}.lanes")))
    if not lanes:
        _fail(f"{w}.lanes", "an edge has at least one lane")
    speed = v.get("speed")
    return Edge(_str(v["id"], f"{w}.id"), ends[0], ends[1], _int(v["cells"], f"{w}.cells", 1, MAX_CELLS), lanes,
                None if speed is None else _int(speed, f"{w}.speed", 1, MAX_SPEED),
                _points(v.get("shape", []), f"{w}.shape"))


def _connection(v, w):
    _obj(v, w, ("id", "junction", "from_lane", "to_lane", "direction", "path"))
    return Connection(_str(v["id"], f"{w}.id"), _str(v["junction"], f"{w}.junction"),
                      _str(v["from_lane"], f"{w}.from_lane"), _str(v["to_lane"], f"{w}.to_lane"),
                      _choice(v["direction"], f"{w}.direction", DIRECTIONS), _ids(v["path"], f"{w}.path"))


def _stage(v, w):
    _obj(v, w, ("name", "green"), ("permissive", "min_green_s", "max_green_s"))
    top = v.get("max_green_s")
    return Stage(_str(v["name"], f"{w}.name"), _ids(v["green"], f"{w}.green"),
                 _ids(v.get("permissive", []), f"{w}.permissive"), _int(v.get("min_green_s", 5), f"{w}.min_green_s", 0),
                 None if top is None else _int(top, f"{w}.max_green_s", 1))


def _signal(v, w):
    _obj(v, w, ("id", "junctions", "stages"), ("transitions", "program"))
    transitions = tuple(
        Transition(_str(_obj(t, f"{w}.transitions[{k}]", ("from", "to", "time_s"), ("kept_green",))["from"],
                        f"{w}.transitions[{k}].from"), _str(t["to"], f"{w}.transitions[{k}].to"),
                   _int(t["time_s"], f"{w}.transitions[{k}].time_s", 0),
                   _ids(t.get("kept_green", []), f"{w}.transitions[{k}].kept_green"))
        for k, t in enumerate(_list(v.get("transitions", []), f"{w}.transitions")))
    program = None
    if v.get("program") is not None:
        p = _obj(v["program"], f"{w}.program", ("order", "green_s"), ("offset_s",))
        program = Program(_ids(p["order"], f"{w}.program.order"),
                          tuple(_int(g, f"{w}.program.green_s[{k}]", 1) for k, g in
                                enumerate(_list(p["green_s"], f"{w}.program.green_s"))),
                          _int(p.get("offset_s", 0), f"{w}.program.offset_s", 0))
    return Signal(_str(v["id"], f"{w}.id"), _ids(v["junctions"], f"{w}.junctions"),
                  tuple(_stage(s, f"{w}.stages[{k}]") for k, s in enumerate(_list(v["stages"], f"{w}.stages"))),
                  transitions, program)


def _source(v, w):
    _obj(v, w, ("lane", "rate_veh_h"), ("position",))
    return Source(_str(v["lane"], f"{w}.lane"), _num(v["rate_veh_h"], f"{w}.rate_veh_h", 0, 3600),
                  _int(v.get("position", 0), f"{w}.position", 0))


def _sink(v, w):
    _obj(v, w, ("lane",), ("position",))
    pos = v.get("position")
    return Sink(_str(v["lane"], f"{w}.lane"), None if pos is None else _int(pos, f"{w}.position", 0))


def _routing(v, w):
    _obj(v, w, (), ("turn_ratios", "routes"))
    ratios = []
    for k, r in enumerate(_list(v.get("turn_ratios", []), f"{w}.turn_ratios")):
        _obj(r, f"{w}.turn_ratios[{k}]", ("edge", "shares"))
        shares = r["shares"]
        if not isinstance(shares, dict):
            _fail(f"{w}.turn_ratios[{k}].shares", "must be an object: connection id → share")
        ratios.append(TurnRatio(_str(r["edge"], f"{w}.turn_ratios[{k}].edge"),
                                tuple((c, _num(s, f"{w}.turn_ratios[{k}].shares.{c}", 0, 1)) for c, s in shares.items())))
    routes = tuple(Route(_ids(_obj(r, f"{w}.routes[{k}]", ("edges", "share"))["edges"], f"{w}.routes[{k}].edges"),
                         _num(r["share"], f"{w}.routes[{k}].share", 0, 1))
                   for k, r in enumerate(_list(v.get("routes", []), f"{w}.routes")))
    return Routing(tuple(ratios), routes)


def parse(data: Any) -> Description:
    """The dataclasses of a description's JSON form; refuses what the schema refuses."""
    keys = ("name", "junctions", "edges", "connections")
    _obj(data, "", ("format", "version", *keys), ("signals", "sources", "sinks", "routing", "drive", "cell_m"))
    if data["format"] != FORMAT:
        _fail("format", f"must be {FORMAT!r} (got {data['format']!r})")
    if data["version"] != VERSION:
        _fail("version", f"must be {VERSION} (got {data['version']!r})")
    return Description(
        name=_str(data["name"], "name"),
        junctions=_items(data, "junctions", _junction), edges=_items(data, "edges", _edge),
        connections=_items(data, "connections", _connection), signals=_items(data, "signals", _signal),
        sources=_items(data, "sources", _source), sinks=_items(data, "sinks", _sink),
        routing=_routing(data.get("routing", {}), "routing"),
        drive=_choice(data.get("drive", "right"), "drive", DRIVES), cell_m=_num(data.get("cell_m", 7.5), "cell_m", 0.5, 50))


def load(data: Any) -> Description:
    """A description from its JSON form (:meth:`Description.to_dict`), parsed and checked: a
    :class:`DescriptionError` names the element and the rule it breaks."""
    description = parse(data)
    check(description)
    return description


# -- check: the rules between elements ---------------------------------------------------------
def _unique(items, key, where):
    seen = {}
    for k, item in enumerate(items):
        name = getattr(item, key)
        if name in seen:
            _fail(f"{where}[{k}]", f"{key} {name!r} is used twice (also {where}[{seen[name]}])")
        seen[name] = k
    return seen


def _name(where, k, item):
    return f"{where}[{k}] {getattr(item, 'id', getattr(item, 'name', ''))!r}"


def check(d: Description) -> None:
    """Every rule between the elements of ``d``; the first one broken raises :class:`DescriptionError`."""
    junctions = _unique(d.junctions, "id", "junctions")
    edges = _unique(d.edges, "id", "edges")
    _unique(d.connections, "id", "connections")
    _unique(d.signals, "id", "signals")
    lanes = d.lanes()
    cells_of = {}
    for k, j in enumerate(d.junctions):
        _unique(j.cells, "id", f"junctions[{k}].cells")
        cells_of[j.id] = {c.id for c in j.cells}
    for k, e in enumerate(d.edges):
        where = _name("edges", k, e)
        for end, junction in (("from", e.source), ("to", e.target)):
            if junction is not None and junction not in junctions:
                _fail(where, f"{end}: no junction {junction!r}")
        if e.source is None and e.target is None:
            _fail(where, "joins no junction (from and to are both null)")
        for n, lane in enumerate(e.lanes):
            if lane.start >= e.cells:
                _fail(f"{where}.lanes[{n}].start", f"must be below the edge's {e.cells} cells (got {lane.start})")
    conn = {c.id: c for c in d.connections}
    for k, c in enumerate(d.connections):
        where = _name("connections", k, c)
        if c.junction not in junctions:
            _fail(where, f"junction: no junction {c.junction!r}")
        for end in ("from_lane", "to_lane"):
            if getattr(c, end) not in lanes:
                _fail(where, f"{end}: no lane {getattr(c, end)!r}")
        if lanes[c.from_lane][0].target != c.junction:
            _fail(where, f"from_lane {c.from_lane!r} does not reach junction {c.junction!r}")
        if lanes[c.to_lane][0].source != c.junction:
            _fail(where, f"to_lane {c.to_lane!r} does not leave junction {c.junction!r}")
        if not c.path:
            _fail(where, "path: a connection crosses at least one junction cell")
        if len(set(c.path)) != len(c.path):
            _fail(where, "path: a cell is crossed twice")
        for cell in c.path:
            if cell not in cells_of[c.junction]:
                _fail(where, f"path: no cell {cell!r} in junction {c.junction!r}")
    for k, j in enumerate(d.junctions):
        _check_yields(j, k, conn)
    signalled = {}
    for k, s in enumerate(d.signals):
        _check_signal(s, k, junctions, d.junctions, conn, signalled)
    for k, j in enumerate(d.junctions):
        if j.kind == "signal" and j.id not in signalled:
            _fail(_name("junctions", k, j), "is a signal junction, but no signal controls it")
        if j.kind != "signal" and j.id in signalled:
            _fail(_name("junctions", k, j), f"is {j.kind!r}, but signal {signalled[j.id]!r} controls it")
    for key, items in (("sources", d.sources), ("sinks", d.sinks)):
        for k, s in enumerate(items):
            if s.lane not in lanes:
                _fail(f"{key}[{k}].lane", f"no lane {s.lane!r}")
            edge, n = lanes[s.lane]
            length = edge.cells - edge.lanes[n].start
            if s.position is not None and s.position >= length:
                _fail(f"{key}[{k}].position", f"must be below the lane's {length} cells (got {s.position})")
    _check_routing(d.routing, lanes, conn, edges, d)


def _check_yields(j, k, conn):
    where = _name("junctions", k, j)
    if j.yields and j.kind in ("right_before_left", "all_way_stop"):   # core.network.junctions.RULE_KINDS
        _fail(f"{where}.yields", f"a {j.kind} junction gives way by its rule, not by yields (got {len(j.yields)})")
    after = {}
    for n, y in enumerate(j.yields):
        for name in (y.connection, y.to):
            if name not in conn or conn[name].junction != j.id:
                _fail(f"{where}.yields[{n}]", f"no connection {name!r} at this junction")
        if not set(conn[y.connection].path) & set(conn[y.to].path):
            _fail(f"{where}.yields[{n}]", f"{y.connection!r} and {y.to!r} share no cell: they are not foes")
        after.setdefault(y.connection, set()).add(y.to)
    # Kahn's order: whatever cannot be ordered lies on a cycle or behind one; walk it to name one
    nodes = set(after) | {t for ts in after.values() for t in ts}
    indegree = {n: 0 for n in nodes}
    for ts in after.values():
        for t in ts:
            indegree[t] += 1
    ready = [n for n in nodes if indegree[n] == 0]
    while ready:
        for t in after.get(ready.pop(), ()):
            indegree[t] -= 1
            if indegree[t] == 0:
                ready.append(t)
    left = {n for n, d in indegree.items() if d > 0}
    if left:   # each of them has a predecessor among them (hence its indegree): walk back to a repeat
        before = {}
        for m in sorted(left):
            for t in after.get(m, ()):
                if t in left:
                    before.setdefault(t, m)
        node, trail = min(left), []
        while node not in trail:
            trail.append(node)
            node = before[node]
        cycle = list(reversed(trail[trail.index(node):] + [node]))
        _fail(f"{where}.yields", f"a cycle of yields: {' → '.join(cycle)}")


def _check_signal(s, k, junctions, all_junctions, conn, signalled):
    where = _name("signals", k, s)
    if not s.junctions:
        _fail(f"{where}.junctions", "a signal controls at least one junction")
    for name in s.junctions:
        if name not in junctions:
            _fail(f"{where}.junctions", f"no junction {name!r}")
        if name in signalled:
            _fail(f"{where}.junctions", f"junction {name!r} is controlled by signal {signalled[name]!r} too")
        signalled[name] = s.id
    if not s.stages:
        _fail(f"{where}.stages", "a signal has at least one stage")
    stages = _unique(s.stages, "name", f"{where}.stages")
    links = {}
    for n, st in enumerate(s.stages):
        sw = f"{where}.stages[{n}] {st.name!r}"
        for group in ("green", "permissive"):
            for c in getattr(st, group):
                if c not in conn or conn[c].junction not in s.junctions:
                    _fail(f"{sw}.{group}", f"no connection {c!r} at the junctions of this signal")
        both = set(st.green) & set(st.permissive)
        if both:
            _fail(sw, f"connection {sorted(both)[0]!r} is both protected and permissive")
        if st.max_green_s is not None and st.max_green_s < st.min_green_s:
            _fail(f"{sw}.max_green_s", f"must be at least min_green_s = {st.min_green_s} (got {st.max_green_s})")
        links[st.name] = set(st.green) | set(st.permissive)
    seen = set()
    for n, t in enumerate(s.transitions):
        tw = f"{where}.transitions[{n}]"
        for end in (t.source, t.target):
            if end not in stages:
                _fail(tw, f"no stage {end!r}")
        if t.source == t.target:
            _fail(tw, "a transition joins two different stages")
        if (t.source, t.target) in seen:
            _fail(tw, f"a second transition from {t.source!r} to {t.target!r}")
        seen.add((t.source, t.target))
        for c in t.kept_green:
            if c not in links[t.source] or c not in links[t.target]:
                _fail(f"{tw}.kept_green", f"{c!r} is not green in both {t.source!r} and {t.target!r}")
    if s.program is not None:
        if len(s.program.order) != len(s.program.green_s) or not s.program.order:
            _fail(f"{where}.program", "order and green_s need one entry per step, at least one")
        for name in s.program.order:
            if name not in stages:
                _fail(f"{where}.program.order", f"no stage {name!r}")


def _check_routing(routing, lanes, conn, edges, d):
    seen = set()
    for k, r in enumerate(routing.turn_ratios):
        where = f"routing.turn_ratios[{k}]"
        if r.edge not in edges:
            _fail(f"{where}.edge", f"no edge {r.edge!r}")
        if r.edge in seen:
            _fail(f"{where}.edge", f"edge {r.edge!r} has turn ratios twice")
        seen.add(r.edge)
        for c, _ in r.shares:
            if c not in conn or lanes[conn[c].from_lane][0].id != r.edge:
                _fail(f"{where}.shares", f"no connection {c!r} from edge {r.edge!r}")
        total = sum(share for _, share in r.shares)
        if total > 1 + 1e-9:
            _fail(f"{where}.shares", f"the shares sum to {total:g}, more than 1")
    joined = {(lanes[c.from_lane][0].id, lanes[c.to_lane][0].id) for c in d.connections}
    for k, r in enumerate(routing.routes):
        where = f"routing.routes[{k}]"
        if not r.edges:
            _fail(f"{where}.edges", "a route has at least one edge")
        for e in r.edges:
            if e not in edges:
                _fail(f"{where}.edges", f"no edge {e!r}")
        for a, b in zip(r.edges, r.edges[1:]):
            if (a, b) not in joined:
                _fail(f"{where}.edges", f"no connection leads from edge {a!r} to edge {b!r}")
    totals = {}
    for r in routing.routes:
        if r.edges:
            totals[r.edges[0]] = totals.get(r.edges[0], 0.0) + r.share
    for first, total in totals.items():
        if total > 1 + 1e-9:
            _fail("routing.routes", f"the shares of the routes from edge {first!r} sum to {total:g}, more than 1")
