"""``python -m app.lab.paired``: the runs of one reading against the default's, seed by seed.

A reading's sweep (``socsim sweep --param NAME=VALUE …``) changes one controller parameter of
runs a committed store already holds under the default. Every run of the reading's store is
paired with the base store's run of the same scenario but for that parameter at its default
(the same seed: common random numbers), found by its run key (:func:`core.run.scenario_key`,
which leaves out parameters at their neutral value), and each point gets a row: the mean delay
under each over the paired seeds, the paired difference with its 95 % Student-t interval, and
how many of the paired runs locked the grid under each.

``python -m app.lab.paired --base docs/results/turns-paper-runs.jsonl --alt
docs/results/turns-pocket-queues-coupled-runs.jsonl --param pocket_queues --out
docs/results/turns-pocket-queues.md``
"""

from __future__ import annotations

import argparse
import json
from pathlib import Path
from typing import Mapping, Sequence

from core.config import KEY_NEUTRAL_PARAMS, ConfigError
from core.run import scenario_key
from core.stats import t_interval


def _rows(path: Path) -> list[dict]:
    return [row for row in map(json.loads, path.read_text().splitlines()) if "_header" not in row]


def pair_rows(base: Sequence[Mapping], alt: Sequence[Mapping], param: str) -> list[tuple[Mapping, Mapping]]:
    """(base row, alternative row) for every alternative run whose default twin ``base`` holds:
    the same scenario with ``param`` at its neutral value (:data:`core.config.KEY_NEUTRAL_PARAMS`)."""
    if param not in KEY_NEUTRAL_PARAMS:
        raise ConfigError("param", f"must be one of {sorted(KEY_NEUTRAL_PARAMS)} (got {param!r})")
    by_key = {}
    for row in base:
        by_key.setdefault(row["key"], row)
    pairs = []
    for row in alt:
        scenario = dict(row["scenario"])
        scenario["controller_params"] = {**scenario["controller_params"], param: KEY_NEUTRAL_PARAMS[param]}
        twin = by_key.get(scenario_key(scenario, row["version"]))
        if twin is not None:
            pairs.append((twin, row))
    return pairs


def paired_points(pairs: Sequence[tuple[Mapping, Mapping]], measure: str = "avg_delay_s") -> list[dict]:
    """One entry per point of the alternative store (its varied ``values``), in its order."""
    points: dict[str, dict] = {}
    for base, alt in pairs:
        label = json.dumps(alt["values"], sort_keys=True)
        p = points.setdefault(label, {"values": alt["values"], "first": alt["point"], "base": [], "alt": [],
                                      "locked_base": 0, "locked_alt": 0})
        p["first"] = min(p["first"], alt["point"])
        p["base"].append(float(base["measures"][measure]))
        p["alt"].append(float(alt["measures"][measure]))
        p["locked_base"] += base["measures"]["gridlock_s"] is not None
        p["locked_alt"] += alt["measures"]["gridlock_s"] is not None
    out = []
    for p in sorted(points.values(), key=lambda p: p["first"]):
        diff = t_interval([a - b for a, b in zip(p["alt"], p["base"])])
        out.append({"values": p["values"], "n": len(p["base"]), "mean_base": sum(p["base"]) / len(p["base"]),
                    "mean_alt": sum(p["alt"]) / len(p["alt"]), "diff": diff, "locked_base": p["locked_base"],
                    "locked_alt": p["locked_alt"]})
    return out


def paired_markdown(points: Sequence[Mapping], param: str, value: str, base_name: str, alt_name: str) -> str:
    """The table of :func:`paired_points` (delays in s)."""
    default = KEY_NEUTRAL_PARAMS[param]
    fields = [k for k in points[0]["values"]] if points else []
    out = [f"# `{param}` = `{value}` against `{default}`, seed by seed", "",
           f"Each `{value}` run of `{alt_name}` paired with the `{default}` run of the same scenario and seed in "
           f"`{base_name}` (written by `python -m app.lab.paired`). Mean delay over the paired seeds, the "
           f"paired difference `{value}` − `{default}` with its 95 % Student-t interval, and the paired runs that "
           "locked the grid under each.", "",
           "| " + " | ".join(fields) + f" | n | {default} (s) | {value} (s) | difference (s) | 95 % interval | "
           f"locked {default} | locked {value} |",
           "|" + "---|" * (len(fields) + 7)]
    for p in points:
        d = p["diff"]
        ci = f"{d['ci_lo']:+.0f} … {d['ci_hi']:+.0f}" if d["ci_lo"] is not None else "–"
        cells = [str(p["values"][k]) for k in fields]
        out.append("| " + " | ".join(cells) + f" | {p['n']} | {p['mean_base']:.0f} | {p['mean_alt']:.0f} | "
                   f"{d['mean']:+.0f} | {ci} | {p['locked_base']} | {p['locked_alt']} |")
    return "\n".join(out) + "\n"


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.lab.paired", description=__doc__.split("\n\n")[0])
    parser.add_argument("--base", required=True, help="the default's run store (JSONL)")
    parser.add_argument("--alt", required=True, help="the reading's run store (JSONL)")
    parser.add_argument("--param", required=True, help=f"the reading's parameter: one of {sorted(KEY_NEUTRAL_PARAMS)}")
    parser.add_argument("--out", required=True, help="the table, Markdown")
    args = parser.parse_args(argv)
    if args.param not in KEY_NEUTRAL_PARAMS:
        parser.error(f"--param: must be one of {', '.join(sorted(KEY_NEUTRAL_PARAMS))} (got {args.param!r})")
    base, alt = Path(args.base), Path(args.alt)
    for name, path in (("--base", base), ("--alt", alt)):
        if not path.is_file():
            parser.error(f"{name}: no run store at {path}")
    alt_rows = _rows(alt)
    values = {row["scenario"]["controller_params"].get(args.param) for row in alt_rows}
    if len(values) != 1 or None in values:
        parser.error(f"--alt: its runs must all set {args.param} to one value (found {sorted(map(str, values))})")
    pairs = pair_rows(_rows(base), alt_rows, args.param)
    if not pairs:
        parser.error(f"--base: holds no default twin of any run of {alt}")
    text = paired_markdown(paired_points(pairs), args.param, values.pop(), base.name, alt.name)
    Path(args.out).write_text(text)
    print(f"{len(pairs)} of {len(alt_rows)} runs paired -> {args.out}")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
