"""The lab: experiments built on one run of the model (:mod:`core.run`).

- :mod:`app.lab.sweep` — plan a sweep (points × replications, common random numbers) and run it;
- :mod:`app.lab.executors` — where runs execute (this process, a pool of worker processes);
- :mod:`app.lab.store` — where rows go (:class:`~app.lab.store.JsonlStore`, resumable);
- :mod:`app.lab.designs` — the paper's Figs. 5–8;
- :mod:`app.lab.reproduce`, :mod:`app.lab.claims`, :mod:`app.lab.figures`,
  :mod:`app.lab.behaviour` — ``socsim reproduce``: CSV, PNG, the claims and the behaviour tables;
- :mod:`app.lab.ablation` — ``socsim reproduce --ablation``: the open readings one at a time;
- :mod:`app.lab.calibration` — the saturation-flow experiment behind SOC's constant.

The names a script needs are importable from here::

    from app.lab import JsonlStore, plan_runs, run_sweep, summarize_points, paired_differences
"""

from app.lab.designs import PAPER_DESIGN_POINTS, PAPER_FIGURES, PAPER_RUNS_PER_POINT, FigureDesign
from app.lab.executors import Executor, ProcessExecutor, SerialExecutor, default_workers
from app.lab.store import JsonlStore, ResultStore
from app.lab.sweep import MAX_RUNS, plan_runs, progress_bar, run_sweep, sweep_points
from core.run import CORE_HASH, RunCancelled, RunFailed, RunSpec, json_plain, run_one, scenario_key, warm_kernels
from core.stats import measure_value, paired_differences, summarize_points, t_interval, t_quantile

__all__ = [
    "RunSpec", "sweep_points", "plan_runs", "run_one", "RunCancelled", "RunFailed", "json_plain",
    "Executor", "SerialExecutor", "ProcessExecutor", "ResultStore", "JsonlStore", "run_sweep", "progress_bar",
    "warm_kernels", "default_workers", "scenario_key", "CORE_HASH", "MAX_RUNS",
    "t_interval", "t_quantile", "summarize_points", "paired_differences", "measure_value",
    "FigureDesign", "PAPER_FIGURES", "PAPER_DESIGN_POINTS", "PAPER_RUNS_PER_POINT",
]
