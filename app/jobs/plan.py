"""A job's plan as the job row stores it, and its runs rebuilt from it.

A submission is validated and planned once (:func:`app.services.jobs.plan`); the job row keeps
the normalised base scenario (``Scenario.to_dict()``) and :func:`plan_record` of its runs:

    {"version": "0.2.0",                   # socsim that planned it (run keys hash the version)
     "points": [{"values": {"q": 180.0},   # the varied fields' normalised values (rows' labels)
                 "changes": {"q": 180.0}}, # every field of the point's scenario that differs from
                ...],                      #   the base (a varied controller's reset parameters too)
     "digest": "<sha256>"}                 # of the run keys in plan order

:func:`job_specs` rebuilds the runs from that record alone — plain data, nothing validated again
(each run still builds its :class:`~core.config.Scenario`) — and :func:`plan_matches` tells
whether the rebuilt keys are those planned at submission; they differ only when another socsim
version planned the job. A row without a record (written before migration 0002) is planned
again from its scenario, vary and runs, as it was then.
"""

from __future__ import annotations

import hashlib
import json
from typing import Any, Sequence

import core
from core.config import Scenario
from core.run import RunSpec, json_plain, scenario_key

__all__ = ["plan_record", "job_specs", "plan_matches", "keys_digest"]


def _same(a: Any, b: Any) -> bool:
    return json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)


def keys_digest(specs: Sequence[RunSpec]) -> str:
    """sha256 of the run keys in plan order: one value that pins the whole plan."""
    return hashlib.sha256("\n".join(s.key for s in specs).encode()).hexdigest()


def plan_record(base: dict, specs: Sequence[RunSpec]) -> dict:
    """What the job row keeps of ``specs`` (point-major, rep-minor, as ``plan_runs`` gives them)
    planned over the normalised scenario ``base``."""
    base = json_plain(base)
    points = []
    for spec in specs:
        if spec.point == len(points):
            scenario = json_plain(spec.scenario)
            changes = {k: v for k, v in scenario.items() if k != "seed" and not _same(v, base.get(k))}
            points.append({"values": json_plain(spec.values), "changes": changes})
    return {"version": core.__version__, "points": points, "digest": keys_digest(specs)}


def job_specs(scenario: dict, vary: dict | None, runs: int, plan: dict | None) -> list[RunSpec]:
    """The job's runs: from its stored ``plan`` record, or planned again (a row without one)."""
    if plan is None:
        from app.lab.sweep import plan_runs

        return plan_runs(Scenario.from_stored(scenario), vary, runs)  # a row stored before the defaults rule
    seed = int(scenario["seed"])
    specs = []
    for p, point in enumerate(plan["points"]):
        for rep in range(runs):
            run = {**scenario, **point["changes"], "seed": seed + rep}
            specs.append(RunSpec(point=p, rep=rep, values=dict(point["values"]), scenario=run,
                                 key=scenario_key(run)))
    return specs


def plan_matches(plan: dict | None, specs: Sequence[RunSpec]) -> bool:
    """Whether ``specs`` are the runs planned at submission (True for a row without a record)."""
    return plan is None or plan.get("digest") == keys_digest(specs)
