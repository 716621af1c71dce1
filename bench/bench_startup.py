"""Start-up benchmark: the wall time of ``socsim run`` for a one-second run, against a bare
interpreter start measured in the same invocation.

Each command runs ``--repeats`` times in a fresh process (kernels already in the numba cache,
as after any earlier run); the median is reported, with the ratio to ``python -c pass``. The
imports of the CLI path are listed from ``python -X importtime`` (cumulative, largest first),
so a regression shows where it comes from. Results go to stdout and to
bench/results/startup-<timestamp>.json (and latest-startup.json).

The first run after an install or an edit of ``core/`` compiles the kernels instead (a cold
cache): each controller's first ``socsim run --hours 0.01`` into an empty cache folder
(``SOCSIM_KERNEL_CACHE`` at a scratch folder) is timed once, with its ratio to the warm start
and to R, the wall of SUMO's 3 h run of the 4 x 4 bench grid measured in the same invocation
(``bench/sumo_grid.py``, actuated, q = 540; skipped without the ``bench`` extra). A second clone
of the checkout (a copy of its tracked files in a scratch folder) then runs its first ``socsim
run`` on the machine's cache: it must load, not compile (target <= 0.2 R). ``--no-cold`` skips
both (they take minutes).

    python bench/bench_startup.py [--repeats 7] [--controllers fixed,soc2m,socm] [--no-cold] [--no-sumo]
"""

from __future__ import annotations

import argparse
import os
import statistics
import subprocess
import sys
import tempfile
import time
from pathlib import Path

sys.path.insert(0, str(Path(__file__).resolve().parent))  # bench/report.py
from report import write_report  # noqa: E402
from sumo_grid import reference_wall_s  # noqa: E402

ROOT = Path(__file__).resolve().parents[1]
SOCSIM = [sys.executable, "-m", "app"]


def wall(cmd: list[str], repeats: int, env=None) -> dict:
    times = []
    for _ in range(repeats):
        start = time.perf_counter()
        subprocess.run(cmd, cwd=ROOT, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL, env=env)
        times.append(time.perf_counter() - start)
    return {"median_s": statistics.median(times), "walls_s": times}


def cold_start(name: str) -> dict:
    """``socsim run --hours 0.01`` with an empty kernel cache: the first run after an install."""
    with tempfile.TemporaryDirectory(prefix="socsim-cold-") as cache:
        env = {k: v for k, v in os.environ.items() if k != "NUMBA_CACHE_DIR"}
        env["SOCSIM_KERNEL_CACHE"] = cache
        return wall(SOCSIM + ["run", "--controller", name, "--hours", "0.01", "--json"], 1, env)


def second_clone(name: str) -> dict:
    """The first ``socsim run`` of a second clone of this checkout (its tracked files copied to a
    scratch folder), on this machine's kernel cache: loaded, not compiled."""
    with tempfile.TemporaryDirectory(prefix="socsim-clone-") as tmp:
        files = subprocess.run(["git", "ls-files", "-z"], cwd=ROOT, capture_output=True, check=True).stdout
        for rel in filter(None, files.decode().split("\0")):
            dest = Path(tmp) / rel
            dest.parent.mkdir(parents=True, exist_ok=True)
            if (ROOT / rel).is_file():
                dest.write_bytes((ROOT / rel).read_bytes())
        start = time.perf_counter()
        subprocess.run([sys.executable, "-m", "app", "run", "--controller", name, "--hours", "0.01", "--json"],
                       cwd=tmp, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        return {"median_s": time.perf_counter() - start, "clone": "tracked files copied"}


def import_times(top: int = 12) -> list[dict]:
    """The heaviest imports of ``import app.cli`` (cumulative µs), from ``python -X importtime``."""
    out = subprocess.run([sys.executable, "-X", "importtime", "-c", "import app.cli"], cwd=ROOT,
                         capture_output=True, text=True, check=True).stderr
    rows = []
    for line in out.splitlines():
        parts = [p.strip() for p in line.removeprefix("import time:").split("|")]
        if len(parts) == 3 and parts[1].isdigit():
            rows.append({"module": parts[2], "cumulative_ms": int(parts[1]) / 1000})
    return sorted(rows, key=lambda r: -r["cumulative_ms"])[:top]


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--repeats", type=int, default=7)
    parser.add_argument("--controllers", default="fixed,soc2m,socm")
    parser.add_argument("--no-cold", action="store_true", help="skip the cold-cache first runs")
    parser.add_argument("--no-sumo", action="store_true", help="skip R, SUMO's 3 h run (the cold runs' reference)")
    args = parser.parse_args(argv)
    from core import kernel_cache

    env_note = {"kernel_cache": str(kernel_cache.CACHE_DIR)}
    for name in args.controllers.split(","):  # fill the kernel cache first
        subprocess.run(SOCSIM + ["run", "--controller", name, "--hours", str(1 / 3600)], cwd=ROOT, check=True,
                       stdout=subprocess.DEVNULL)
    bare = wall([sys.executable, "-c", "pass"], args.repeats)
    report = {"bare_python": bare, "socsim_run_1s": {}, "env": env_note}
    print(f"python -c pass           {bare['median_s']:.3f} s")
    for name in args.controllers.split(","):
        r = wall(SOCSIM + ["run", "--controller", name, "--hours", str(1 / 3600), "--json"], args.repeats)
        r["ratio_to_bare_python"] = r["median_s"] / bare["median_s"]
        report["socsim_run_1s"][name] = r
        print(f"socsim run 1 s {name:9s} {r['median_s']:.3f} s  ({r['ratio_to_bare_python']:.1f}x a bare interpreter; "
              f"target <= 0.8 s)")
    if not args.no_cold:
        r_ref = None if args.no_sumo else reference_wall_s()
        report["sumo_R_s"] = r_ref
        if r_ref:
            print(f"R = SUMO's 3 h 4 x 4 run, wall: {r_ref:.1f} s")
        report["cold_first_run_36s"] = {}
        for name in args.controllers.split(","):
            r = cold_start(name)
            r["ratio_to_warm_start"] = r["median_s"] / report["socsim_run_1s"][name]["median_s"]
            r["ratio_to_R"] = r["median_s"] / r_ref if r_ref else None
            report["cold_first_run_36s"][name] = r
            print(f"first run, cold cache {name:9s} {r['median_s']:.1f} s  ({r['ratio_to_warm_start']:.0f}x the warm "
                  f"start: compiling its kernels" + (f"; {r['ratio_to_R']:.2f} R, target soc2m <= 4 R)" if r_ref else ")"))
        name = args.controllers.split(",")[-1]
        r = second_clone(name)
        r["ratio_to_R"] = r["median_s"] / r_ref if r_ref else None
        report["second_clone_first_run"] = {name: r}
        print(f"a second clone's first run {name:9s} {r['median_s']:.1f} s"
              + (f" ({r['ratio_to_R']:.3f} R, target <= 0.2 R)" if r_ref else ""))
    report["imports"] = import_times()
    web = [r["module"] for r in import_times(400) if r["module"].split(".")[0] in
           ("fastapi", "starlette", "sqlmodel", "sqlalchemy", "uvicorn", "viser", "matplotlib", "tqdm")]
    report["web_or_plot_modules_on_the_cli_path"] = web
    print("heaviest imports of app.cli: " + ", ".join(f"{r['module']} {r['cumulative_ms']:.0f} ms"
                                                     for r in report["imports"][:6]))
    print(f"web / plot modules imported by the CLI path: {web or 'none'}")
    write_report("startup", report)
    return 0


if __name__ == "__main__":
    sys.exit(main())
