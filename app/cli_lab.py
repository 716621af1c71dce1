"""``socsim reproduce``: the paper's Figs. 5–8, the ablation of the open readings and the turns
experiment from the command line (app/lab does the work), and the executor every lab command
runs on (``--workers``)."""

from __future__ import annotations

import argparse
import sys
from contextlib import contextmanager
from typing import Iterator, Optional

from app.cli_warm import ensure_warm
from core.config import ConfigError, Scenario


@contextmanager
def executor_for(workers: Optional[int]) -> Iterator:
    """The executor of ``--workers`` (None: run_sweep's default, every core when more than one
    run is pending; 1: this process), closed when the block ends."""
    from app.lab.executors import ProcessExecutor, SerialExecutor

    if workers is not None and workers < 1:
        raise ConfigError("workers", f"must be >= 1 (got {workers})")
    executor = None if workers is None else SerialExecutor() if workers == 1 else ProcessExecutor(workers)
    try:
        yield executor
    finally:
        if executor is not None:
            executor.close()


def _log(text: str) -> None:
    print(text, file=sys.stderr)


def cmd_reproduce(args: argparse.Namespace) -> int:
    from app.lab.reproduce import reproduce

    try:
        import matplotlib  # noqa: F401  (checked before hours of runs, not after)
    except ImportError:
        print("socsim: error: reproduce draws its figures with matplotlib; install the plots extra: "
              "pip install -e '.[plots]'", file=sys.stderr)
        return 2
    if not (args.hours > 0):
        raise ConfigError("hours", f"must be > 0 (got {args.hours!r})")
    if args.ablation == (args.figure is not None):
        raise ConfigError("figure", "give either --figure 5|6|7|8|all|turns or --ablation")
    grid = Scenario(grid=args.grid).grid  # validated by Scenario's own rule
    if args.reading and not args.ablation:
        raise ConfigError("reading", "only with --ablation")
    if getattr(args, "readings", None) is not None and args.figure != "turns":
        raise ConfigError("readings", "only with --figure turns")
    # every controller the design runs compiled here, once, before any worker process starts
    ensure_warm(design_pairs(args, grid), progress=not args.no_progress)
    if args.ablation:
        return _ablation(args, grid)
    if args.figure == "turns":
        return _turns(args, grid)
    figures = [5, 6, 7, 8] if args.figure == "all" else [int(args.figure)]
    runs = 100 if args.runs is None else args.runs
    with executor_for(args.workers) as executor:
        result = reproduce(figures, runs, args.hours, args.out, grid=grid, seed=args.seed,
                           progress=not args.no_progress, command=args.command_line, executor=executor,
                           workers=args.workers, log=_log)
    for number, paths in result["figures"].items():
        print(f"Fig. {number}: {paths['csv']}, {paths['png']}")
    print(f"summary: {result['summary']}")
    for claim in result["claims"]:
        print(f"  claim {claim.number}: {claim.verdict} — {claim.text}")
    return 0


def design_pairs(args: argparse.Namespace, grid) -> set:
    """The (controller, detection) pairs of the design ``args`` name (one replication planned)."""
    if args.ablation:
        from app.lab.ablation import READING_NAMES, plan_ablation

        plans = plan_ablation(1, grid=grid, readings=args.reading or list(READING_NAMES))
        specs = [s for figures in plans.values() for runs in figures.values() for s in runs]
    elif args.figure == "turns":
        from app.lab.turns import plan_turns

        specs = plan_turns(1, grid=grid, readings=args.readings or "physical")
    else:
        from app.lab.designs import PAPER_FIGURES

        numbers = [5, 6, 7, 8] if args.figure == "all" else [int(args.figure)]
        specs = [s for n in numbers for s in PAPER_FIGURES[n].plan(1, grid=grid)]
    return {(s.scenario["controller"], s.scenario["detection"]) for s in specs}


def _turns(args: argparse.Namespace, grid) -> int:
    from app.lab.turns import TURNS_RUNS, reproduce_turns

    with executor_for(args.workers) as executor:
        paths = reproduce_turns(TURNS_RUNS if args.runs is None else args.runs, args.hours, args.out, grid=grid,
                                seed=args.seed, progress=not args.no_progress, command=args.command_line,
                                executor=executor, workers=args.workers, log=_log,
                                readings=args.readings or "physical")
    print(f"turns: {paths['csv']}, {paths['png']}, {paths['summary']}")
    return 0


def _ablation(args: argparse.Namespace, grid) -> int:
    from app.lab.ablation import READING_NAMES, run_ablation

    readings = args.reading or list(READING_NAMES)
    runs = 20 if args.runs is None else args.runs
    with executor_for(args.workers) as executor:
        result = run_ablation(runs, args.hours, args.out, grid=grid, seed=args.seed, readings=readings,
                              workers=args.workers, progress=not args.no_progress, command=args.command_line,
                              executor=executor, log=_log)
    print(f"ablation: {result['paths']['md']}, {result['paths']['csv']}, {result['paths']['png']}")
    print(f"  {result['runs']} runs, {result['compute_s'] / 60:.1f} CPU-minutes "
          f"({result['ran']} run now in {result['wall_s'] / 60:.1f} min)")
    for name, claims in result["claims"].items():
        print(f"  {name:10s} " + ", ".join(f"claim {c.number}: {c.verdict}" for c in claims))
    return 0
