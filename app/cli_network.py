"""``socsim network``: network descriptions (docs/network.md) from the command line.

    socsim network grid [--grid 4x4 --link-cells 40 --stages … --pocket-cells … --q … --turn-left …] [--out FILE]
    socsim network example NAME [--out FILE]      (t_junction, five_arm, …: core/network/synthetic.py)
    socsim network check FILE [--json]            (parse and check; errors name the element; says whether it runs)
    socsim network schema                          (the JSON Schema of the description)

A description written here is what the simulator's network is compiled from
(:mod:`core.network.compiler`); ``check`` says whether today's kernels run it, or which element
is beyond them and why.
"""

from __future__ import annotations

import argparse
import json
import sys
from importlib import resources
from typing import Optional

from core.config import STAGES, ConfigError


def add_network_parser(sub) -> argparse.ArgumentParser:
    from core.network.synthetic import FIXTURES

    net = sub.add_parser("network", help="write, check or describe network descriptions (docs/network.md)",
                         description="Network descriptions: the paper's grid or a synthetic network as JSON, a "
                                     "file checked (every refusal names the element), or the JSON Schema.")
    what = net.add_subparsers(dest="network_command", required=True)
    grid = what.add_parser("grid", help="the paper's grid as a description")
    grid.add_argument("--grid", default="4x4", help="ROWSxCOLS intersections (default 4x4)")
    grid.add_argument("--link-cells", type=int, default=40, help="cells per link (default 40 = 300 m)")
    grid.add_argument("--stages", default="two-phase", choices=STAGES, help="stage set (default two-phase)")
    grid.add_argument("--pocket-cells", type=int, default=0, help="left-turn pocket cells (default 0: none)")
    grid.add_argument("--q", type=float, default=540.0, help="demand at every entry, veh/h (default 540)")
    grid.add_argument("--turn-left", type=float, default=0.0, help="share turning left (default 0)")
    grid.add_argument("--turn-right", type=float, default=0.0, help="share turning right (default 0)")
    grid.add_argument("--out", metavar="FILE", help="write here instead of stdout")
    example = what.add_parser("example", help="a synthetic network that is not a grid")
    example.add_argument("name", choices=sorted(FIXTURES), help="which one")
    example.add_argument("--out", metavar="FILE", help="write here instead of stdout")
    check = what.add_parser("check", help="parse and check a description file")
    check.add_argument("file", help="the description (JSON)")
    check.add_argument("--json", action="store_true", help="print the summary as one JSON object")
    what.add_parser("schema", help="print the JSON Schema of the description")
    return net


def _write(description, out: Optional[str]) -> None:
    text = json.dumps(description.to_dict(), indent=1) + "\n"
    if out:
        with open(out, "w") as fh:
            fh.write(text)
        print(f"wrote {out} ({description.name}; content hash {description.content_hash()})", file=sys.stderr)
    else:
        sys.stdout.write(text)


def _grid(args):
    from core.config import Scenario
    from core.network.builders import grid

    try:
        rows, cols = (int(v) for v in args.grid.lower().split("x"))
    except ValueError:
        raise ConfigError("grid", f"expected ROWSxCOLS, e.g. 4x4 (got {args.grid!r})") from None
    sc = Scenario(grid=(rows, cols), link_cells=args.link_cells, stages=args.stages, pocket_cells=args.pocket_cells,
                  q=args.q, turn_left=args.turn_left, turn_right=args.turn_right)   # validates every field
    return grid(*sc.grid, sc.link_cells, sc.stages, sc.pocket_cells, q=sc.q, turn_left=sc.turn_left,
                turn_right=sc.turn_right, setup_time_s=sc.setup_time_s, min_green_s=sc.min_green_s)


def cmd_network(args: argparse.Namespace) -> int:
    from core.network.compiler import runnable
    from core.network.synthetic import FIXTURES
    from core.network.validate import load

    if args.network_command == "grid":
        _write(_grid(args), args.out)
    elif args.network_command == "example":
        _write(FIXTURES[args.name](), args.out)
    elif args.network_command == "schema":
        sys.stdout.write(resources.files("core.network").joinpath("schema.json").read_text())
    else:
        try:
            with open(args.file) as fh:
                data = json.load(fh)
        except OSError as err:
            raise ConfigError("file", f"cannot read {args.file}: {err.strerror}") from None
        except json.JSONDecodeError as err:
            raise ConfigError("file", f"{args.file} is not JSON: {err.msg} at line {err.lineno}, column "
                                      f"{err.colno}") from None
        description = load(data)
        info = {**description.summary(), **runnable(description)}
        if args.json:
            print(json.dumps(info))
        else:
            kinds = ", ".join(f"{n} {k}" for k, n in sorted(info["junctions"].items()))
            print(f"{args.file}: a valid network description, {info['name']!r} (content hash {info['content_hash']})"
                  f"\n  junctions: {kinds}; edges {info['edges']} ({info['lanes']} lanes); connections "
                  f"{info['connections']}; signals {info['signals']}; sources {info['sources']}; sinks "
                  f"{info['sinks']}")
            if info["runs"]:
                folded = f"; nodes folded into their roads: {', '.join(info['folded'])}" if info["folded"] else ""
                print(f"  runs: yes ({info['lanes']} CA lanes, {info['cells']} cells, stages {info['stages']}{folded})")
            else:
                print(f"  runs: not yet: {info['field']}: {info['limit']}")
    return 0
