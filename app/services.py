"""Service functions behind the routes: job submission with its limits, listing, cancel,
results, the runs as CSV, the figure and the progress stream. Routes only call these."""

from __future__ import annotations

import asyncio
import csv
import io
import json
import tempfile
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any, AsyncIterator, Optional

import anyio
import sqlalchemy as sa
from sqlalchemy.engine import Engine
from sqlmodel import Session, select

import core
from app.errors import Conflict, FieldError, NotFound, Unavailable, from_config_error
from app.jobs import DatabaseStore, JobManager
from core.run import json_plain
from app.live import CommandError, LiveManager, LiveSession, SessionLimit, parse_speed
from app.models import LiveCreate, LivePublic
from app.models import FINISHED, Interval, Job, JobCreate, JobPublic, JobsPublic, JobStatus, PointResult, \
    ResultsPublic, utcnow
from app.settings import Settings
from core.config import ConfigError, Scenario
from core.controllers import registry
from app.lab.sweep import plan_runs, sweep_points
from core.stats import summarize_points


def health() -> dict:
    return {"status": "ok", "version": core.__version__}


def controllers() -> list[dict]:
    return registry.describe_all()


# -- submission ------------------------------------------------------------------------------
def _limit_loc(field: str, vary: Optional[dict]) -> list:
    return ["body", "vary", field] if vary and field in vary else ["body", "scenario", field]


def check_limits(scenario: dict, settings: Settings, vary: Optional[dict]) -> None:
    """A point's scenario against the service's grid and duration limits."""
    if scenario.get("record_decisions"):
        raise FieldError(_limit_loc("record_decisions", vary),
                         "record_decisions: the service keeps measures only; record decisions with the "
                         "command line (socsim run --decisions FILE)")
    rows, cols = scenario["grid"]
    if max(rows, cols) > settings.max_grid:
        raise FieldError(_limit_loc("grid", vary),
                         f"grid: {rows}x{cols} is larger than this service's limit max_grid = "
                         f"{settings.max_grid} (SOCSIM_MAX_GRID) rows and columns", 422, "limit_exceeded")
    if scenario["duration_s"] > settings.max_duration_s:
        raise FieldError(_limit_loc("duration_s", vary),
                         f"duration_s: {scenario['duration_s']} s is longer than this service's limit "
                         f"max_duration_s = {settings.max_duration_s} s (SOCSIM_MAX_DURATION_S)", 422,
                         "limit_exceeded")


def plan(body: JobCreate, settings: Settings):
    """Validate a submission completely (scenario, vary, runs, limits) and plan its runs."""
    try:
        base = Scenario.from_dict(body.scenario)
    except ConfigError as err:
        raise from_config_error(err) from None
    check_limits(base.to_dict(), settings, None)
    if body.vary:
        planned = body.runs
        for name, values in body.vary.items():
            planned *= len(values)
    else:
        planned = body.runs
    if planned > settings.max_runs_per_job:
        raise FieldError(["body", "runs"],
                         f"runs: the job has {planned} runs (points × runs), more than this service's limit "
                         f"max_runs_per_job = {settings.max_runs_per_job} (SOCSIM_MAX_RUNS_PER_JOB)", 413,
                         "limit_exceeded")
    try:
        specs = plan_runs(base, body.vary or None, body.runs)
    except ConfigError as err:
        raise from_config_error(err, body.vary) from None
    if len(specs) > settings.max_runs_per_job:  # the planner's own count is the one that counts
        raise FieldError(["body", "runs"],
                         f"runs: the job has {len(specs)} runs (points × runs), more than this service's limit "
                         f"max_runs_per_job = {settings.max_runs_per_job} (SOCSIM_MAX_RUNS_PER_JOB)", 413,
                         "limit_exceeded")
    seen = set()
    for spec in specs:
        if spec.point not in seen:
            seen.add(spec.point)
            check_limits(spec.scenario, settings, body.vary)
    return base, specs, len(seen)


def create_job(session: Session, body: JobCreate, settings: Settings, manager: Optional[JobManager]) -> JobPublic:
    base, specs, points = plan(body, settings)
    queued = session.exec(select(sa.func.count()).select_from(Job).where(Job.status == JobStatus.queued)).one()
    if queued >= settings.max_queued_jobs:
        raise FieldError(["body"], f"{queued} jobs are waiting already, the limit max_queued_jobs = "
                                   f"{settings.max_queued_jobs} (SOCSIM_MAX_QUEUED_JOBS); try again later",
                         429, "limit_exceeded")
    job = Job(scenario=json_plain(body.scenario), vary=json_plain(body.vary) if body.vary else None,
              runs=body.runs, points=points, total_runs=len(specs))
    session.add(job)
    session.commit()
    session.refresh(job)
    if manager is not None:
        manager.wake()
    return JobPublic.of(job)


# -- reading ---------------------------------------------------------------------------------
def _job(session: Session, job_id: int) -> Job:
    job = session.get(Job, job_id)
    if job is None:
        raise NotFound(f"job {job_id}")
    return job


def get_job(session: Session, job_id: int) -> JobPublic:
    return JobPublic.of(_job(session, job_id))


def read_job(engine: Engine, job_id: int) -> JobPublic:
    """:func:`get_job` with its own short session (the polled route)."""
    with Session(engine) as session:
        return get_job(session, job_id)


def list_jobs(session: Session, offset: int, limit: int, status: Optional[JobStatus] = None) -> JobsPublic:
    query = select(Job)
    count = select(sa.func.count()).select_from(Job)
    if status is not None:
        query = query.where(Job.status == status)
        count = count.where(Job.status == status)
    jobs = session.exec(query.order_by(Job.id.desc()).offset(offset).limit(limit)).all()
    return JobsPublic(data=[JobPublic.of(j) for j in jobs], count=session.exec(count).one(),
                      offset=offset, limit=limit)


def cancel_job(session: Session, job_id: int, manager: Optional[JobManager]) -> JobPublic:
    """Queued: cancelled at once. Running: flagged, and its workers stopped within seconds."""
    job = _job(session, job_id)
    if job.status in FINISHED:
        raise Conflict(f"job {job_id} is {job.status.value if hasattr(job.status, 'value') else job.status} "
                       "already; nothing to cancel")
    now = utcnow()
    # One statement each, conditional on the status, so a job finishing meanwhile stays finished.
    session.exec(sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.queued)
                 .values(status=JobStatus.cancelled, cancel_requested=True, finished_at=now, updated_at=now))
    session.exec(sa.update(Job).where(Job.id == job_id, Job.status == JobStatus.running)
                 .values(cancel_requested=True, updated_at=now))
    session.commit()
    if manager is not None:
        manager.cancel(job_id)
    session.refresh(job)
    return JobPublic.of(job)


# -- results ---------------------------------------------------------------------------------
def _scalar_measures(measures: dict, prefix: str = "") -> dict[str, float]:
    """Numeric measures, nested ones (``by_class``) flattened as ``by_class.slow.avg_delay_s``."""
    out: dict[str, Any] = {}
    for name, value in measures.items():
        if isinstance(value, dict):
            out.update(_scalar_measures(value, f"{prefix}{name}."))
        elif value is None or (isinstance(value, (int, float)) and not isinstance(value, bool)):
            out[f"{prefix}{name}"] = value
    return out


def job_results(engine: Engine, session: Session, job_id: int, level: float = 0.95) -> ResultsPublic:
    """Every point's mean and Student-t interval of every measure (the runner's statistics)."""
    job = _job(session, job_id)
    rows = DatabaseStore(engine, job_id).rows()
    names = sorted({n for r in rows for n in _scalar_measures(r["measures"])})
    points: dict[int, PointResult] = {}
    for name in names:
        for entry in summarize_points(rows, measure=name, level=level):
            point = points.setdefault(entry["point"], PointResult(
                point=entry["point"], values=entry["values"], n=0, measures={}))
            point.measures[name] = Interval(**{k: entry[k] for k in Interval.model_fields})
            point.n = max(point.n, entry["n"] + entry["n_missing"])
    return ResultsPublic(job_id=job_id, status=job.status, done_runs=len(rows), total_runs=job.total_runs,
                         level=level, points=[points[p] for p in sorted(points)])


def job_results_csv(engine: Engine, session: Session, job_id: int) -> str:
    """One line per finished run: ids, the varied values, seed, every measure, wall time."""
    job = _job(session, job_id)
    rows = DatabaseStore(engine, job_id).rows()
    varied = list(job.vary or {})
    flat = [_scalar_measures(r["measures"]) for r in rows]
    measure_names = sorted({n for f in flat for n in f})
    out = io.StringIO()
    writer = csv.writer(out, lineterminator="\n")
    writer.writerow(["job_id", "key", "point", "rep", "seed", *varied, *measure_names, "wall_s", "version"])
    for row, measures in zip(rows, flat):
        values = row.get("values") or {}
        writer.writerow([job_id, row["key"], row["point"], row["rep"], row.get("seed"),
                         *[_csv_value(values.get(v)) for v in varied],
                         *[_csv_value(measures.get(n)) for n in measure_names],
                         _csv_value(row.get("wall_s")), row.get("version")])
    return out.getvalue()


def _csv_value(value: Any) -> Any:
    if value is None:
        return ""
    if isinstance(value, (list, dict)):
        return json.dumps(value)
    return value


FIGURE_AXES = ("q", "slow_fraction")
_figure_cache: "OrderedDict[tuple, bytes]" = OrderedDict()
_figure_lock = threading.Lock()


def figure_design(job: Job):
    """The runner's :class:`~app.lab.designs.FigureDesign` for this job's sweep: average delay
    against q or f, one line per controller. Conflict when the sweep is not of that shape."""
    from app.lab.designs import FigureDesign

    vary = job.vary or {}
    axes = [f for f in FIGURE_AXES if f in vary]
    others = [f for f in vary if f not in FIGURE_AXES and f != "controller"]
    if len(axes) != 1 or others:
        raise Conflict(f"job {job.id}: the figure plots average delay against q or slow_fraction, one line per "
                       f"controller; this job varies {', '.join(vary) or 'nothing'} (vary exactly one of q, "
                       "slow_fraction, and optionally controller)")
    base = Scenario.from_dict(job.scenario)
    points = sweep_points(base, vary)
    controllers = tuple(dict.fromkeys(p.get("controller", base.controller) for p in points))
    axis = axes[0]
    axis_values = tuple(dict.fromkeys(p[axis] for p in points))
    title = (f"Job {job.id}: average delay vs. {'traffic flow volume' if axis == 'q' else 'share of slow vehicles'}"
             f" ({base.detection.upper()}, {base.rows}x{base.cols}, {base.duration_s / 3600:g} h)")
    return FigureDesign(number=0, detection=base.detection, axis=axis, axis_values=axis_values, fixed={},
                        controllers=controllers, title=title), base


def job_figure(engine: Engine, session: Session, job_id: int) -> bytes:
    """The runner's plot (:func:`app.lab.figures.plot_figure`) of the job's finished points, PNG."""
    job = _job(session, job_id)
    design, base = figure_design(job)
    rows = DatabaseStore(engine, job_id).rows()
    if not rows:
        raise Conflict(f"job {job_id} has no finished run to plot yet")
    cache_key = (engine.url.render_as_string(), job_id, len(rows), str(job.status))
    with _figure_lock:
        if cache_key in _figure_cache:
            _figure_cache.move_to_end(cache_key)
            return _figure_cache[cache_key]
    try:
        from app.lab import figures
    except ImportError as err:  # matplotlib is the 'plots' extra
        raise Unavailable(f"figures need the 'plots' extra (matplotlib): {err}") from None
    points = summarize_points(rows, measure="avg_delay_s")
    for point in points:
        point["values"].setdefault("controller", base.controller)
    n = max((p["n"] + p["n_missing"] for p in points), default=0)
    caption = (f"socsim job {job_id}: {len(rows)} of {job.total_runs} runs, up to {n} per point "
               f"(seeds {base.seed}…{base.seed + job.runs - 1}); 95 % Student-t intervals shaded; "
               f"socsim {core.__version__}")
    with tempfile.TemporaryDirectory(prefix="socsim-figure-") as tmp:
        path = figures.plot_figure(design, points, Path(tmp) / "figure.png", caption)  # a name of ours
        png = Path(path).read_bytes()
    with _figure_lock:
        _figure_cache[cache_key] = png
        while len(_figure_cache) > 32:
            _figure_cache.popitem(last=False)
    return png


# -- progress stream -------------------------------------------------------------------------
def _snapshot(engine: Engine, job_id: int) -> Optional[dict]:
    with Session(engine) as session:
        job = session.get(Job, job_id)
        return None if job is None else JobPublic.of(job).model_dump(mode="json")


async def job_events(engine: Engine, job_id: int, is_disconnected, poll_s: float = 0.5,
                     heartbeat_s: float = 15.0) -> AsyncIterator[str]:
    """Server-Sent Events: ``progress`` whenever the job changes, ``end`` once it has finished."""
    last = None
    quiet = 0.0
    n = 0
    while True:
        snap = await anyio.to_thread.run_sync(_snapshot, engine, job_id)
        if snap is None:
            yield "event: error\ndata: {\"detail\": \"job not found\"}\n\n"
            return
        key = (snap["status"], snap["done_runs"], snap["cancel_requested"], snap["error"])
        if key != last:
            last, quiet, n = key, 0.0, n + 1
            finished = snap["status"] in {s.value for s in FINISHED}
            yield f"id: {n}\nevent: {'end' if finished else 'progress'}\ndata: {json.dumps(snap)}\n\n"
            if finished:
                return
        elif quiet >= heartbeat_s:
            quiet = 0.0
            yield ": keep-alive\n\n"
        if await is_disconnected():
            return
        await asyncio.sleep(poll_s)
        quiet += poll_s


def get_job_exists(engine: Engine, job_id: int) -> None:
    with Session(engine) as session:
        _job(session, job_id)


# -- live sessions ---------------------------------------------------------------------------
COMPARE_FIELDS = ("controller", "controller_params", "detection")


def create_live(body: LiveCreate, settings: Settings, live: LiveManager) -> LiveSession:
    """Validate a live scenario (the job's rules and limits) and start its session."""
    try:
        base = Scenario.from_dict(body.scenario)
    except ConfigError as err:
        raise from_config_error(err) from None
    check_limits(base.to_dict(), settings, None)
    scenarios = [base]
    if body.compare is not None:
        for key in body.compare:
            if key not in COMPARE_FIELDS:
                raise FieldError(["body", "compare", str(key)],
                                 f"{key}: compare mode changes only {', '.join(COMPARE_FIELDS)}; both simulations "
                                 "share the seed, the demand and the network")
        try:
            scenarios.append(base.replace(**body.compare))
        except ConfigError as err:
            raise FieldError(["body", "compare", *str(err.field).split(".")], str(err)) from None
    try:
        speed = parse_speed(body.speed)
    except CommandError as err:
        raise FieldError(["body", "speed"], err.msg) from None
    try:
        return live.create(scenarios, speed=speed, paused=body.paused)
    except SessionLimit as err:
        raise FieldError(["body"], str(err), 429, "limit_exceeded") from None


def live_public(session: LiveSession) -> LivePublic:
    runs = list(session.runs)
    return LivePublic(id=session.id, ws=f"/api/live/{session.id}", compare=len(runs) == 2,
                      scenarios=[json_plain(r.sim.scenario.to_dict()) for r in runs], t=session.t,
                      clients=session.n_clients, speed=session.speed, paused=session.paused)


def scenario_schema() -> dict:
    """Every scenario field with its default and, for numbers, its inclusive range."""
    from core.config import CHOICES, LIMITS

    defaults = Scenario().to_dict()
    fields = []
    for name, default in defaults.items():
        entry = {"name": name, "default": json_plain(default)}
        if name in LIMITS:
            lo, hi, unit = LIMITS[name]
            entry.update(minimum=lo, maximum=hi, unit=unit)
        if name in CHOICES:
            entry["choices"] = list(CHOICES[name])
        if name == "controller":
            entry["choices"] = registry.names()
        fields.append(entry)
    return {"fields": fields}


def _fig1_steps(cells: list[int], stop_cell: int, horizon: int, vmax: int, v_start: int) -> list[dict]:
    """One endpoint of a red approach stepped by the core kernel (:func:`core.interval.endpoint_step`):
    per update t = 0 … horizon the cells x(t) the vehicles stand in, the velocities v(t) the rule
    gives them there (eqs. 1–2), the vehicles at v = 0 and the running count S (eqs. 5–6)."""
    import numpy as np

    from core.interval import endpoint_step

    order = sorted(cells, reverse=True)             # front first, as the kernel wants
    n = len(order)
    x = np.array([order], np.int64)
    v = np.minimum(np.full((1, n), v_start, np.int64), vmax)
    steps, total = [], 0
    for t in range(horizon + 1):
        before = [int(c) for c in x[0]]
        zeros = int(endpoint_step(x, v, 0, n, vmax, stop_cell, True))
        total += zeros
        steps.append({"t": t, "cells": before, "velocity": [int(c) for c in v[0]], "next_cells": [int(c) for c in x[0]],
                      "zeros": zeros, "total": total})
    return steps


def _algorithm2_trace(lo, hi, current: int) -> list[dict]:
    """Algorithm 2's comparisons in its own order (:func:`core.interval.algorithm2`), each with its
    outcome from the core predicates: first every other action against the current one (is it
    certainly cheaper?), then, once one is, the remaining ones against it (possibly cheaper?)."""
    from core.interval import algorithm2, certainly_less, possibly_less

    m = len(lo)
    best, a, trace = current, 0, []
    while a < m and best == current:
        if a != current:
            certain = bool(certainly_less(lo[a], hi[a], lo[current], hi[current]))
            trace.append({"kind": "certainly", "action": a + 1, "against": current + 1, "result": certain,
                          "possibly": bool(possibly_less(lo[a], hi[a], lo[current], hi[current]))})
            if certain:
                best = a
        a += 1
    while a < m:
        possible = bool(possibly_less(lo[a], hi[a], lo[best], hi[best]))
        trace.append({"kind": "possibly", "action": a + 1, "against": best + 1, "result": possible})
        if possible:
            best = a
        a += 1
    if best != int(algorithm2(lo, hi, current)):   # the trace walks the kernel's own loop
        raise AssertionError("teaching trace disagrees with core.interval.algorithm2")
    return trace


def teaching() -> dict:
    """The guided example's numbers, computed by the model itself (never hardcoded in the page).

    Fig. 1: one red approach, stop line in cell 11, horizon 6 s, V_max = [1, 2]; two
    arrangements of three vehicles. Fig. 2: Algorithm 2 with three actions, action 1 current.
    """
    import numpy as np

    from core.interval import algorithm2, certainly_less, choice_is_certain, lane_cost, possibly_less

    from core.interval import VMAX_INTERVAL

    fig1 = []
    for label, cells in (("a", [1, 3, 10]), ("b", [0, 4, 8])):
        lo, hi = lane_cost(cells, stop_cell=11, horizon=6)
        # the same numbers step by step: each endpoint velocity (V_max = 1, 2) advanced by the kernel
        endpoints = [{"vmax": vm, "steps": _fig1_steps(cells, 11, 6, vm, VMAX_INTERVAL[1])} for vm in VMAX_INTERVAL]
        if sorted(e["steps"][-1]["total"] for e in endpoints) != [int(lo), int(hi)]:
            raise AssertionError("teaching steps disagree with core.interval.lane_cost")
        fig1.append({"label": label, "cells": cells, "stop_cell": 11, "horizon": 6, "vmax": list(VMAX_INTERVAL),
                     "cost": [int(lo), int(hi)], "endpoints": endpoints})
    fig2 = []
    for label, costs in (("a", [[10, 20], [8, 15], [15, 25]]), ("b", [[20, 30], [14, 22], [12, 18]])):
        lo = np.array([c[0] for c in costs], np.float64)
        hi = np.array([c[1] for c in costs], np.float64)
        chosen = int(algorithm2(lo, hi, 0))
        relations = []
        for a in range(1, len(costs)):
            relations.append({"action": a + 1,
                              "certainly_below_current": bool(certainly_less(lo[a], hi[a], lo[0], hi[0])),
                              "possibly_below_current": bool(possibly_less(lo[a], hi[a], lo[0], hi[0]))})
        extra = {}
        if chosen not in (0,):
            others = [b for b in range(len(costs)) if b not in (0, chosen)]
            extra["possibly_below"] = [b + 1 for b in others
                                       if possibly_less(lo[chosen], hi[chosen], lo[b], hi[b])]
        fig2.append({"label": label, "current": 1, "costs": costs, "chosen": chosen + 1,
                     "certain": bool(choice_is_certain(lo, hi, chosen)), "relations": relations,
                     "trace": _algorithm2_trace(lo, hi, 0), **extra})
    return {"fig1": fig1, "fig2": fig2}
