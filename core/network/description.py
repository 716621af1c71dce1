"""The network description: a road network as plain data (issue 29; docs/network.md).

A description is what every network source produces — the paper's grid
(:func:`core.network.builders.grid`), the synthetic test networks, and (next) the SUMO and
CityFlow importers — and what the compiler turns into the arrays the kernels read. It is
immutable, JSON-serialisable (:meth:`Description.to_dict`; the
round trip is the identity), content-hashed (:meth:`Description.content_hash`) and read back,
checked, by :func:`core.network.validate.load`. Its JSON form is published as a JSON Schema
(``core/network/schema.json``), which docs/network.md describes field by field;
:func:`core.network.validate.check` adds the rules a schema cannot say (references between
elements, acyclic yields) and names the element that breaks one.

The elements, one dataclass each:

* :class:`Junction` — where lanes meet: its kind (``signal``, ``priority``, ``right_before_left``,
  ``unregulated``, ``all_way_stop``), position, outline and *cells* (the CA cells vehicles
  cross inside it, any number), and its yield rules (which connection gives way to which);
* :class:`Edge` — a directed road between two junctions (or from / to the network's border),
  ``cells`` long, with its lanes (lane 0 the outermost: the rightmost under right-hand traffic; a turn lane
  may start further along the edge), an optional speed limit and a drawing shape;
* :class:`Connection` — a lane-to-lane movement through a junction, with its direction and its
  path of junction cells; a signal's stages name connections;
* :class:`Signal` — the stages of the junctions it controls (connections green in each,
  protected or permissive), its transitions (time and the connections kept green through
  each), per-stage minimum and maximum green, and an optional fixed-time program;
* :class:`Source`, :class:`Sink` — where vehicles enter (with a rate) and leave;
* :class:`Routing` — turn ratios per edge, or routes as edge sequences with shares.

Lane ids are ``<edge id>_<index>`` (SUMO's convention). Positions and shapes are in cells
(x east, y south), so a description draws without a projection; ``cell_m`` says how long a
cell is.
"""

from __future__ import annotations

import hashlib
import json
from dataclasses import dataclass, field, fields
from typing import Any, Optional

FORMAT = "socsim-network"
VERSION = 1
JUNCTION_KINDS = ("signal", "priority", "right_before_left", "unregulated", "all_way_stop")
DIRECTIONS = ("straight", "left", "right", "uturn")
DRIVES = ("right", "left")

Point = tuple  # (x, y) in cells


def lane_id(edge: str, index: int) -> str:
    """The id of lane ``index`` of edge ``edge`` (0 the outermost: the rightmost under right-hand traffic)."""
    return f"{edge}_{index}"


@dataclass(frozen=True)
class Cell:
    """One CA cell inside a junction."""

    id: str
    position: Point


@dataclass(frozen=True)
class Yield:
    """At a junction, ``connection`` gives way to ``to`` (its foe: their paths share a cell)."""

    connection: str
    to: str


@dataclass(frozen=True)
class Junction:
    id: str
    kind: str
    position: Point
    cells: tuple = ()          # of Cell
    outline: tuple = ()        # of Point: the polygon drawn
    yields: tuple = ()         # of Yield


@dataclass(frozen=True)
class Lane:
    """A lane of an edge; ``start``: the edge cell where it begins (0: the whole edge; > 0: a
    turn lane that opens ``start`` cells along, e.g. a left-turn pocket)."""

    start: int = 0


@dataclass(frozen=True)
class Edge:
    id: str
    source: Optional[str]      # the junction it leaves (JSON "from"); None: it enters the network
    target: Optional[str]      # the junction it reaches (JSON "to"); None: it leaves the network
    cells: int
    lanes: tuple = (Lane(),)   # of Lane, 0 the outermost
    speed: Optional[int] = None  # speed limit in cells per step (None: the vehicle classes' own v_max)
    shape: tuple = ()          # of Point, from its first cell to its last

    def lane_ids(self) -> tuple:
        return tuple(lane_id(self.id, k) for k in range(len(self.lanes)))


@dataclass(frozen=True)
class Connection:
    id: str
    junction: str
    from_lane: str
    to_lane: str
    direction: str
    path: tuple                # of junction cell ids, in driving order


@dataclass(frozen=True)
class Stage:
    name: str
    green: tuple               # connection ids green and protected (no foe green with priority)
    permissive: tuple = ()     # connection ids green that yield to a foe green in the same stage
    min_green_s: int = 5
    max_green_s: Optional[int] = None


@dataclass(frozen=True)
class Transition:
    """From stage ``source`` to stage ``target`` (JSON "from" / "to"): ``time_s`` seconds in
    which only ``kept_green`` (connections green in both stages) stay green."""

    source: str
    target: str
    time_s: int
    kept_green: tuple = ()


@dataclass(frozen=True)
class Program:
    """Fixed time: the stages in ``order``, each green ``green_s`` seconds (transitions
    between them included), the cycle shifted by ``offset_s``."""

    order: tuple
    green_s: tuple
    offset_s: int = 0


@dataclass(frozen=True)
class Signal:
    id: str
    junctions: tuple           # the junctions it controls (one, or several joined ones)
    stages: tuple              # of Stage
    transitions: tuple = ()    # of Transition
    program: Optional[Program] = None


@dataclass(frozen=True)
class Source:
    lane: str
    rate_veh_h: float
    position: int = 0          # the lane cell where vehicles enter


@dataclass(frozen=True)
class Sink:
    lane: str
    position: Optional[int] = None   # the lane cell past which vehicles leave (None: its last)


@dataclass(frozen=True)
class TurnRatio:
    """Of the vehicles on edge ``edge`` reaching its junction, the share taking each connection
    (a vehicle takes the lane its connection leaves from when it enters the edge)."""

    edge: str
    shares: tuple              # of (connection id, share)


@dataclass(frozen=True)
class Route:
    edges: tuple
    share: float


@dataclass(frozen=True)
class Routing:
    turn_ratios: tuple = ()    # of TurnRatio
    routes: tuple = ()         # of Route


@dataclass(frozen=True)
class Description:
    name: str
    junctions: tuple
    edges: tuple
    connections: tuple
    signals: tuple = ()
    sources: tuple = ()
    sinks: tuple = ()
    routing: Routing = field(default_factory=Routing)
    drive: str = "right"
    cell_m: float = 7.5

    # -- JSON -----------------------------------------------------------------------------
    def to_dict(self) -> dict:
        """The JSON form (docs/network.md, ``core/network/schema.json``)."""
        return {"format": FORMAT, "version": VERSION, **_dump(self)}

    def to_json(self) -> str:
        return json.dumps(self.to_dict(), sort_keys=True, separators=(",", ":"), allow_nan=False)

    def content_hash(self) -> str:
        """16 hex digits of the SHA-256 of the canonical JSON: equal descriptions, equal hash."""
        return hashlib.sha256(self.to_json().encode()).hexdigest()[:16]

    def summary(self) -> dict:
        """Its name, content hash and counts (junctions by kind, edges, lanes, connections, …)."""
        kinds: dict = {}
        for j in self.junctions:
            kinds[j.kind] = kinds.get(j.kind, 0) + 1
        return {"name": self.name, "content_hash": self.content_hash(), "junctions": kinds, "edges": len(self.edges),
                "lanes": sum(len(e.lanes) for e in self.edges), "connections": len(self.connections),
                "signals": len(self.signals), "sources": len(self.sources), "sinks": len(self.sinks)}

    # -- lookups --------------------------------------------------------------------------
    def lanes(self) -> dict:
        """Lane id → (edge, index)."""
        return {lane_id(e.id, k): (e, k) for e in self.edges for k in range(len(e.lanes))}


# JSON names where the Python name differs (``from`` is a keyword)
_RENAMED = {"source": "from", "target": "to"}


def _dump(value: Any) -> Any:
    if isinstance(value, TurnRatio):
        return {"edge": value.edge, "shares": {c: share for c, share in value.shares}}
    if hasattr(value, "__dataclass_fields__"):
        return {_RENAMED.get(f.name, f.name): _dump(getattr(value, f.name)) for f in fields(value)}
    if isinstance(value, tuple):
        return [_dump(v) for v in value]
    return value
