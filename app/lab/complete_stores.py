"""Write into stored rows the readings they ran with (issue 28's defaults rule).

A row stored before a scenario field or a reading parameter existed lacks it; its key
(:func:`core.run.scenario_key`) names the field's key-neutral value, and
:meth:`core.config.Scenario.from_stored` runs it so. A plain ``Scenario.from_dict`` of such a
row, though, now applies the defaults rule (:mod:`core.readings`), which beyond the paper's
network gives the physical readings, not the ones the row ran with. This rewrites every row's
``scenario`` as the complete scenario it ran (``Scenario.from_stored(...).to_dict()``), and
refuses if that changes any row's key::

    python -m app.lab.complete_stores docs/results/turns-paper-runs.jsonl ...

Headers, measures and the order of the lines are kept; a row already complete is left as it is.
"""

from __future__ import annotations

import argparse
import json
import os
from pathlib import Path

from core.config import Scenario
from core.run import scenario_key


def complete_row(row: dict) -> dict:
    """``row`` with its scenario complete; ValueError if the key would change."""
    scenario = Scenario.from_stored(row["scenario"]).to_dict()
    if scenario_key(scenario, row["version"]) != row["key"]:
        raise ValueError(f"row {row['key'][:16]}: the completed scenario has another key")
    return {**row, "scenario": scenario}


def complete_store(path: str | Path) -> int:
    """Rewrite ``path`` (a JSONL run store) with complete scenarios; returns the rows changed."""
    path = Path(path)
    lines, changed = [], 0
    for line in path.read_text().splitlines():
        obj = json.loads(line)
        if "_header" not in obj:
            done = complete_row(obj)
            if done != obj:
                changed += 1
                line = json.dumps(done, separators=(",", ":"), allow_nan=False)
        lines.append(line)
    tmp = path.with_suffix(path.suffix + ".tmp")
    tmp.write_text("\n".join(lines) + "\n")
    os.replace(tmp, path)
    return changed


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python -m app.lab.complete_stores", description=__doc__.split("\n\n")[0])
    parser.add_argument("stores", nargs="+", help="JSONL run stores to complete in place")
    args = parser.parse_args(argv)
    for store in args.stores:
        print(f"{store}: {complete_store(store)} rows completed")
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
