"""TEMPORARY: ``python -m tests.app.serve_shim app.main:app ...`` = uvicorn with the runner
shim installed as core.experiments (until branch exp is merged). Delete after the merge."""

import sys

if __name__ == "__main__":  # spawned workers import this module again as __mp_main__
    from tests.app import _runner_shim

    sys.modules["core.experiments"] = _runner_shim

    import uvicorn.main

    sys.exit(uvicorn.main.main())
