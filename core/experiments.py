"""Experiment runner (SPEC §7): sweeps of scenarios, replications, a resumable results store.

A *sweep* is a base :class:`~core.config.Scenario`, a cartesian product over any of its fields
(``vary``) and a number of replications per point. Replication ``r`` of every point uses seed
``base.seed + r``, so all points share the seeds — common random numbers: controllers are
compared on identical demand, and :func:`paired_differences` can exploit it::

    base = Scenario(grid=(4, 4), duration_s=10800, detection="rvd")
    specs = plan_runs(base, {"q": [360, 540], "controller": ["soc", "soc2m"]}, runs=10)
    rows = run_sweep(specs, JsonlStore("results.jsonl"))      # all cores, progress bar
    summarize_points(rows)          # mean, sd, n, 95 % Student-t interval per point
    paired_differences(rows)        # soc − soc2m per q, on shared seeds

Pieces, each replaceable:

- :class:`RunSpec` — one run: its point, replication, varied values, full scenario and a
  stable ``key`` (sha256 of the canonical scenario JSON and the software version).
- :func:`run_one` — executes a spec and returns its *row* (JSON-serializable; one per run).
- :class:`Executor` — where runs execute: :class:`SerialExecutor` (this process),
  :class:`ProcessExecutor` (spawned worker processes; the web service adds its own pool or a
  Dask cluster behind the same two methods).
- :class:`ResultStore` — where rows go: :class:`JsonlStore` appends one fsync'ed JSON line
  per finished run, so a sweep killed at any moment resumes where it stopped (finished keys
  are skipped) and never stores a run twice.
- :func:`run_sweep` — ties them together.

Worker processes load the compiled kernels from the numba cache (``core/__init__.py``);
before a :class:`ProcessExecutor` starts, :func:`run_sweep` loads or compiles each kernel the
sweep needs once in this process (:func:`warm_kernels`), so workers never compile in
parallel. Statistics (:func:`t_interval`, :func:`summarize_points`,
:func:`paired_differences`) live in :mod:`core.stats` and are re-exported here.

This module imports the standard library, numpy and ``core`` only (tqdm lazily, for the bar).
"""

from __future__ import annotations

import abc
import copyreg
import dataclasses
import functools
import hashlib
import itertools
import json
import math
import multiprocessing
import os
import pickle
import signal
import sys
import threading
import time
import traceback
from concurrent.futures import FIRST_COMPLETED, ProcessPoolExecutor, wait
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable, Iterable, Iterator, Mapping, Optional, Sequence, Union

import core
from core.config import LIMITS, ConfigError, Scenario
from core.stats import measure_value, paired_differences, summarize_points, t_interval, t_quantile

__all__ = [
    "RunSpec", "sweep_points", "plan_runs", "run_one", "RunCancelled", "RunFailed",
    "Executor", "SerialExecutor", "ProcessExecutor", "ResultStore", "JsonlStore", "run_sweep",
    "warm_kernels", "default_workers", "scenario_key", "CORE_HASH",
    "t_interval", "t_quantile", "summarize_points", "paired_differences", "measure_value",
    "FigureDesign", "PAPER_FIGURES", "PAPER_DESIGN_POINTS", "PAPER_RUNS_PER_POINT",
]

#: Hash of the sources of ``core/`` (the numba cache key). ``core.__version__`` does not change
#: with every edit, so rows carry this too: it tells which exact model produced a number.
CORE_HASH = core._source_hash()

MAX_RUNS = 1_000_000

# ConfigError(field, message) does not survive pickling by default (its args hold the joined
# text); a run that fails in a worker process must come back with its field intact.
copyreg.pickle(ConfigError, lambda err: (ConfigError, (err.field, err.message)))


# --------------------------------------------------------------------------------------
# planning


def scenario_key(scenario: Mapping, version: str = core.__version__) -> str:
    """Stable id of a run: sha256 hex of the canonical JSON of ``scenario`` and ``version``."""
    text = json.dumps({"scenario": scenario, "version": version}, sort_keys=True, separators=(",", ":"),
                      allow_nan=False)
    return hashlib.sha256(text.encode()).hexdigest()


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep. Picklable; ``key`` identifies it across processes and restarts."""

    point: int          # index of the point in sweep order
    rep: int            # replication index 0 … runs − 1
    values: dict        # the varied field values of this point, normalized (e.g. {"q": 540.0})
    scenario: dict      # full Scenario.to_dict() of this run; seed = base seed + rep
    key: str            # scenario_key(scenario)

    @property
    def seed(self) -> int:
        return int(self.scenario["seed"])

    def __hash__(self) -> int:  # the dict fields are unhashable; the key identifies the run
        return hash(self.key)


def _field_names() -> list[str]:
    return [f.name for f in dataclasses.fields(Scenario)]


def sweep_points(base: Scenario, vary: Optional[Mapping[str, Sequence]]) -> list[dict]:
    """The points of the cartesian product of ``vary`` over ``base``, in order of ``vary``'s keys
    (last key fastest). Each point is ``{field: normalized value}`` (as ``Scenario.to_dict``
    writes it: ``q`` a float, ``grid`` a list).

    Every point is validated by building ``base.replace(**values)``; a problem raises
    :class:`ConfigError` with field ``vary.<field>``: unknown field, the seed (set by the
    replications), not a list, an empty list, a value listed twice, a bad value. Varying
    ``controller`` resets ``controller_params`` unless those are varied too (as
    ``Scenario.replace`` does).
    """
    if vary is None:
        vary = {}
    if not isinstance(vary, Mapping):
        raise ConfigError("vary", f"must map field names to lists of values (got {type(vary).__name__})")
    known = _field_names()
    lists: dict[str, list] = {}
    for name, values in vary.items():
        if name == "seed":
            raise ConfigError("vary.seed", "cannot be varied: replication r of every point runs seed "
                                           "base seed + r (set the base seed and the number of runs instead)")
        if name not in known:
            raise ConfigError(f"vary.{name}", f"unknown field; known fields: {', '.join(sorted(known))}")
        if isinstance(values, (str, bytes, Mapping)) or not isinstance(values, Iterable):
            raise ConfigError(f"vary.{name}", f"must be a list of values (got {values!r})")
        values = list(values)
        if not values:
            raise ConfigError(f"vary.{name}", "must list at least one value (got an empty list)")
        lists[name] = values
    names = list(lists)
    points: list[dict] = []
    for combo in itertools.product(*(range(len(lists[n])) for n in names)):
        changes = {n: lists[n][i] for n, i in zip(names, combo)}
        try:
            scenario = base.replace(**changes)
        except ConfigError as err:
            root = err.field.split(".")[0]
            field = f"vary.{err.field}" if root in lists else f"vary.{names[-1] if names else 'scenario'}"
            raise ConfigError(field, f"{err.message} (at point {changes!r})") from None
        data = scenario.to_dict()
        points.append({n: data[n] for n in names})
    # A value listed twice (after normalization: 540 and 540.0) would run one point twice.
    strides = [int(_prod(len(lists[m]) for m in names[k + 1:])) for k in range(len(names))]
    for k, name in enumerate(names):
        seen: dict[str, Any] = {}
        for i in range(len(lists[name])):
            norm = json.dumps(points[i * strides[k]][name], sort_keys=True)
            if norm in seen:
                raise ConfigError(f"vary.{name}", f"value {lists[name][i]!r} is listed twice "
                                                  f"(same as {seen[norm]!r})")
            seen[norm] = lists[name][i]
    return points


def _prod(values: Iterable[int]) -> int:
    out = 1
    for v in values:
        out *= v
    return out


def plan_runs(base: Scenario, vary: Optional[Mapping[str, Sequence]], runs: int) -> list[RunSpec]:
    """Every run of the sweep: points × replications, point-major, rep-minor.

    Replication ``r`` of every point has seed ``base.seed + r`` (common random numbers).
    """
    if isinstance(runs, bool) or not isinstance(runs, int) or not (1 <= runs <= MAX_RUNS):
        raise ConfigError("runs", f"must be an integer between 1 and {MAX_RUNS:,} (got {runs!r})")
    seed_max = int(LIMITS["seed"][1])
    if base.seed + runs - 1 > seed_max:
        raise ConfigError("runs", f"seeds {base.seed} … {base.seed + runs - 1} exceed the largest seed {seed_max}")
    specs = []
    for p, values in enumerate(sweep_points(base, vary)):
        point = base.replace(**values).to_dict()
        for rep in range(runs):
            scenario = dict(point, seed=base.seed + rep)
            specs.append(RunSpec(point=p, rep=rep, values=dict(values), scenario=scenario,
                                 key=scenario_key(scenario)))
    return specs


# --------------------------------------------------------------------------------------
# running one


class RunCancelled(Exception):
    """A run or sweep was stopped on request (``should_stop`` returned True)."""


class RunFailed(Exception):
    """A run raised; ``spec`` is the run, ``cause`` the exception. Rows stored before stay."""

    def __init__(self, spec: RunSpec, cause: BaseException, traceback_text: str = ""):
        self.spec = spec
        self.cause = cause
        self.traceback_text = traceback_text
        super().__init__(f"run {spec.key[:16]} (point {spec.point} {spec.values}, rep {spec.rep}, "
                         f"seed {spec.seed}) failed: {type(cause).__name__}: {cause}")

    def __reduce__(self):
        return (RunFailed, (self.spec, self.cause, self.traceback_text))


def run_one(spec: RunSpec, should_stop: Optional[Callable[[], bool]] = None, chunk_s: int = 600) -> dict:
    """Run ``spec`` to the end in chunks of ``chunk_s`` simulated seconds and return its row.

    ``should_stop`` is called between chunks; if it returns True, :class:`RunCancelled` is
    raised. The row::

        {"key", "point", "rep", "seed", "version", "core_hash", "values", "scenario",
         "measures": {every measure of SimulationResult.to_dict() but scenario/seed/version},
         "wall_s"}
    """
    from core.simulation import Simulation  # late: keeps planning free of the kernels

    if isinstance(chunk_s, bool) or not isinstance(chunk_s, int) or chunk_s < 1:
        raise ConfigError("chunk_s", f"must be an integer >= 1 s (got {chunk_s!r})")
    scenario = Scenario.from_dict(spec.scenario)
    start = time.perf_counter()
    sim = Simulation(scenario)
    while not sim.finished:
        if should_stop is not None and should_stop():
            raise RunCancelled(f"run {spec.key[:16]} stopped at t = {sim.t} s")
        sim.step(chunk_s)
    result = sim.result().to_dict()
    wall = time.perf_counter() - start
    for name in ("scenario", "seed", "version"):
        result.pop(name)
    return {
        "key": spec.key,
        "point": spec.point,
        "rep": spec.rep,
        "seed": scenario.seed,
        "version": core.__version__,
        "core_hash": CORE_HASH,
        "values": dict(spec.values),
        "scenario": dict(spec.scenario),
        "measures": _plain(result),
        "wall_s": wall,
    }


def _plain(value: Any) -> Any:
    """JSON-safe copy: numpy scalars to Python, non-finite floats to None."""
    if isinstance(value, Mapping):
        return {str(k): _plain(v) for k, v in value.items()}
    if isinstance(value, (list, tuple)):
        return [_plain(v) for v in value]
    if hasattr(value, "item") and not isinstance(value, (str, bytes)):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _execute(spec: RunSpec, should_stop: Optional[Callable[[], bool]] = None) -> tuple:
    """What executors run: ``("ok", row)`` or ``("error", key, exception, traceback text)``.

    Failures come back as values so that :func:`run_sweep` knows *which* run failed, whatever
    the executor; an exception that would not survive pickling is replaced by a RuntimeError
    carrying its text. :class:`RunCancelled` propagates.
    """
    try:
        return ("ok", run_one(spec, should_stop))
    except RunCancelled:
        raise
    except Exception as exc:  # noqa: BLE001 — reported to the caller as RunFailed
        text = traceback.format_exc()
        try:
            pickle.loads(pickle.dumps(exc))
            portable: BaseException = exc
        except Exception:  # noqa: BLE001
            portable = RuntimeError(f"{type(exc).__name__}: {exc}")
        return ("error", spec.key, portable, text)


def warm_kernels(pairs: Iterable[tuple[str, str]]) -> None:
    """Load (or compile, once) the kernels of each (controller, detection) in this process.

    Done before worker processes start, so that a cold cache is filled once instead of by
    every worker at the same time.
    """
    from core.simulation import Simulation

    for controller, detection in sorted(set(pairs)):
        Simulation(Scenario(grid=(1, 1), duration_s=2, controller=controller, detection=detection)).step(2)


# --------------------------------------------------------------------------------------
# executors


class Executor(abc.ABC):
    """Where runs execute. Two methods; the service plugs in its own pool or Dask.

    ``in_process`` is True for executors that call ``fn`` in the calling process (so a
    non-picklable ``should_stop`` may be passed into the runs).
    """

    in_process: bool = False

    @abc.abstractmethod
    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        """Yield ``fn(item)`` for every item as each finishes (any order). An exception raised by
        ``fn`` is re-raised while iterating. After ``close(cancel=True)`` the iteration ends."""

    @abc.abstractmethod
    def close(self, cancel: bool = False) -> None:
        """Release the executor. ``cancel=True``: drop pending items and stop running ones as
        soon as possible. Closing twice is harmless."""

    def __enter__(self) -> "Executor":
        return self

    def __exit__(self, exc_type, exc, tb) -> None:
        self.close(cancel=exc_type is not None)


class SerialExecutor(Executor):
    """Runs every item in the calling process, one after the other."""

    in_process = True

    def __init__(self) -> None:
        self._cancelled = threading.Event()

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        for item in items:
            if self._cancelled.is_set():
                return
            yield fn(item)

    def close(self, cancel: bool = False) -> None:
        if cancel:
            self._cancelled.set()


def default_workers() -> int:
    """Cores this process may use (its CPU affinity where the OS reports one), at least 1."""
    try:
        return max(1, len(os.sched_getaffinity(0)))
    except (AttributeError, OSError):
        return max(1, os.cpu_count() or 1)


def _worker_init() -> None:
    # Ctrl-C goes to the whole process group; the parent decides what to stop.
    signal.signal(signal.SIGINT, signal.SIG_IGN)


class ProcessExecutor(Executor):
    """A pool of ``workers`` spawned processes (default: every core, :func:`default_workers`).

    ``spawn`` (not fork): a fresh interpreter per worker, safe with threads and numba, the same
    on every OS; workers load the compiled kernels from the numba cache. At most
    ``2 × workers`` items are submitted at a time, so a cancel has little to drop.
    ``close(cancel=True)`` — also from another thread while one iterates — terminates the
    workers, which stops running items at once.
    """

    def __init__(self, workers: Optional[int] = None):
        if workers is None:
            workers = default_workers()
        if isinstance(workers, bool) or not isinstance(workers, int) or workers < 1:
            raise ConfigError("workers", f"must be an integer >= 1 (got {workers!r})")
        self.workers = workers
        self._pool: Optional[ProcessPoolExecutor] = None
        self._cancelled = threading.Event()
        self._lock = threading.Lock()

    def _get_pool(self) -> ProcessPoolExecutor:
        with self._lock:
            if self._cancelled.is_set():
                raise RuntimeError("ProcessExecutor: closed")
            if self._pool is None:
                self._pool = ProcessPoolExecutor(max_workers=self.workers,
                                                 mp_context=multiprocessing.get_context("spawn"),
                                                 initializer=_worker_init)
            return self._pool

    def map_unordered(self, fn: Callable, items: Iterable) -> Iterator:
        pool = self._get_pool()
        source = iter(items)
        in_flight: set = set()
        window = 2 * self.workers

        def fill() -> None:
            while len(in_flight) < window and not self._cancelled.is_set():
                try:
                    item = next(source)
                except StopIteration:
                    return
                in_flight.add(pool.submit(fn, item))

        fill()
        while in_flight:
            done, _ = wait(in_flight, timeout=0.2, return_when=FIRST_COMPLETED)
            if self._cancelled.is_set():
                return
            for future in done:
                in_flight.discard(future)
                yield future.result()
                if self._cancelled.is_set():
                    return
            fill()

    def close(self, cancel: bool = False) -> None:
        with self._lock:
            pool, self._pool = self._pool, None
            if cancel:
                self._cancelled.set()
        if pool is None:
            return
        if not cancel:
            pool.shutdown(wait=True)
            return
        terminate = getattr(pool, "terminate_workers", None)  # Python ≥ 3.14
        if terminate is not None:
            terminate()
            pool.shutdown(wait=False, cancel_futures=True)
            return
        # Before 3.14 the pool offers no way to stop a running item: terminate its processes.
        processes = list((getattr(pool, "_processes", None) or {}).values())
        manager = getattr(pool, "_executor_manager_thread", None)
        pool.shutdown(wait=False, cancel_futures=True)
        for proc in processes:
            if proc.is_alive():
                proc.terminate()
        for proc in processes:
            proc.join(timeout=5)
            if proc.is_alive():
                proc.kill()
                proc.join(timeout=5)
        # The pool's manager thread notices the dead workers, fails the pending futures and
        # reaps the processes too; wait for it, so that nothing of the pool outlives close().
        if manager is not None and manager is not threading.current_thread():
            manager.join(timeout=10)


# --------------------------------------------------------------------------------------
# result stores


class ResultStore(abc.ABC):
    """Where finished rows go. ``add`` must make the row durable before it returns."""

    @abc.abstractmethod
    def done_keys(self) -> set[str]:
        """Keys of the rows stored so far."""

    @abc.abstractmethod
    def add(self, row: dict) -> None:
        """Store one row (a row whose key is already stored is ignored)."""

    @abc.abstractmethod
    def rows(self) -> list[dict]:
        """Every stored row, in the order stored."""


class JsonlStore(ResultStore):
    """One JSON object per line, appended and fsync'ed per row: a crash loses at most the row
    being written.

    On opening, a *torn* last line (no newline and not valid JSON: the process died while
    writing it) is ignored and cut off before the next append; an invalid line anywhere else
    is an error naming its line number. A key is never stored twice (also when the file
    already holds a duplicate: the first copy counts). ``header``, when given, is written as a
    ``{"_header": {...}}`` line — each invocation that writes to the file adds one, so the file
    records every command that wrote to it. One writer at a time.
    """

    def __init__(self, path: Union[str, os.PathLike], header: Optional[Mapping] = None):
        self.path = Path(path)
        self._lock = threading.Lock()
        self._rows: dict[str, dict] = {}
        self._headers: list[dict] = []
        self._valid_size = 0       # bytes up to the end of the last complete line
        self._needs_newline = False
        self._load()
        if header is not None:
            self._append({"_header": dict(header)})
            self._headers.append(dict(header))

    def _load(self) -> None:
        if not self.path.exists():
            return
        data = self.path.read_bytes()
        lines = data.split(b"\n")
        tail = lines.pop()             # b"" when the file ends with a newline
        offset = 0
        for number, line in enumerate(lines, start=1):
            offset += len(line) + 1
            if not line.strip():
                continue
            try:
                obj = json.loads(line)
            except ValueError:
                raise ValueError(f"{self.path}:{number}: not a JSON line (the store is damaged; "
                                 f"only a torn last line is repaired automatically)") from None
            self._take(obj, number)
        self._valid_size = offset
        if tail.strip():
            try:
                obj = json.loads(tail)
            except ValueError:
                return                 # torn: dropped, cut off before the next append
            self._take(obj, len(lines) + 1)
            self._valid_size = len(data)
            self._needs_newline = True

    def _take(self, obj: Any, number: int) -> None:
        if isinstance(obj, dict) and "_header" in obj:
            self._headers.append(obj["_header"])
        elif isinstance(obj, dict) and isinstance(obj.get("key"), str):
            self._rows.setdefault(obj["key"], obj)
        else:
            raise ValueError(f"{self.path}:{number}: neither a row (with a 'key') nor a header")

    def _append(self, obj: Mapping) -> None:
        line = json.dumps(obj, separators=(",", ":"), allow_nan=False).encode() + b"\n"
        with self._lock:
            created = not self.path.exists()
            if created:
                self.path.parent.mkdir(parents=True, exist_ok=True)
            elif self.path.stat().st_size > self._valid_size:
                os.truncate(self.path, self._valid_size)   # drop a torn last line
            if self._needs_newline:
                line = b"\n" + line
            fd = os.open(self.path, os.O_WRONLY | os.O_APPEND | os.O_CREAT, 0o644)
            try:
                view = memoryview(line)
                while view:
                    view = view[os.write(fd, view):]
                os.fsync(fd)
            finally:
                os.close(fd)
            if created:
                _fsync_dir(self.path.parent)
            self._valid_size += len(line)
            self._needs_newline = False

    def done_keys(self) -> set[str]:
        return set(self._rows)

    def add(self, row: dict) -> None:
        if not isinstance(row, Mapping) or not isinstance(row.get("key"), str):
            raise ValueError("row: must be a mapping with a string 'key'")
        if row["key"] in self._rows:
            return
        self._append(row)
        self._rows[row["key"]] = dict(row)

    def rows(self) -> list[dict]:
        return list(self._rows.values())

    def headers(self) -> list[dict]:
        """The ``_header`` records, oldest first."""
        return list(self._headers)

    def __len__(self) -> int:
        return len(self._rows)

    def __contains__(self, key: object) -> bool:
        return key in self._rows


def _fsync_dir(path: Path) -> None:
    try:
        fd = os.open(path, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


# --------------------------------------------------------------------------------------
# the sweep


def run_sweep(specs: Sequence[RunSpec], store: ResultStore, executor: Optional[Executor] = None,
              progress: Union[bool, Callable[[int, int], None]] = True,
              should_stop: Optional[Callable[[], bool]] = None) -> list[dict]:
    """Run every spec not yet in ``store`` and return the rows of all ``specs``.

    - Specs whose key is in ``store.done_keys()`` are skipped (resume); specs sharing a key run
      once.
    - The rest go through ``executor``; default: :class:`ProcessExecutor` on every core when
      more than one run is pending, else :class:`SerialExecutor`. An executor created here is
      closed here; one passed in is closed only on cancel or failure (``cancel=True``: its
      pending items are this sweep's).
    - Each row is added to ``store`` the moment it arrives.
    - ``progress=True``: a tqdm bar on stderr (runs done, runs/s, ETA); a callable receives
      ``(done, total)`` — already stored runs count as done — once at the start and after
      every row; ``False``: silent.
    - ``should_stop`` is checked before the start and after every row (and between the chunks
      of a run for an in-process executor); when True the executor is closed with
      ``cancel=True`` and :class:`RunCancelled` is raised. Ctrl-C does the same and re-raises.
    - A run that raises: executor cancelled, :class:`RunFailed` raised; earlier rows stay.

    Returned rows are sorted by (point, rep) and carry this sweep's ``point``/``rep``/
    ``values`` (a row stored by another sweep of the same scenario is relabelled).
    """
    by_key: dict[str, RunSpec] = {}
    for spec in specs:
        by_key.setdefault(spec.key, spec)
    done = store.done_keys()
    pending = [spec for key, spec in by_key.items() if key not in done]
    total = len(by_key)
    finished = total - len(pending)

    report, bar = _progress(progress, finished, total)
    own = executor is None
    if own:
        executor = ProcessExecutor() if len(pending) > 1 else SerialExecutor()
    cancel = True
    try:
        if should_stop is not None and should_stop():
            raise RunCancelled("sweep stopped before it started")
        if pending:
            if isinstance(executor, ProcessExecutor):
                warm_kernels((s.scenario["controller"], s.scenario["detection"]) for s in pending)
            fn: Callable = _execute
            if getattr(executor, "in_process", False) and should_stop is not None:
                fn = functools.partial(_execute, should_stop=should_stop)
            for outcome in executor.map_unordered(fn, pending):
                if outcome[0] == "error":
                    _, key, cause, text = outcome
                    raise RunFailed(by_key[key], cause, text)
                store.add(outcome[1])
                finished += 1
                report(finished, total)
                if should_stop is not None and should_stop() and finished < total:
                    raise RunCancelled(f"sweep stopped after {finished} of {total} runs")
            if finished < total:  # the executor was cancelled from outside
                raise RunCancelled(f"sweep stopped after {finished} of {total} runs")
        cancel = False
    finally:
        if bar is not None:
            bar.close()
        if own or cancel:
            executor.close(cancel=cancel)

    stored = {row["key"]: row for row in store.rows() if row.get("key") in by_key}
    rows = []
    for spec in specs:
        row = stored.get(spec.key)
        if row is None:  # the store lost a row it said was done
            raise RuntimeError(f"store: row {spec.key[:16]} reported done but missing")
        rows.append(dict(row, point=spec.point, rep=spec.rep, values=dict(spec.values)))
    rows.sort(key=lambda r: (r["point"], r["rep"]))
    return rows


def _progress(progress, finished: int, total: int):
    if callable(progress):
        progress(finished, total)
        return progress, None
    if not progress:
        return (lambda done, total: None), None
    from tqdm import tqdm

    bar = tqdm(total=total, initial=finished, unit="run", file=sys.stderr, dynamic_ncols=True,
               smoothing=0.1, desc="sweep")

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    return update, bar


# --------------------------------------------------------------------------------------
# the paper's design (SPEC §7)


RVD_CONTROLLERS = ("sotl", "soc", "soc2", "socm", "soc2m")
VSN_CONTROLLERS = ("soc", "soc2", "socm", "soc2m")
PAPER_Q = tuple(float(36 * k) for k in range(1, 21))        # 36, 72, …, 720 veh/h: 20 values
PAPER_F = tuple(k / 5 for k in range(6))                     # 0, 0.2, …, 1.0: 6 values


@dataclass(frozen=True)
class FigureDesign:
    """One of the paper's Figs. 5–8: detection, swept field and values, fixed field, controllers."""

    number: int
    detection: str
    axis: str                       # "q" or "slow_fraction"
    axis_values: tuple
    fixed: dict                     # the other of q / slow_fraction, held constant
    controllers: tuple
    title: str

    @property
    def n_points(self) -> int:
        return len(self.axis_values) * len(self.controllers)

    def base(self, grid=(4, 4), duration_s: int = 10800, seed: int = 1) -> Scenario:
        return Scenario(grid=grid, duration_s=duration_s, seed=seed, detection=self.detection, **self.fixed)

    def vary(self) -> dict:
        return {self.axis: list(self.axis_values), "controller": list(self.controllers)}

    def plan(self, runs: int, grid=(4, 4), duration_s: int = 10800, seed: int = 1) -> list[RunSpec]:
        return plan_runs(self.base(grid, duration_s, seed), self.vary(), runs)


PAPER_FIGURES: dict[int, FigureDesign] = {
    5: FigureDesign(5, "rvd", "q", PAPER_Q, {"slow_fraction": 0.2}, RVD_CONTROLLERS,
                    "Average delay vs. traffic flow volume (RVD scenario, f = 20 %)"),
    6: FigureDesign(6, "rvd", "slow_fraction", PAPER_F, {"q": 540.0}, RVD_CONTROLLERS,
                    "Average delay vs. percentage of slow vehicles (RVD scenario, q = 540 veh/h)"),
    7: FigureDesign(7, "vsn", "q", PAPER_Q, {"slow_fraction": 0.2}, VSN_CONTROLLERS,
                    "Average delay vs. flow volume (VSN scenario, f = 20 %)"),
    8: FigureDesign(8, "vsn", "slow_fraction", PAPER_F, {"q": 540.0}, VSN_CONTROLLERS,
                    "Average delay vs. percentage of slow vehicles (VSN scenario, q = 540 veh/h)"),
}

#: 20 × 5 + 6 × 5 + 20 × 4 + 6 × 4 = 100 + 30 + 80 + 24 = 234, the paper's count. Nine of them
#: are the same scenario twice (Fig. 5 at q = 540 is Fig. 6 at f = 20 %, five controllers; Figs.
#: 7/8 likewise, four): 225 distinct scenarios. Each figure keeps its own store, so a figure's
#: files stand alone; the shared points are run once per figure, as in the paper's count.
PAPER_DESIGN_POINTS = sum(fig.n_points for fig in PAPER_FIGURES.values())
PAPER_RUNS_PER_POINT = 100
