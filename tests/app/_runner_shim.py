"""TEMPORARY stand-in for core.experiments (branch exp) until it is merged: the fixed
interface only, just enough for the service tests. Installed as ``core.experiments`` by
tests/app/conftest.py only when the real module is missing. Delete after the merge."""

from __future__ import annotations

import concurrent.futures as cf
import hashlib
import itertools
import json
import math
import multiprocessing as mp
import time
from dataclasses import dataclass

import core
from core.config import ConfigError, Scenario
from core.simulation import Simulation


class RunCancelled(Exception):
    pass


class RunFailed(Exception):
    def __init__(self, spec, cause):
        self.spec, self.cause = spec, cause
        super().__init__(f"{spec.key}: {cause!r}")


@dataclass(frozen=True)
class RunSpec:
    point: int
    rep: int
    values: dict
    scenario: dict
    key: str


def sweep_points(base, vary):
    if not vary:
        return [{}]
    names = list(vary)
    for n in names:
        if not isinstance(vary[n], (list, tuple)) or not vary[n]:
            raise ConfigError(f"vary.{n}", "must be a non-empty list")
    pts = [dict(zip(names, combo)) for combo in itertools.product(*(vary[n] for n in names))]
    for p in pts:
        try:
            base.replace(**p)
        except ConfigError as e:
            raise ConfigError(f"vary.{e.field}", e.message) from None
        except TypeError as e:
            raise ConfigError(f"vary.{names[0]}", str(e)) from None
    return pts


def plan_runs(base, vary, runs):
    if isinstance(runs, bool) or not isinstance(runs, int) or runs < 1:
        raise ConfigError("runs", f"must be an integer >= 1 (got {runs!r})")
    specs = []
    for i, values in enumerate(sweep_points(base, vary)):
        for rep in range(runs):
            sc = base.replace(**values, seed=base.seed + rep).to_dict()
            key = hashlib.sha1(json.dumps(sc, sort_keys=True).encode()).hexdigest()[:16]
            specs.append(RunSpec(i, rep, dict(values), sc, key))
    return specs


def run_one(spec, should_stop=None, chunk_s=600):
    t0 = time.perf_counter()
    sim = Simulation(Scenario.from_dict(spec.scenario))
    while not sim.finished:
        if should_stop is not None and should_stop():
            raise RunCancelled(spec.key)
        sim.step(chunk_s)
    res = sim.result()
    return {"key": spec.key, "point": spec.point, "rep": spec.rep, "seed": spec.scenario["seed"],
            "version": core.__version__, "values": spec.values, "scenario": spec.scenario,
            "measures": res.measures, "wall_s": time.perf_counter() - t0}


class Executor:
    def map_unordered(self, fn, items):
        raise NotImplementedError

    def close(self, cancel=False):
        pass


class SerialExecutor(Executor):
    def map_unordered(self, fn, items):
        for item in items:
            yield fn(item)


class ProcessExecutor(Executor):
    def __init__(self, workers=None):
        self.pool = cf.ProcessPoolExecutor(workers, mp_context=mp.get_context("spawn"))

    def map_unordered(self, fn, items):
        futs = [self.pool.submit(fn, it) for it in items]
        for f in cf.as_completed(futs):
            yield f.result()

    def close(self, cancel=False):
        if cancel:
            for p in list((self.pool._processes or {}).values()):
                p.terminate()
        self.pool.shutdown(wait=not cancel, cancel_futures=cancel)


def run_sweep(specs, store, executor=None, progress=True, should_stop=None):
    executor = executor or SerialExecutor()
    done = store.done_keys()
    todo = [s for s in specs if s.key not in done]
    n = len(specs) - len(todo)
    by_key = {s.key: s for s in todo}

    def call(spec):
        return run_one(spec)

    try:
        for row in executor.map_unordered(run_one, todo):
            store.add(row)
            n += 1
            if callable(progress):
                progress(n, len(specs))
            if should_stop is not None and should_stop():
                raise RunCancelled()
    except RunCancelled:
        raise
    except Exception as e:
        if should_stop is not None and should_stop():
            raise RunCancelled() from e
        raise RunFailed(next(iter(by_key.values())), e) from e
    return store.rows()


def t_interval(values, level=0.95):
    n = len(values)
    mean = sum(values) / n
    sd = math.sqrt(sum((v - mean) ** 2 for v in values) / (n - 1)) if n > 1 else float("nan")
    hw = 2.0 * sd / math.sqrt(n) if n > 1 else float("nan")
    return {"mean": mean, "sd": sd, "n": n, "ci_lo": mean - hw, "ci_hi": mean + hw, "half_width": hw}


def summarize_points(rows, measure="avg_delay_s"):
    return []
