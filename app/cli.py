"""``socsim`` command line: run one scenario, list the controllers.

    socsim run --controller fixed --q 540 --slow-fraction 0.2 --hours 3 --seed 1 --grid 4x4 [--json]
    socsim controllers
"""

from __future__ import annotations

import argparse
import csv
import json
import sys
import time
from typing import Optional, Sequence

from core.config import DETECTIONS, ConfigError, Scenario
from core.controllers import registry
from core.network import ACTION_NAMES
from core.simulation import Simulation


def _param(text: str) -> tuple[str, float]:
    if "=" not in text:
        raise argparse.ArgumentTypeError(f"expected NAME=VALUE, got {text!r}")
    name, value = text.split("=", 1)
    try:
        number = float(value)
    except ValueError:
        raise argparse.ArgumentTypeError(f"{name}: expected a number, got {value!r}") from None
    return name.strip(), int(number) if number.is_integer() else number


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(prog="socsim", description="Self-organizing traffic signal control simulator")
    sub = parser.add_subparsers(dest="command", required=True)

    run = sub.add_parser("run", help="run one scenario and print its measures")
    run.add_argument("--controller", default="fixed", help=f"one of: {', '.join(registry.names())}")
    run.add_argument("--q", type=float, default=540.0, help="demand at every entry, veh/h (default 540)")
    run.add_argument("--slow-fraction", type=float, default=0.2, help="share of slow vehicles f (default 0.2)")
    run.add_argument("--hours", type=float, default=3.0, help="simulated duration in hours (default 3)")
    run.add_argument("--seed", type=int, default=1)
    run.add_argument("--grid", default="4x4", help="ROWSxCOLS intersections (default 4x4)")
    run.add_argument("--link-cells", type=int, default=40, help="cells per link (default 40 = 300 m)")
    run.add_argument("--detection", default="rvd", choices=DETECTIONS, help="detection system (default rvd)")
    run.add_argument("--param", type=_param, action="append", default=[], metavar="NAME=VALUE",
                     help="controller parameter, repeatable (see `socsim controllers`)")
    run.add_argument("--json", action="store_true", help="print one JSON object instead of a summary")
    run.add_argument("--timeseries", action="store_true", help="include the per-minute series in --json output")
    run.add_argument("--decisions", metavar="CSV", help="write every decision record to this CSV file")

    sub.add_parser("controllers", help="list controllers and their parameters")
    return parser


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
        record_decisions=bool(args.decisions),
    )


def _progress_bar(total: int):
    """A tqdm bar on stderr that only appears if the run takes more than ~2 s."""
    from tqdm import tqdm

    bar = tqdm(total=total, unit="sim-s", delay=2.0, file=sys.stderr, leave=False, dynamic_ncols=True)

    def update(done: int, _total: int) -> None:
        bar.update(done - bar.n)

    return bar, update


def write_decisions(sim: Simulation, path: str) -> int:
    """Write the decision records of every deciding step; returns the row count."""
    hist = sim.decision_history()
    cols = sim.network.cols
    rows = 0
    with open(path, "w", newline="") as fh:
        out = csv.writer(fh)
        out.writerow(["t_s", "intersection", "row", "col", "current", "chosen", "certain",
                      "cost_lo_NS", "cost_hi_NS", "cost_lo_WE", "cost_hi_WE", "window_NS", "window_WE"])
        steps, n_int = hist["decided"].shape
        for t in range(steps):
            for i in range(n_int):
                if not hist["decided"][t, i]:
                    continue
                r, c = divmod(i, cols)
                values = [hist[k][t, i] for k in ("cost_lo_NS", "cost_hi_NS", "cost_lo_WE", "cost_hi_WE",
                                                  "window_NS", "window_WE")]
                out.writerow([t, i, r, c, ACTION_NAMES[int(hist["current"][t, i])],
                              ACTION_NAMES[int(hist["chosen"][t, i])], int(hist["certain"][t, i])]
                             + ["" if v != v else f"{v:g}" for v in values])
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
    ]
    for name, b in result["by_class"].items():
        lines.append(f"  {name:5s} vehicles        delay {fmt(b['avg_delay_s'], ' s')}, "
                     f"{fmt(b['vehicles_generated'])} generated")
    lines.append(f"  wall time            {wall_s:.2f} s")
    return "\n".join(lines)


def cmd_run(args: argparse.Namespace) -> int:
    scenario = _scenario(args)
    sim = Simulation(scenario)
    bar, update = _progress_bar(scenario.duration_s)
    start = time.perf_counter()
    try:
        result = sim.run(progress=update)
    finally:
        bar.close()
    wall = time.perf_counter() - start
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
            unit = f" {p['unit']}" if p["unit"] else ""
            print(f"    {p['name']} = {p['default']:g}{unit}  [{p['minimum']:g} … {p['maximum']:g}]  {p['description']}")
    return 0


def main(argv: Optional[Sequence[str]] = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        return {"run": cmd_run, "controllers": cmd_controllers}[args.command](args)
    except ConfigError as err:
        parser.exit(2, f"socsim: error: {err}\n")


if __name__ == "__main__":
    sys.exit(main())
