"""Service functions behind the routes, one module per resource; routes only call these.

- :mod:`app.services.catalog` — health, controllers, the scenario schema;
- :mod:`app.services.jobs` — submission (limits, planning), reading, listing, cancel;
- :mod:`app.services.results` — statistics, CSV, the figure;
- :mod:`app.services.events` — the progress stream;
- :mod:`app.services.live` — live-session creation;
- :mod:`app.services.teaching` — the Teaching page's traces.
"""
