"""SQLModel models: the Job family (JobBase / JobCreate / Job / JobPublic), Run, and the typed
request schema of a scenario (:data:`ScenarioIn`, :data:`VaryIn`).

A Job is one submission: a base scenario, an optional ``vary`` grid and ``runs`` replications
of every point. Its row keeps the normalised scenario and the plan of its runs
(:mod:`app.jobs.plan`), both made once, when it is submitted. Each finished run is one
:class:`Run` row, unique on ``(job_id, key)`` (the runner's stable run id), committed the moment
the run finishes; that is what makes a restart resume without redoing or duplicating anything.
"""

from __future__ import annotations

import collections.abc
import dataclasses
import enum
import typing
from datetime import datetime, timezone
from typing import Annotated, Any, Literal, Optional, Union

import sqlalchemy as sa
from pydantic import BeforeValidator, ConfigDict, StrictInt, create_model, field_serializer
from pydantic import Field as PydanticField
from sqlmodel import Field, SQLModel

from app.safety import GRID_PATTERN
from core.config import CHOICES, LIMITS, Scenario
from core.readings import FIELD_DEFAULTS
from core.run import json_plain


def utcnow() -> datetime:
    return datetime.now(timezone.utc)


class JobStatus(str, enum.Enum):
    queued = "queued"
    running = "running"
    done = "done"
    failed = "failed"
    cancelled = "cancelled"


FINISHED = (JobStatus.done, JobStatus.failed, JobStatus.cancelled)

SCENARIO_EXAMPLE = {"grid": [2, 2], "q": 540, "slow_fraction": 0.2, "duration_s": 1800,
                    "controller": "soc2m", "detection": "vsn"}


# -- the scenario's request schema -----------------------------------------------------------
# Generated from core.config: the Scenario dataclass (fields, types, defaults), LIMITS (inclusive
# ranges and units) and CHOICES (named values), so that /openapi.json shows every field's type,
# default and range. It describes the body only: a scenario is validated by Scenario.from_dict,
# whose messages name the field and its limit ("q: must be between 0 and 3600 veh/h (got -5)").
FIELD_NOTES = {
    "grid": "[rows, cols] (or \"ROWSxCOLS\")",
    "controller": "a controller of GET /api/controllers",
    "controller_params": "the controller's parameters (GET /api/controllers); omitted ones take their defaults",
    "record_decisions": "refused by the service: record decisions with the command line",
    "network": "null: the grid of grid, link_cells, stages and pocket_cells; or {\"kind\": \"grid\", \"we_links\": "
               "[...], \"ns_links\": [...]}: a grid of uneven blocks, the cells of the cols + 1 links along every "
               "west–east street and of the rows + 1 along every north–south one (rows, cols, link_cells, stages "
               "and pocket_cells may be given there too)",
    "keep_clear": "omitted or null: by the defaults rule (cell on the paper's network, room beyond it: turns, stages "
                  "other than two-phase, pockets; core/readings.py)",
}


def _scenario_field_type(name: str, hint: Any) -> Any:
    """The pydantic type of one Scenario field, its range from LIMITS and its values from CHOICES."""
    from core.controllers import registry

    limits = LIMITS.get(name)
    if typing.get_origin(hint) is tuple:  # grid: a fixed number of integers, each in range
        items = typing.get_args(hint)
        item = Annotated[int, PydanticField(ge=limits[0], le=limits[1])] if limits else int
        return Union[Annotated[list[item], PydanticField(min_length=len(items), max_length=len(items))],
                     Annotated[str, PydanticField(pattern=GRID_PATTERN)]]
    if hint in (int, float) and limits:
        return Annotated[hint, PydanticField(ge=limits[0], le=limits[1])]
    if name in CHOICES:   # a reading the defaults rule decides may be null: the rule's value (core/readings.py)
        return Optional[Literal[tuple(CHOICES[name])]] if name in FIELD_DEFAULTS else Literal[tuple(CHOICES[name])]
    if name == "controller":
        return Literal[tuple(registry.names())]
    if name == "network":   # checked by Scenario (core.config._network_spec), which names the key
        return Optional[dict[str, Any]]
    if typing.get_origin(hint) in (dict, collections.abc.Mapping):
        return dict[str, Union[float, str]]  # numbers, and the named options' strings
    return hint


def _description(name: str) -> Optional[str]:
    parts = [FIELD_NOTES[name]] if name in FIELD_NOTES else []
    if name in LIMITS and LIMITS[name][2]:
        parts.append(f"unit: {LIMITS[name][2]}")
    return "; ".join(parts) or None


def _scenario_fields(vary: bool) -> dict[str, Any]:
    hints = typing.get_type_hints(Scenario)
    fields: dict[str, Any] = {}
    for f in dataclasses.fields(Scenario):
        kind = _scenario_field_type(f.name, hints[f.name])
        if not vary:
            default = f.default if f.default_factory is dataclasses.MISSING else f.default_factory()
            fields[f.name] = (kind, PydanticField(default=json_plain(default), description=_description(f.name)))
        elif f.name != "seed":  # replication r of every point runs seed + r
            # not required, and never null: a field that is not swept is left out
            fields[f.name] = (Annotated[list[kind], PydanticField(min_length=1)],
                              PydanticField(default=None, description=_description(f.name)))
    return fields


ScenarioIn = create_model(
    "ScenarioIn", __config__=ConfigDict(extra="forbid", title="ScenarioIn"), __doc__=(
        "A scenario: any field of core.config.Scenario; omitted fields take the paper's defaults, "
        "unknown ones are refused."), **_scenario_fields(vary=False))
VaryIn = create_model(
    "VaryIn", __config__=ConfigDict(extra="forbid", title="VaryIn"), __doc__=(
        "Scenario fields to sweep, each with the list of its values (every value as in a scenario; "
        "not seed: replication r runs seed + r); the points are every combination."),
    **_scenario_fields(vary=True))


def documented_as(model: type) -> BeforeValidator:
    """Annotation: a field validated as it is typed, documented in the OpenAPI schema as ``model``."""
    return BeforeValidator(_unchanged, json_schema_input_type=model)


def _unchanged(value: Any) -> Any:
    return value


ScenarioBody = Annotated[dict[str, Any], documented_as(ScenarioIn)]
VaryBody = Optional[Annotated[dict[str, list[Any]], documented_as(VaryIn)]]


# -- jobs ------------------------------------------------------------------------------------
class JobBase(SQLModel):
    scenario: dict[str, Any] = Field(
        default_factory=dict, sa_type=sa.JSON,
        description="the base scenario, normalised: every field of core.config.Scenario, the omitted ones with "
                    "the paper's defaults",
        schema_extra={"examples": [SCENARIO_EXAMPLE]})
    vary: Optional[dict[str, list[Any]]] = Field(
        default=None, sa_type=sa.JSON,
        description="scenario fields to sweep: field → list of values; the points are every combination",
        schema_extra={"examples": [{"q": [180, 360, 540], "controller": ["fixed", "soc2m"]}]})
    runs: StrictInt = Field(default=1, ge=1, description="replications of every point (seeds seed, seed+1, …)")


class JobCreate(JobBase):
    """The body of ``POST /api/jobs``; unknown fields are refused."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"scenario": SCENARIO_EXAMPLE, "vary": {"q": [180, 540]}, "runs": 3}]})

    scenario: ScenarioBody = Field(
        default_factory=dict, description="base scenario; any field of core.config.Scenario, omitted fields take "
                                          "the paper's defaults",
        schema_extra={"examples": [SCENARIO_EXAMPLE]})
    vary: VaryBody = Field(
        default=None, description="scenario fields to sweep: field → list of values; the points are every "
                                  "combination",
        schema_extra={"examples": [{"q": [180, 360, 540], "controller": ["fixed", "soc2m"]}]})


class Job(JobBase, table=True):
    id: Optional[int] = Field(default=None, primary_key=True)
    status: JobStatus = Field(default=JobStatus.queued, sa_type=sa.String(16), index=True)
    points: int = 0
    total_runs: int = 0
    done_runs: int = 0
    cancel_requested: bool = False
    error: Optional[str] = Field(default=None, sa_type=sa.Text)
    created_at: datetime = Field(default_factory=utcnow, sa_type=sa.DateTime(timezone=True))
    started_at: Optional[datetime] = Field(default=None, sa_type=sa.DateTime(timezone=True))
    finished_at: Optional[datetime] = Field(default=None, sa_type=sa.DateTime(timezone=True))
    updated_at: datetime = Field(default_factory=utcnow, sa_type=sa.DateTime(timezone=True))
    # the runs as planned at submission (app.jobs.plan.plan_record); null in rows from before 0002
    plan: Optional[dict[str, Any]] = Field(default=None, sa_type=sa.JSON)
    # which server runs it, and until when (Unix time) unless renewed: app.jobs.lease; null when
    # no server holds it (migration 0003)
    lease_owner: Optional[str] = Field(default=None, sa_type=sa.String(128))
    lease_expires: Optional[float] = Field(default=None)


class JobPublic(JobBase):
    id: int
    status: JobStatus
    points: int
    total_runs: int
    done_runs: int
    progress: float = Field(description="done_runs / total_runs, 0 … 1")
    cancel_requested: bool
    error: Optional[str]
    detail: Optional[str] = Field(None, description="what the job waits for now, when it waits (not stored: "
                                                    "e.g. the kernels its runs need, still compiling)")
    created_at: datetime
    started_at: Optional[datetime]
    finished_at: Optional[datetime]
    updated_at: datetime

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "id": 1, "status": "running", "scenario": SCENARIO_EXAMPLE, "vary": {"q": [180, 540]}, "runs": 3,
        "points": 2, "total_runs": 6, "done_runs": 2, "progress": 0.333, "cancel_requested": False, "error": None,
        "detail": None, "created_at": "2026-01-01T12:00:00Z", "started_at": "2026-01-01T12:00:01Z",
        "finished_at": None, "updated_at": "2026-01-01T12:00:03Z"}, {
        "id": 2, "status": "running", "scenario": SCENARIO_EXAMPLE, "vary": None, "runs": 1, "points": 1,
        "total_runs": 1, "done_runs": 0, "progress": 0.0, "cancel_requested": False, "error": None,
        "detail": "waiting for compilation: the kernels of soc2m are compiling, about 40 s left",
        "created_at": "2026-01-01T12:00:00Z", "started_at": "2026-01-01T12:00:01Z", "finished_at": None,
        "updated_at": "2026-01-01T12:00:01Z"}]})

    @classmethod
    def of(cls, job: Job, detail: Optional[str] = None) -> "JobPublic":
        data = {name: getattr(job, name) for name in cls.model_fields if name not in ("progress", "detail")}
        data["progress"] = round(job.done_runs / job.total_runs, 6) if job.total_runs else 0.0
        data["detail"] = detail
        return cls.model_validate(data)

    @field_serializer("created_at", "started_at", "finished_at", "updated_at")
    def _utc(self, value: Optional[datetime]) -> Optional[str]:
        if value is None:
            return None
        if value.tzinfo is None:  # SQLite hands back naive datetimes; they were written as UTC
            value = value.replace(tzinfo=timezone.utc)
        return value.astimezone(timezone.utc).isoformat().replace("+00:00", "Z")


class JobsPublic(SQLModel):
    data: list[JobPublic]
    count: int = Field(description="jobs in total")
    offset: int
    limit: int


# -- runs ------------------------------------------------------------------------------------
class Run(SQLModel, table=True):
    """One finished run of a job: the runner's whole row, stamped with seed and version."""

    __table_args__ = (sa.UniqueConstraint("job_id", "key", name="uq_run_job_key"),)

    id: Optional[int] = Field(default=None, primary_key=True)
    job_id: int = Field(foreign_key="job.id", index=True)
    key: str = Field(sa_type=sa.String(128))
    point: int
    rep: int
    row: dict[str, Any] = Field(sa_type=sa.JSON)
    created_at: datetime = Field(default_factory=utcnow, sa_type=sa.DateTime(timezone=True))


# -- other responses -------------------------------------------------------------------------
class PendingKernels(SQLModel):
    """A controller the warm-up has still to compile."""

    detections: list[str] = Field(default_factory=list, description="its detections still to compile")
    eta_s: Optional[float] = Field(None, description="seconds until it is ready, estimated on this machine")
    done: Optional[float] = Field(None, ge=0, le=1, description="share of the wait for it done, 0 … 1")


KERNELS_EXAMPLES = [
    {"state": "compiling", "controller": "soc2m", "detection": "rvd", "done": 0.31, "eta_s": 212, "reason": None,
     "ready": [], "pending": {"soc2m": {"detections": ["rvd", "vsn"], "eta_s": 58, "done": 0.45},
                              "fixed": {"detections": ["rvd"], "eta_s": 212, "done": 0.31}}},
    {"state": "ready", "controller": None, "detection": None, "done": 1.0, "eta_s": 0, "reason": None,
     "ready": ["soc2m", "fixed", "maxpressure", "sotl", "soc", "soc2", "socm"], "pending": {}},
    {"state": "failed", "controller": None, "detection": None, "done": None, "eta_s": None,
     "reason": "the warm-up process ended unexpectedly (killed by signal 9)", "ready": ["soc2m"], "pending": {}},
]


class KernelsHealth(SQLModel):
    """The compiled kernels: compiled ahead at start-up by the warm-up process (``SOCSIM_WARMUP``)."""

    model_config = ConfigDict(json_schema_extra={"examples": KERNELS_EXAMPLES})

    state: Literal["ready", "compiling", "failed", "off"] = Field(
        description="compiling: the warm-up runs; ready: all it was asked for is compiled; failed: it raised or "
                    "its process died (reason); off: no warm-up (SOCSIM_WARMUP=off)")
    controller: Optional[str] = Field(None, description="the controller compiled now")
    detection: Optional[str] = Field(None, description="the detection compiled now")
    done: Optional[float] = Field(None, ge=0, le=1, description="share of the warm-up done, 0 … 1")
    eta_s: Optional[float] = Field(None, description="seconds until the whole warm-up is done, estimated")
    reason: Optional[str] = Field(None, description="why it failed")
    ready: list[str] = Field(default_factory=list, description="controllers whose kernels are compiled")
    pending: dict[str, PendingKernels] = Field(default_factory=dict,
                                               description="controllers still to compile, each with its own wait")


class Health(SQLModel):
    status: str = Field(schema_extra={"examples": ["ok"]})
    version: str = Field(schema_extra={"examples": ["0.2.0"]})
    kernels: KernelsHealth = Field(description="the compiled kernels: a first run waits while its controller "
                                               "is compiling (pending)",
                                   schema_extra={"examples": KERNELS_EXAMPLES[:1]})


class ParamPublic(SQLModel):
    """A numeric parameter (default, inclusive range) or a named option (default, ``choices``)."""

    name: str
    default: float | str
    minimum: Optional[float] = None
    maximum: Optional[float] = None
    description: str
    integer: bool = False
    unit: str = ""
    choices: Optional[list[str]] = None
    physical: Optional[str] = Field(default=None, description="a named option's default beyond the paper's network "
                                    "(turns, stages other than two-phase, pockets; core/readings.py), where it differs")


class ControllerPublic(SQLModel):
    name: str
    description: str
    uses_detection: bool
    params: list[ParamPublic]

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "name": "fixed", "description": "fixed cycle", "uses_detection": False,
        "params": [{"name": "cycle_s", "default": 60, "minimum": 10, "maximum": 600,
                    "description": "cycle length", "integer": True, "unit": "s"}]}]})


class Interval(SQLModel):
    """Over the runs of one point: mean, sample sd and the Student-t interval; with one run
    only the mean (sd and interval null), with none all null."""

    mean: Optional[float]
    sd: Optional[float]
    n: int = Field(description="runs whose measure is defined")
    n_missing: int = Field(0, description="runs whose measure is undefined (e.g. an average over no vehicle)")
    ci_lo: Optional[float]
    ci_hi: Optional[float]
    half_width: Optional[float]


class PointResult(SQLModel):
    point: int
    values: dict[str, Any] = Field(description="the varied fields' values at this point")
    n: int = Field(description="finished runs of this point")
    measures: dict[str, Interval] = Field(description="measure → mean and 95 % t-interval over the runs")


class ResultsPublic(SQLModel):
    job_id: int
    status: JobStatus
    done_runs: int
    total_runs: int
    level: float = 0.95
    points: list[PointResult]

    model_config = ConfigDict(json_schema_extra={"examples": [{
        "job_id": 1, "status": "done", "done_runs": 6, "total_runs": 6, "level": 0.95,
        "points": [{"point": 0, "values": {"q": 180}, "n": 3, "measures": {"avg_delay_s": {
            "mean": 21.4, "sd": 0.8, "n": 3, "ci_lo": 19.4, "ci_hi": 23.4, "half_width": 2.0}}}]}]})


# -- live sessions ---------------------------------------------------------------------------
class LiveCreate(SQLModel):
    """The body of ``POST /api/live``; unknown fields are refused."""

    model_config = ConfigDict(extra="forbid", json_schema_extra={"examples": [
        {"scenario": {"grid": [4, 4], "q": 540, "controller": "soc2m", "detection": "vsn"}, "speed": 10},
        {"scenario": {"grid": [4, 4], "controller": "sotl"}, "compare": {"controller": "soc2m"}}]})

    scenario: ScenarioBody = Field(default_factory=dict, description="the scenario, as for a job (any field of "
                                                                     "core.config.Scenario; omitted fields take "
                                                                     "the paper's defaults)")
    compare: Optional[dict[str, Any]] = Field(
        None, description="compare mode: scenario fields that differ for the second simulation (controller, "
                          "controller_params, detection); both run on the same seed and demand, in lock-step")
    speed: Any = Field(10, description="simulated seconds per real second; \"max\" for as fast as possible")
    paused: bool = Field(False, description="start paused")


class LivePublic(SQLModel):
    id: str
    ws: str = Field(description="the WebSocket path streaming this session's frames")
    compare: bool
    scenarios: list[dict[str, Any]]
    t: int = Field(description="seconds simulated so far")
    clients: int
    speed: Optional[float] = Field(description="× real time; null: as fast as possible")
    paused: bool
