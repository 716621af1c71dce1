"""socsim's application layer, built on the model in ``core/`` (docs/architecture.md).

- :mod:`app.cli` — the ``socsim`` command line;
- :mod:`app.lab` — experiments: sweeps, executors, stores, the paper's designs, ``reproduce``,
  the claims, figures, ablations, the calibration experiment;
- the web service: :mod:`app.main` (wiring), :mod:`app.routes` (one router per resource),
  :mod:`app.services` (what the routes call, one module per resource), :mod:`app.jobs`
  (background jobs: manager, database store, executors, workers), :mod:`app.live` (live
  sessions, their wire format and the viser view), :mod:`app.models`, :mod:`app.db`,
  :mod:`app.settings`, :mod:`app.deps`, :mod:`app.errors`.
"""
