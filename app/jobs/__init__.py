"""Job execution for the web service, one module per concern:

- :mod:`app.jobs.store` — :class:`DatabaseStore`, the runner's result store over the ``run``
  table (one row per finished run, committed at once; what makes a restart resume);
- :mod:`app.jobs.plan` — the plan a job row keeps from its submission, and its runs rebuilt
  from it;
- :mod:`app.jobs.executors` — where runs execute: the local pool at background priority
  (:class:`NicedExecutor`) or a Dask cluster (:class:`DaskExecutor`), chosen by
  :func:`executor_factory` from the settings;
- :mod:`app.jobs.pool` — :class:`ServicePool`, the local pool: workers that die with the server,
  runs lost with a dead worker run again;
- :mod:`app.jobs.lease` — job leases: one server per running job on a shared database;
- :mod:`app.jobs.manager` — :class:`JobManager`, the dispatcher that runs queued jobs;
- :mod:`app.jobs.worker` — what runs inside a local worker process (priority, kernel warm-up).

The names are loaded on first use (``from app.jobs import JobManager`` works as usual), so that
a spawned worker unpickling a task of :mod:`app.jobs.worker` imports that module and the runner
only, not the service's database and web stack.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

_EXPORTS = {
    "DatabaseStore": "store",
    "DaskExecutor": "executors",
    "NicedExecutor": "executors",
    "executor_factory": "executors",
    "JobManager": "manager",
    "ServicePool": "pool",
    "WorkerLost": "pool",
    "job_specs": "plan",
    "plan_record": "plan",
}

__all__ = ["DaskExecutor", "DatabaseStore", "JobManager", "NicedExecutor", "ServicePool", "WorkerLost",
           "executor_factory", "job_specs", "plan_record"]

if TYPE_CHECKING:
    from app.jobs.executors import DaskExecutor, NicedExecutor, executor_factory
    from app.jobs.manager import JobManager
    from app.jobs.plan import job_specs, plan_record
    from app.jobs.pool import ServicePool, WorkerLost
    from app.jobs.store import DatabaseStore


def __getattr__(name: str) -> Any:
    module = _EXPORTS.get(name)
    if module is None:
        raise AttributeError(f"module 'app.jobs' has no attribute {name!r}")
    value = getattr(importlib.import_module(f"app.jobs.{module}"), name)
    globals()[name] = value
    return value


def __dir__() -> list[str]:
    return sorted(set(globals()) | set(__all__))
