"""The network description (core/network/description.py, issue 29): the grid builder writes the
paper's network cell for cell as Network.grid builds it; the JSON form round-trips, validates
against the published schema, and a bad description is refused with the element named, by the
parser and by the schema alike."""

from __future__ import annotations

import copy
import json
from pathlib import Path

import jsonschema
import numpy as np
import pytest

from core.network import STAGE_SETS, Network
from core.network.builders import BOX_CELLS, grid
from core.network.validate import DescriptionError, load

SCHEMA = json.loads((Path(__file__).resolve().parents[2] / "core" / "network" / "schema.json").read_text())
VALIDATOR = jsonschema.Draft202012Validator(SCHEMA)
CASES = [(rows, cols, stages, pockets) for rows, cols in ((1, 1), (2, 3), (4, 4)) for stages in STAGE_SETS
         for pockets in (0, 8)]


@pytest.mark.parametrize("rows, cols, stages, pockets", CASES)
def test_the_json_form_round_trips_and_validates_against_the_schema(rows, cols, stages, pockets):
    d = grid(rows, cols, 40, stages, pockets, q=360, turn_left=0.2, turn_right=0.1)
    data = d.to_dict()
    VALIDATOR.validate(data)
    text = json.dumps(data)
    again = load(json.loads(text))
    assert again == d and again.to_dict() == data and again.content_hash() == d.content_hash()


def test_the_hash_follows_the_content():
    a, b = grid(2, 2, 20), grid(2, 2, 20)
    assert a.content_hash() == b.content_hash()
    assert grid(2, 2, 20, q=301).content_hash() != a.content_hash()
    assert grid(2, 2, 21).content_hash() != a.content_hash()


@pytest.mark.parametrize("rows, cols, stages, pockets", CASES)
def test_the_grid_description_is_the_network_that_network_grid_builds(rows, cols, stages, pockets):
    """Cell for cell: the box cells at the same drawing positions, one edge per link of
    link_cells cells whose ends are drawn where the lane's cells are, each movement's path the
    box cells its movement crosses, foes exactly mv_conflict with mv_rank's priority, every
    stage the movements stage_mv shows green, and the pocket a lane over the last cells."""
    link = 20
    d = grid(rows, cols, link, stages, pockets)
    net = Network.grid(rows, cols, link, stages=stages, pocket_cells=pockets)
    arr = net.arrays
    assert [j.id for j in d.junctions] == [f"J{i}" for i in range(net.n_intersections)]
    for i, j in enumerate(d.junctions):
        assert [c.id for c in j.cells] == [f"J{i}:{n}" for n in BOX_CELLS]
        np.testing.assert_array_equal([c.position for c in j.cells], net.cell_xy[arr.int_box[i]])
    # every link is an edge: same count, same length, drawn where its cells are
    assert len(d.edges) == int((arr.link_entry >= -1).sum()) - (net.n_lanes - net.n_entries)
    xy = {tuple(p) for p in net.cell_xy.tolist()}
    for e in d.edges:
        assert e.cells == link and all(tuple(p) in xy for p in e.shape)
        assert len(e.lanes) == (2 if pockets and e.target is not None else 1)
        if len(e.lanes) == 2:
            assert e.lanes[1].start == link - pockets
    assert len(d.sources) == net.n_entries and len(d.sinks) == net.n_entries
    # movements: 12 per junction, conflicts and priorities as the kernels' tables
    conn = {c.id: c for c in d.connections}
    assert len(conn) == 12 * net.n_intersections
    mu_of = {}
    for i, j in enumerate(d.junctions):
        mine = [c for c in d.connections if c.junction == j.id]
        for k, c in enumerate(mine):
            mu_of[c.id] = k                       # built in movement order μ = 3 d + τ
        for a in mine:
            for b in mine:
                foes = bool(set(a.path) & set(b.path)) and mu_of[a.id] // 3 != mu_of[b.id] // 3
                assert foes == bool(arr.kind_conflict[arr.int_kind[i], mu_of[a.id], mu_of[b.id]]), (a.id, b.id)
        gives_way = {(y.connection, y.to) for y in j.yields}
        for a in mine:
            for b in mine:
                if arr.kind_conflict[arr.int_kind[i], mu_of[a.id], mu_of[b.id]]:
                    rank = arr.kind_rank[arr.int_kind[i]]
                    assert ((a.id, b.id) in gives_way) == (rank[mu_of[a.id]] > rank[mu_of[b.id]])
    for i, s in enumerate(d.signals):
        assert s.junctions == (f"J{i}",) and [st.name for st in s.stages] == list(net.action_names)
        for act, st in enumerate(s.stages):
            green = {mu_of[c] for c in st.green + st.permissive}
            assert green == set(np.flatnonzero(arr.stage_mv[i, act]))
        assert len(s.transitions) == len(s.stages) * (len(s.stages) - 1)
        assert sum(s.program.green_s) == 60


def test_two_phase_lefts_are_permissive_and_protected_stages_give_way_only_between_lefts():
    """Under two-phase every left turn is green with the opposing straight, its foe: permissive,
    and nothing else is. Under protected-lefts the straight-and-right stages have no foes green
    together; in a left stage the two opposing lefts cross in the 2 × 2 box (they share two of
    its cells), so one of them gives way to the other (mv_rank), as the kernels decide."""
    d = grid(1, 1, 20)
    lefts = {c.id for c in d.connections if c.direction == "left"}
    assert {c for st in d.signals[0].stages for c in st.permissive} == lefts
    d = grid(1, 1, 20, "protected-lefts")
    conn = {c.id: c for c in d.connections}
    for st in d.signals[0].stages:
        if st.name.endswith("-left"):
            assert len(st.permissive) == 1 and len(st.green) == 1
            assert {conn[c].direction for c in st.green + st.permissive} == {"left"}
        else:
            assert st.permissive == ()


def _bad(mutate):
    data = grid(2, 2, 20, "protected-lefts", 8, turn_left=0.2).to_dict()
    mutate(data)
    return data


BAD = {
    "a connection to a lane that does not exist": (
        lambda d: d["connections"][3].update(to_lane="nowhere_0"), "network.connections[3]", "no lane 'nowhere_0'"),
    "a stage naming an unknown link": (
        lambda d: d["signals"][1]["stages"][0]["green"].append("J9:ghost"), "network.signals[1]", "no connection 'J9:ghost'"),
    "a cycle of yields": (
        lambda d: d["junctions"][0]["yields"].append({"connection": d["junctions"][0]["yields"][0]["to"],
                                                      "to": d["junctions"][0]["yields"][0]["connection"]}),
        "network.junctions[0]", "a cycle of yields"),
    "an unknown key": (lambda d: d["edges"][2].update(colour="red"), "network.edges[2]", "unknown key 'colour'"),
    "a negative length": (lambda d: d["edges"][2].update(cells=-3), "network.edges[2].cells", "must be an integer"),
    "an unknown junction kind": (lambda d: d["junctions"][1].update(kind="roundabout"), "network.junctions[1].kind",
                                 "must be one of"),
    "a path through another junction's cell": (
        lambda d: d["connections"][0].update(path=["J3:NW"]), "network.connections[0]", "no cell 'J3:NW'"),
    "a connection from a lane that does not reach its junction": (
        lambda d: d["connections"][0].update(junction="J3"), "network.connections[0]", "does not reach junction 'J3'"),
    "a junction under two signals": (
        lambda d: d["signals"][1].update(junctions=["J1", "J0"]), "network.signals[1]", "controlled by signal 'S0'"),
    "turn shares above 1": (
        lambda d: d["routing"]["turn_ratios"][0]["shares"].update(
            {k: 0.6 for k in d["routing"]["turn_ratios"][0]["shares"]}), "network.routing.turn_ratios[0].shares",
        "sum to 1.8"),
    "a source past its lane's end": (lambda d: d["sources"][0].update(position=20), "network.sources[0].position",
                                     "below the lane's 20 cells"),
    "an edge without lanes": (lambda d: d["edges"][1].update(lanes=[]), "network.edges[1]", "at least one lane"),
    "a pocket as long as its edge": (lambda d: d["edges"][0]["lanes"].append({"start": 20}),
                                     "network.edges[0]", "must be below the edge's 20 cells"),
}


@pytest.mark.parametrize("case", list(BAD))
def test_a_bad_description_is_refused_with_the_element_named(case):
    mutate, where, message = BAD[case]
    data = _bad(mutate)
    with pytest.raises(DescriptionError) as err:
        load(data)
    assert err.value.field.startswith(where) and message in str(err.value), str(err.value)


@pytest.mark.parametrize("case", ["an unknown key", "a negative length", "an unknown junction kind",
                                  "an edge without lanes"])
def test_the_schema_refuses_what_the_parser_refuses_for_the_structure(case):
    mutate, _, _ = BAD[case]
    assert not VALIDATOR.is_valid(_bad(mutate))


def test_the_structural_checks_agree_with_the_schema_on_random_damage():
    """Delete one key, anywhere in a small description: the schema and the parser agree on
    whether that is allowed (a key with a default may go, a required one may not)."""
    base = grid(1, 1, 10, "lead-lefts", 4, turn_left=0.2).to_dict()
    paths = []

    def walk(node, path):
        if isinstance(node, dict):
            for k, v in node.items():
                paths.append(path + [k])
                walk(v, path + [k])
        elif isinstance(node, list) and node:
            walk(node[0], path + [0])

    walk(base, [])
    for path in paths:
        data = copy.deepcopy(base)
        node = data
        for step in path[:-1]:
            node = node[step]
        if isinstance(node, dict) and isinstance(path[-1], str) and path[-2:-1] != ["shares"]:
            del node[path[-1]]
            schema_ok = VALIDATOR.is_valid(data)
            try:
                load(data)
                parser_ok = True
            except DescriptionError:
                parser_ok = False
            if schema_ok:        # the schema allows it: the parser may still refuse a broken reference
                continue
            assert not parser_ok, path


def test_docs_network_md_describes_every_key_of_the_schema():
    doc = (Path(__file__).resolve().parents[2] / "docs" / "network.md").read_text()
    keys = set()

    def walk(node):
        if isinstance(node, dict):
            keys.update(node.get("properties", {}))
            for v in node.values():
                walk(v)
        elif isinstance(node, list):
            for v in node:
                walk(v)

    walk(SCHEMA)
    assert len(keys) > 40
    missing = sorted(k for k in keys if f"`{k}`" not in doc)
    assert not missing, f"docs/network.md does not describe {missing}"
