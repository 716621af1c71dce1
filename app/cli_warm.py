"""``socsim warm`` and the compile notice of ``socsim run`` / ``sweep`` / ``reproduce``.

A controller's first run on a machine compiles its kernels (tens of seconds to minutes; the
kernel cache, :mod:`core.kernel_cache`, keeps them for every later run). ``socsim warm``
compiles them ahead of time with a progress bar; the run commands, when what they need is not
warm yet (:func:`app.warmup.is_warm`), say so in one line on stderr, compile through the same
warm-up with a progress bar, then run. Nothing of this goes to stdout, so ``--json`` output stays
one JSON document.
"""

from __future__ import annotations

import argparse
import json
import sys
import threading
from typing import Iterable, Optional

from app import warmup


def add_warm_parser(sub) -> argparse.ArgumentParser:
    from core.controllers import registry

    warm = sub.add_parser(
        "warm", help="compile the controllers' kernels ahead of their first run on this machine",
        description="Compiles the kernels a controller's runs need into this machine's kernel cache (once per "
                    "machine and version of core/), with a progress bar on stderr, so that the first `socsim "
                    "run` (or the service's first live session) starts at once. Default: the controller of the "
                    "dashboard's default scenario (static/live-defaults.json: soc2m), under every detection it "
                    "reads. Steps already warm are skipped.")
    which = warm.add_mutually_exclusive_group()
    which.add_argument("--controller", action="append", choices=registry.names(), default=None, metavar="NAME",
                       help=f"a controller to compile, repeatable (one of: {', '.join(registry.names())}; default "
                            "the dashboard's, soc2m)")
    which.add_argument("--all", action="store_true", help="every controller")
    warm.add_argument("--threads", action="store_true",
                      help="also the threaded variants (what `socsim run --threads N`, N > 1, needs)")
    warm.add_argument("--force", action="store_true",
                      help="run every warm-up step again, also those this machine has marked warm (a kernel "
                           "missing from the cache is compiled again)")
    warm.add_argument("--json", action="store_true", help="print the final state as one JSON object on stdout")
    warm.add_argument("--no-progress", action="store_true", help="no progress bar")
    return warm


class WarmBar:
    """The ``on_progress`` callback of :func:`app.warmup.warm`: the one-line notice (``notice``,
    formatted with the first state's estimate; None: none) and a tqdm bar on stderr from the
    states' share ``done``, ``controller`` and ``eta_s``."""

    def __init__(self, notice: Optional[str] = None, progress: bool = True):
        self.notice = notice
        self.progress = progress
        self.noticed = False
        self.bar = None
        self.lock = threading.Lock()

    def __call__(self, state: dict) -> None:
        with self.lock:
            if state.get("state") != "compiling":
                self.close_bar()
                return
            if not self.noticed:
                self.noticed = True
                if self.notice is not None:
                    print(self.notice.format(eta=_seconds(state.get("eta_s"))), file=sys.stderr, flush=True)
            if not self.progress:
                return
            what = state.get("controller") or ""
            if state.get("detection"):
                what += f" ({state['detection']})"
            steps = state.get("steps") or 0
            step = f", step {min(state.get('steps_done', 0) + 1, steps)}/{steps}" if steps else ""
            text = f"{what}{step}, about {_seconds(state.get('eta_s'))} s left"
            done = round(100 * float(state.get("done") or 0.0), 1)
            if self.bar is None:
                from tqdm import tqdm

                self.bar = tqdm(total=100, initial=done, desc=text, file=sys.stderr, leave=False, dynamic_ncols=True,
                                bar_format="compiling {percentage:3.0f}%|{bar}| {desc}")
                return
            self.bar.set_description_str(text, refresh=False)
            self.bar.n = done
            self.bar.refresh()

    def close_bar(self) -> None:
        if self.bar is not None:
            self.bar.close()
            self.bar = None

    def close(self) -> None:
        with self.lock:
            self.close_bar()


def _seconds(value) -> int:
    try:
        return max(1, round(float(value)))
    except (TypeError, ValueError):
        return 1


def _names(controllers: list[str]) -> str:
    return controllers[0] if len(controllers) == 1 else ", ".join(controllers[:-1]) + " and " + controllers[-1]


def notice_text(controllers: list[str], parallel: bool) -> str:
    """The one line said before a run compiles (``{eta}``: the warm-up's first estimate, seconds)."""
    from core import kernel_cache

    what = f"{controllers[0]}'s kernels" if len(controllers) == 1 else f"the kernels of {_names(controllers)}"
    if parallel:
        what += " (serial and threaded)"
    if kernel_cache.CACHE_DIR is None:
        return (f"compiling {what} (about {{eta}} s; no writable kernel cache on this machine, so every run "
                "compiles them: set SOCSIM_KERNEL_CACHE to a writable folder)")
    return f"compiling {what} for first use on this machine (about {{eta}} s; once per machine, or run " \
           "'socsim warm' ahead)"


def needed_steps(pairs: Iterable[tuple[str, str]], parallel: bool = False) -> list:
    """The warm-up steps of runs of these (controller, detection) pairs: the step of each pair's
    detection (a controller that reads no detection has only its RVD step), threaded or serial."""
    out = []
    for controller, detection in sorted(set(pairs)):
        steps = [s for s in warmup.steps_for([controller], parallel) if s.parallel == parallel]
        out.extend([s for s in steps if s.detection == detection] or steps[:1])
    return out


def ensure_warm(pairs: Iterable[tuple[str, str]], parallel: bool = False, progress: bool = True) -> list:
    """Before runs of these (controller, detection) pairs: if any of their steps is not warm, one
    notice line and a progress bar on stderr while :func:`app.warmup.warm` compiles the steps
    missing, each run's detection only (in this process, so that worker processes then load them from the cache). Returns
    the runs' steps (for :func:`mark_ran`)."""
    steps = needed_steps(pairs, parallel)
    todo = [s for s in steps if not warmup.is_warm(s)]
    cold = list(dict.fromkeys(s.controller for s in todo))
    if cold:
        bar = WarmBar(notice_text(cold, parallel), progress=progress)
        try:
            warmup.warm(cold, parallel=parallel, on_progress=bar, steps=todo)
        finally:
            bar.close()
    return steps


def mark_ran(steps: Iterable, seconds: float) -> None:
    """After runs finished: their steps' kernels are in the cache (marks the ones not marked yet)."""
    for step in steps:
        if not warmup.is_warm(step):
            warmup.mark_warm(step, seconds)


def cmd_warm(args: argparse.Namespace) -> int:
    from app.resources import default_controller
    from core import kernel_cache

    controllers = warmup.all_controllers() if args.all else list(dict.fromkeys(args.controller or
                                                                               [default_controller()]))
    steps = warmup.steps_for(controllers, args.threads)
    before = [s.tag for s in steps if warmup.is_warm(s)]
    bar = WarmBar(None, progress=not args.no_progress)
    try:
        final = warmup.warm(controllers, parallel=args.threads, on_progress=bar, force=args.force)
    except KeyboardInterrupt:
        bar.close()
        print("socsim: warm-up interrupted; the steps it finished stay warm (run it again for the rest)",
              file=sys.stderr)
        return 130
    finally:
        bar.close()
    cache = None if kernel_cache.CACHE_DIR is None else str(kernel_cache.CACHE_DIR)
    compiled = {c["step"] for c in final.get("compiled", [])}
    skipped = [tag for tag in before if tag not in compiled]
    if args.json:
        print(json.dumps({**final, "controllers": controllers, "threads": bool(args.threads),
                          "steps": [s.tag for s in steps], "already_warm": skipped, "cache_dir": cache}))
        return 0
    print(summary_line(final, controllers, skipped, cache))
    return 0


def summary_line(final: dict, controllers: list[str], skipped: list[str], cache: Optional[str]) -> str:
    compiled = final.get("compiled", [])
    where = f"kernel cache {cache}" if cache else "no writable kernel cache (set SOCSIM_KERNEL_CACHE)"
    if not compiled:
        return (f"warm: {_names(controllers)} already warm on this machine ({_steps(len(skipped))}; --force runs "
                f"them again); {where}")
    done = ", ".join(f"{c['step']} {c['seconds']:.1f} s" for c in compiled)
    rest = f", {len(skipped)} already warm" if skipped else ""
    return f"warm: {_steps(len(compiled))} warmed in {final.get('seconds', 0):.1f} s ({done}){rest}; {where}"


def _steps(n: int) -> str:
    return f"{n} step" if n == 1 else f"{n} steps"
