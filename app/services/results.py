"""A job's results: per-point statistics, the runs as CSV, the figure."""

from __future__ import annotations

import csv
import io
import json
import tempfile
import threading
from collections import OrderedDict
from pathlib import Path
from typing import Any

from sqlalchemy.engine import Engine
from sqlmodel import Session

import core
from app.errors import Conflict, Unavailable
from app.jobs import DatabaseStore
from app.services.jobs import job_row
from app.models import Interval, Job, PointResult, \
    ResultsPublic
from core.config import Scenario
from app.lab.sweep import sweep_points
from core.stats import summarize_points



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
    job = job_row(session, job_id)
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
    job = job_row(session, job_id)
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
    job = job_row(session, job_id)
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
