"""TEMPORARY: ``python -m tests.app.serve_shim app.main:app ...`` = uvicorn with the runner
shim installed as core.experiments (until branch exp is merged). Delete after the merge."""

import sys

from tests.app import _runner_shim

sys.modules["core.experiments"] = _runner_shim

import uvicorn.main  # noqa: E402

sys.exit(uvicorn.main.main())
