"""Deprecated (0.3.0 removes it): the experiment runner moved out of the model.

One run lives in :mod:`core.run` (``RunSpec``, ``run_one``, ``scenario_key``, …); sweeps,
executors, stores and the paper's designs live in :mod:`app.lab` (``plan_runs``, ``run_sweep``,
``JsonlStore``, ``PAPER_FIGURES``, …). Importing a name from here still works and warns once,
naming its new home; this forwarding module is the only place in ``core/`` that refers to
``app/`` (tests/test_layout.py allows it and nothing else).
"""

from __future__ import annotations

import importlib
import warnings

_CORE = {"RunSpec", "run_one", "scenario_key", "RunCancelled", "RunFailed", "warm_kernels", "CORE_HASH",
         "json_plain"}
_STATS = {"t_interval", "t_quantile", "summarize_points", "paired_differences", "measure_value"}


def __getattr__(name: str):
    if name in _CORE:
        home = "core.run"
    elif name in _STATS:
        home = "core.stats"
    elif not name.startswith("__"):
        home = "app.lab"
    else:
        raise AttributeError(name)
    module = importlib.import_module(home)
    if not hasattr(module, name):
        raise AttributeError(f"module 'core.experiments' has no attribute {name!r}")
    warnings.warn(f"core.experiments is deprecated: import {name} from {home}", DeprecationWarning, stacklevel=2)
    return getattr(module, name)
