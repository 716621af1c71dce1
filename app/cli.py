"""``socsim`` command line: run one scenario, sweep many, reproduce the paper, list the controllers.

    socsim run --controller fixed --q 540 --slow-fraction 0.2 --hours 3 --seed 1 --grid 4x4 [--json]
    socsim sweep --vary q=36,72 --vary controller=soc,soc2 --runs 10 --out results.jsonl
    socsim reproduce --figure 5|6|7|8|all|turns [--runs N] [--hours H] [--out DIR]
    socsim controllers
    socsim warm [--controller C ...] [--all] [--threads] [--force] [--json]   # compile ahead (cli_warm.py)
    socsim serve [--host H] [--port P] [--workers N]   # the web service (app/main.py; cli_serve.py)
    socsim network grid|example NAME|check FILE|schema   # network descriptions (cli_network.py)
"""

from __future__ import annotations

import argparse
import csv
import json
import shlex
import sys
import time
from typing import Optional, Sequence

import numpy as np

from app.cli_lab import cmd_reproduce, executor_for
from app.cli_serve import add_serve_parser, cmd_serve
from app.cli_network import add_network_parser, cmd_network
from app.cli_warm import add_warm_parser, cmd_warm, ensure_warm, mark_ran
from core.config import DEMANDS, DETECTIONS, ENTRIES, STAGES, ConfigError, Scenario
from core.controllers import registry
from core.decisions import decision_columns, held_starts
from core.simulation import Simulation


def _param(text: str) -> tuple[str, float | str]:
    """``NAME=VALUE``: a number where VALUE reads as one, else the text (a named option such as
    ``window=queue``); the controller validates either."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    name, value = text.split("=", 1)
    try:
        number = float(value)
    except ValueError:
        return name.strip(), value.strip()
    return name.strip(), int(number) if number.is_integer() else number


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="socsim", description="Self-organizing traffic signal control simulator")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one scenario and print its measures")
    _scenario_arguments(run)
    run.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    run.add_argument("--timeseries", action="store_true", help="include the per-minute series in --json output")
    run.add_argument("--decisions", metavar="CSV", help="write every decision record to this CSV file")
    run.add_argument("--threads", type=int, default=1,
                     help="threads one run may use within a step (default 1; pays on big grids; the same "
                          "results with any number)")

    sweep = sub.add_parser("sweep", help="run a cartesian product of scenarios with replications (resumable)",
                           description="The options of `socsim run` set the base scenario; each --vary "
                                       "replaces one field by a list of values. Replication r of every point "
                                       "runs seed SEED + r. Rows are appended to --out as they finish; running "
                                       "the same command again resumes and never redoes a finished run.")
    _scenario_arguments(sweep, seed_help="seed of the first replication (default 1)")
    sweep.add_argument("--vary", type=_vary, action="append", default=[], metavar="FIELD=V1,V2,…",
                       help="a scenario field and its values, repeatable (e.g. q=36,72 controller=soc,soc2 "
                            "grid=2x2,4x4; a JSON list for objects); the last --vary varies fastest")
    sweep.add_argument("--runs", type=int, default=10, help="replications per point (default 10)")
    sweep.add_argument("--out", required=True, metavar="JSONL", help="results store, one JSON line per run")
    sweep.add_argument("--measure", default="avg_delay_s",
                       help="measure to summarize (dotted for per class, e.g. by_class.slow.avg_delay_s)")
    _runner_arguments(sweep)
    sweep.add_argument("--json", action="store_true",
                       help="print the point summaries and paired differences as one JSON object")

    rep = sub.add_parser("reproduce", help="the paper's Figs. 5-8: CSV, PNG and summary.md of its claims",
                         description="Runs the experiments of SPEC §7 (resumable: runs are stored in "
                                     "DIR/fig<N>-runs.jsonl) and writes DIR/fig<N>.csv, DIR/fig<N>.png and "
                                     "DIR/summary.md. The paper's design: 234 points × 100 runs × 3 h.")
    rep.add_argument("--figure", choices=["5", "6", "7", "8", "all", "turns"],
                     help="figure(s) to reproduce; turns: beyond the paper, delay vs q with 20 %% left / 10 %% "
                          "right turns under protected-lefts and lead-lefts, every controller, RVD and VSN "
                          "(DIR/turns.csv, turns.png, turns-summary.md; 30 runs per point by default)")
    rep.add_argument("--ablation", action="store_true",
                     help="instead: Figs. 5 and 6 under each open reading, one at a time (DIR/ablations.md, "
                          "ablation.csv, ablation.png; runs in DIR/ablation-runs.jsonl)")
    rep.add_argument("--reading", action="append", default=None, metavar="NAME",
                     help="with --ablation: only this reading (repeatable; default every one: window, entry, "
                          "t_crit, horizon, sotl_count, demand)")
    rep.add_argument("--readings", choices=("paper", "physical"), default=None,
                     help="with --figure turns: the defaults rule's readings beyond the paper's network "
                          "(physical, default: keep_clear = room, empty_stage = leave, pocket_queues = coupled, "
                          "max-pressure variant = capacity; DIR/turns-*) or the paper's readings set (paper: the "
                          "design as committed before issue 28, its ablation; DIR/turns-paper-*)")
    rep.add_argument("--runs", type=int, default=None,
                     help="runs per point (default 100 as in the paper; 20 with --ablation; 30 for turns)")
    rep.add_argument("--hours", type=float, default=3.0, help="simulated hours per run (default 3)")
    rep.add_argument("--out", default="docs/results", metavar="DIR", help="output folder (default docs/results)")
    rep.add_argument("--grid", default="4x4", help="ROWSxCOLS intersections (default 4x4, the paper's)")
    rep.add_argument("--seed", type=int, default=1, help="seed of the first run of every point (default 1)")
    _runner_arguments(rep)

    sub.add_parser("controllers", help="list controllers and their parameters")

    add_warm_parser(sub)
    add_network_parser(sub)
    add_serve_parser(sub)
    return parser


def _scenario_arguments(p: argparse.ArgumentParser, seed_help: str = "random seed (default 1)") -> None:
    p.add_argument("--controller", default="fixed", help=f"one of: {', '.join(registry.names())}")
    p.add_argument("--q", type=float, default=540.0, help="demand at every entry, veh/h (default 540)")
    p.add_argument("--slow-fraction", type=float, default=0.2, help="share of slow vehicles f (default 0.2)")
    p.add_argument("--hours", type=float, default=3.0, help="simulated duration in hours (default 3)")
    p.add_argument("--seed", type=int, default=1, help=seed_help)
    p.add_argument("--grid", default="4x4", help="ROWSxCOLS intersections (default 4x4)")
    p.add_argument("--link-cells", type=int, default=40, help="cells per link (default 40 = 300 m)")
    p.add_argument("--we-links", metavar="CELLS,…", help="uneven blocks: the cells of the cols + 1 links along every "
                                                       "west–east street, west to east (default: link-cells each)")
    p.add_argument("--ns-links", metavar="CELLS,…", help="uneven blocks: the cells of the rows + 1 links along every "
                                                       "north–south street, north to south")
    p.add_argument("--detection", default="rvd", choices=DETECTIONS, help="detection system (default rvd)")
    p.add_argument("--entry", default="queue", choices=ENTRIES,
                   help="a vehicle arriving at a blocked entry waits in the entry queue (default) or is not generated")
    p.add_argument("--demand", default="per_entry", choices=DEMANDS,
                   help="q is the demand of every entry (default) or of the whole network, split over the entries")
    p.add_argument("--turn-left", type=float, default=0.0,
                   help="share of vehicles turning left at each intersection (default 0: straight routes)")
    p.add_argument("--turn-right", type=float, default=0.0, help="share turning right (default 0)")
    p.add_argument("--stages", default="two-phase", choices=STAGES,
                   help="the intersections' stage set (default two-phase, the paper's NS / WE)")
    p.add_argument("--turn-gap-cells", type=int, default=8,
                   help="gap rule: a turn yields to a priority vehicle this close to its stop line (default 8)")
    p.add_argument("--pocket-cells", type=int, default=0,
                   help="a left-turn pocket of this many cells before every stop line (default 0: one shared lane)")
    p.add_argument("--keep-clear", choices=("cell", "room"), default=None,
                   help="don't block the box: a stop line opens if the first cell after the box is free (cell, SPEC) "
                        "or if there is room for the vehicles of its movement already in the box too (room); default: "
                        "cell on the paper's network, room beyond it (turns, stages, pockets: core/readings.py)")
    p.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                   help="controller parameter, repeatable (see `socsim controllers`); in a sweep that varies "
                        "the controller it is set for every controller, each of which must declare it")


def _runner_arguments(p: argparse.ArgumentParser) -> None:
    p.add_argument("--workers", type=int, default=None,
                   help="worker processes (default: every core; 1 runs in this process)")
    p.add_argument("--no-progress", action="store_true", help="no progress bar")


def _vary(text: str) -> tuple[str, list]:
    """``FIELD=V1,V2`` → (field, values); each value is read as JSON where it parses (numbers,
    true/false), else kept as text (controller names, 4x4); ``FIELD=[...]`` is one JSON list."""
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected FIELD=V1,V2,…, got {text!r}")
    name, raw = (part.strip() for part in text.split("=", 1))
    name = name.replace("-", "_")
    if raw.startswith("["):
        try:
            values = json.loads(raw)
        except ValueError as err:
            raise argparse.ArgumentTypeError(f"{name}: not a JSON list ({err})") from None
        return name, values
    values = []
    for item in raw.split(","):
        item = item.strip()
        try:
            values.append(json.loads(item))
        except ValueError:
            values.append(item)
    return name, values


def _scenario(args: argparse.Namespace) -> Scenario:
    hours = args.hours
    if not (hours > 0):
        raise ConfigError("hours", f"must be > 0 (got {hours!r})")
    return Scenario(
        grid=args.grid,
        link_cells=args.link_cells,
        q=args.q,
        slow_fraction=args.slow_fraction,
        duration_s=max(1, round(hours * 3600)),
        seed=args.seed,
        controller=args.controller,
        controller_params=dict(args.param),
        detection=args.detection,
        entry=args.entry,
        demand=args.demand,
        turn_left=args.turn_left,
        turn_right=args.turn_right,
        turn_gap_cells=args.turn_gap_cells,
        stages=args.stages,
        pocket_cells=args.pocket_cells,
        keep_clear=args.keep_clear,
        record_decisions=bool(getattr(args, "decisions", None)),
        network=_blocks(args),
    )


def _links(text: Optional[str], flag: str) -> Optional[list]:
    if text is None:
        return None
    try:
        return [int(v) for v in text.split(",")]
    except ValueError:
        raise ConfigError(flag, f"expected cells per link separated by commas, e.g. 10,25,8,30 (got {text!r})") from None


def _blocks(args: argparse.Namespace) -> Optional[dict]:
    """``--we-links`` / ``--ns-links``: a grid of uneven blocks (Scenario.network)."""
    we, ns = _links(getattr(args, "we_links", None), "we-links"), _links(getattr(args, "ns_links", None), "ns-links")
    if we is None and ns is None:
        return None
    return {"kind": "grid", **({"we_links": we} if we else {}), **({"ns_links": ns} if ns else {})}


def _progress_bar(total: int):
    """A tqdm bar on stderr that only appears if the run takes more than ~2 s."""
    from tqdm import tqdm

    bar = tqdm(total=total, unit="sim-s", delay=2.0, file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    return bar, update


def write_decisions(sim: Simulation, path: str) -> int:
    """Write the decision records of every deciding step, and one row at the first second of each
    minimum green in which the controller decided nothing (core.decisions.held_starts: empty
    chosen and costs, ``held_until`` the second from which the signal executes a switch);
    returns the row count. The columns after the position (t_s, intersection, row, col) are
    core.decisions.decision_columns."""
    records = sim.decisions(0)
    names = sim.network.action_names
    values = list(decision_columns(names)[1:])
    cols = sim.network.cols
    rows = 0
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["t_s", "intersection", "row", "col", "current", *values])
        shown = (records["decided"] > 0) | held_starts(records)
        for k, i in zip(*np.nonzero(shown)):   # by step, then intersection
            r, c = divmod(int(i), cols)
            row = [int(records["t"][k]), int(i), r, c]
            for name in ("current", *values):
                v = records[name][k, i]
                if v != v:
                    row.append("")
                elif name in ("current", "chosen"):
                    row.append(names[int(v)])
                elif name in ("certain", "held_until"):
                    row.append(int(v))
                else:
                    row.append(f"{v:g}")
            out.writerow(row)
            rows += 1
    return rows


def _summary(result: dict, wall_s: float) -> str:
    sc = result["scenario"]

    def fmt(x, unit=""):
        return "n/a" if x is None else (f"{x:,.1f}{unit}" if isinstance(x, float) else f"{x:,}{unit}")

    lines = [
        f"socsim {result['version']} — {sc['controller']} on {sc['grid'][0]}x{sc['grid'][1]}, "
        f"q={sc['q']:g} veh/h, f={sc['slow_fraction']:g}, {sc['duration_s'] / 3600:g} h, seed {sc['seed']}",
        f"  average delay        {fmt(result['avg_delay_s'], ' s')}   (per generated vehicle)",
        f"  average stopped time {fmt(result['avg_stopped_s'], ' s')}",
        f"  average travel time  {fmt(result['avg_travel_time_s'], ' s')}   (completed vehicles)",
        f"  vehicles             {fmt(result['vehicles_generated'])} generated, {fmt(result['vehicles_completed'])} "
        f"completed, {fmt(result['vehicles_in_network'])} in network, "
        f"{fmt(result['vehicles_in_entry_queues'])} in entry queues",
        f"  throughput           {fmt(result['throughput_veh_h'], ' veh/h')}",
        f"  switches             {fmt(result['switches_per_intersection_h'], ' per intersection-hour')}",
        f"  uncertain decisions  {fmt(result['uncertain_decision_share'])}",
        f"  time in setup        {fmt(None if result['setup_share'] is None else 100 * result['setup_share'], ' %')}",
        "  gridlock             " + ("none" if result["gridlock_s"] is None else
                                     f"from t = {result['gridlock_s']:,} s on, no vehicle moved for 300 s"),
    ]
    if result["vehicles_not_generated"]:
        lines.append(f"  not generated        {fmt(result['vehicles_not_generated'])} (arrivals at a blocked entry)")
    for name, b in result["by_class"].items():
        lines.append(f"  {name:5s} vehicles        delay {fmt(b['avg_delay_s'], ' s')}, "
                     f"{fmt(b['vehicles_generated'])} generated")
    lines.append(f"  wall time            {wall_s:.2f} s")
    return "\n".join(lines)


def cmd_run(args: argparse.Namespace) -> int:
    scenario = _scenario(args)
    if args.threads < 1:
        raise ConfigError("threads", f"must be >= 1 (got {args.threads})")
    steps = ensure_warm([(scenario.controller, scenario.detection)], parallel=args.threads > 1)
    sim = Simulation(scenario, threads=args.threads)
    bar, update = _progress_bar(scenario.duration_s)
    start = time.perf_counter()
    try:
        result = sim.run(progress=update)
    finally:
        bar.close()
    wall = time.perf_counter() - start
    mark_ran(steps, wall)
    out = result.to_dict(timeseries=args.timeseries)
    if args.decisions:
        rows = write_decisions(sim, args.decisions)
        print(f"wrote {rows} decision records to {args.decisions}", file=sys.stderr)
    if args.json:
        print(json.dumps(out))
    else:
        print(_summary(out, wall))
    return 0


def cmd_controllers(_args: argparse.Namespace) -> int:
    for spec in registry.describe_all():
        print(f"{spec['name']}: {spec['description']}")
        for p in spec["params"]:
            if "choices" in p:   # a named option (core.params.Choice)
                beyond = f"  (beyond the paper's network: {p['physical']})" if p.get("physical") else ""
                print(f"    {p['name']} = {p['default']}  {{{', '.join(p['choices'])}}}{beyond}  {p['description']}")
                continue
            unit = f" {p['unit']}" if p["unit"] else ""
            print(f"    {p['name']} = {p['default']:g}{unit}  [{p['minimum']:g} … {p['maximum']:g}]  {p['description']}")
    return 0


def _fmt_values(values: dict) -> str:
    return " ".join(f"{k}={'x'.join(map(str, v)) if k == 'grid' else (f'{v:g}' if isinstance(v, float) else v)}"
                    for k, v in values.items()) or "(base scenario)"


def cmd_sweep(args: argparse.Namespace) -> int:
    from app.lab import JsonlStore, paired_differences, plan_runs, run_sweep, summarize_points

    base = _scenario(args)
    vary: dict = {}
    for name, values in args.vary:
        if name in vary:
            raise ConfigError(f"vary.{name}", "is given twice; list all its values in one --vary")
        vary[name] = values
    specs = plan_runs(base, vary, args.runs, controller_params=dict(args.param))  # --param: every controller
    store = JsonlStore(args.out, header={"command": args.command_line, "runs_per_point": args.runs,
                                         "hours_per_run": args.hours, "vary": vary,
                                         "base": base.to_dict()})
    done = store.done_keys()
    done_before = len(done & {s.key for s in specs})
    print(f"{len(specs) // args.runs} points × {args.runs} runs = {len(specs)} runs "
          f"({done_before} already in {args.out})", file=sys.stderr)
    # the pending runs' kernels compiled here, once, before any worker process starts
    steps = ensure_warm({(s.scenario["controller"], s.scenario["detection"]) for s in specs if s.key not in done},
                        progress=not args.no_progress)
    start = time.perf_counter()
    with executor_for(args.workers) as executor:
        rows = run_sweep(specs, store, executor, progress=not args.no_progress)
    mark_ran(steps, time.perf_counter() - start)
    points = summarize_points(rows, measure=args.measure)
    diffs = paired_differences(rows, by="controller", measure=args.measure) if "controller" in vary else []
    if args.json:
        print(json.dumps({"command": args.command_line, "runs_per_point": args.runs, "hours_per_run": args.hours,
                          "store": str(args.out), "points": points, "paired_differences": diffs}))
        return 0
    print(f"# {args.command_line}\n# runs per point: {args.runs}; hours per run: {args.hours:g}; "
          f"measure: {args.measure}; 95 % Student-t intervals")
    for p in points:
        ci = "" if p["ci_lo"] is None else f"  [{p['ci_lo']:.2f}, {p['ci_hi']:.2f}]"
        mean = "n/a" if p["mean"] is None else f"{p['mean']:.2f}"
        print(f"{_fmt_values(p['values']):40s} n={p['n']:<4d} mean {mean}{ci}")
    for d in diffs:
        if d["mean"] is None:
            continue
        ci = "" if d["ci_lo"] is None else f"  [{d['ci_lo']:+.2f}, {d['ci_hi']:+.2f}]"
        print(f"{_fmt_values(d['group']) if d['group'] else '':30s} {d['a']} − {d['b']}: {d['mean']:+.2f}{ci} "
              f"(paired, n={d['n']})")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    from core.run import RunCancelled, RunFailed

    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv)
    args.command_line = shlex.join(["socsim", *argv])
    commands = {"run": cmd_run, "sweep": cmd_sweep, "reproduce": cmd_reproduce, "controllers": cmd_controllers,
                "warm": cmd_warm, "serve": cmd_serve, "network": cmd_network}
    try:
        return commands[args.command](args)
    except ConfigError as err:
        parser.exit(2, f"socsim: error: {err}\n")
    except RunFailed as err:
        print(f"socsim: error: {err}\n{err.traceback_text}", file=sys.stderr)
        print("socsim: finished runs are stored; run the same command again to resume", file=sys.stderr)
        return 1
    except (KeyboardInterrupt, RunCancelled):
        print("socsim: interrupted; finished runs are stored — run the same command again to resume",
              file=sys.stderr)
        return 130


if __name__ == "__main__":
    sys.exit(main())
