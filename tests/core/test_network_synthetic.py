"""The synthetic networks of core/network/synthetic.py (issue 29, item 7): each is a valid
description (schema and checks), round-trips, and has the shape its name promises."""

from __future__ import annotations

import json
from collections import Counter
from pathlib import Path

import jsonschema
import pytest

from core.network.synthetic import FIXTURES, ring_path
from core.network.validate import load

SCHEMA = json.loads((Path(__file__).resolve().parents[2] / "core" / "network" / "schema.json").read_text())


@pytest.mark.parametrize("name", list(FIXTURES))
def test_every_fixture_is_a_valid_description_that_round_trips(name):
    d = FIXTURES[name]()
    data = d.to_dict()
    jsonschema.Draft202012Validator(SCHEMA).validate(data)
    assert load(json.loads(json.dumps(data))) == d
    # every edge into a junction has its turn ratios, summing to 1, over connections of that edge
    for r in d.routing.turn_ratios:
        assert abs(sum(s for _, s in r.shares) - 1.0) < 1e-9
    into = {e.id for e in d.edges if e.target is not None}
    assert {r.edge for r in d.routing.turn_ratios} == into
    assert d.sources and d.sinks


def _by_id(d):
    return {c.id: c for c in d.connections}


def test_the_t_junction_minor_road_gives_way_to_the_major_one():
    d = FIXTURES["t_junction"]()
    conn = _by_id(d)
    (j,) = d.junctions
    assert j.kind == "priority" and len(j.cells) == 3 and not d.signals
    minor = {c for c in conn if conn[c].from_lane.startswith("in-T") and d.edges[
        [e.id for e in d.edges].index(conn[c].from_lane.rsplit("_", 1)[0])].shape[0] == (0.0, 30.0)}
    assert len(minor) == 2
    for y in j.yields:
        assert y.to not in minor, "a major movement never gives way to the minor road"
    assert {y.connection for y in j.yields} >= minor
    assert Counter(c.direction for c in d.connections) == {"straight": 2, "left": 2, "right": 2}


def test_the_five_arm_junction_has_a_stage_per_arm():
    d = FIXTURES["five_arm"]()
    (s,) = d.signals
    assert len(d.junctions[0].cells) == 5 and len(s.stages) == 5
    for st in s.stages:
        assert len({_by_id(d)[c].from_lane for c in st.green + st.permissive}) == 1


def test_one_signal_controls_two_joined_junctions():
    d = FIXTURES["joined_signal"]()
    (s,) = d.signals
    assert set(s.junctions) == {"W", "E"}
    for st in s.stages:
        assert {_by_id(d)[c].junction for c in st.green + st.permissive} == {"W", "E"}


def test_mixed_lengths_and_the_turn_lane():
    assert {e.cells for e in FIXTURES["mixed_lengths"]().edges} == {12, 20, 25, 40}
    d = FIXTURES["split_approach"]()
    for c in d.connections:
        lane = int(c.from_lane.rsplit("_", 1)[1])
        assert lane == (1 if c.direction == "left" else 0), c.id
    assert all(e.lanes[1].start == 20 for e in d.edges if e.target is not None)
    assert all(len(e.lanes) == 1 for e in d.edges if e.target is None)     # no turn lane on a road out


@pytest.mark.parametrize("name, near", [("split_approach", "right"), ("left_hand", "left")])
def test_the_near_side_turn_crosses_one_cell_and_the_far_side_turn_gives_way(name, near):
    """Right-hand traffic: a right turn crosses one cell, a left three; left-hand: mirrored. On
    the signalled cross the far-side turns are the permissive ones (they give way to the
    oncoming straight), as on the paper's two-phase grid."""
    d = FIXTURES[name]()
    far = "left" if near == "right" else "right"
    lengths = {c.direction: len(c.path) for c in d.connections}
    assert lengths == {near: 1, "straight": 2, far: 3}
    conn = _by_id(d)
    assert {conn[c].direction for st in d.signals[0].stages for c in st.permissive} == {far}


def test_the_priority_junction_and_the_right_before_left_one():
    d = FIXTURES["priority_beside_right_before_left"]()
    kinds = {j.id: j for j in d.junctions}
    assert kinds["P"].kind == "priority" and kinds["P"].yields
    assert kinds["R"].kind == "right_before_left" and kinds["R"].yields == ()   # its rule is the kind's


def test_ring_paths():
    assert ring_path(3, 1, 4, "X") == ("X:3", "X:0")
    assert ring_path(0, 0, 1, "X") == ("X:0",)
