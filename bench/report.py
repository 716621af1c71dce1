"""Where every benchmark writes its JSON: ``bench/results/<kind>-<UTC stamp>.json`` and a copy
as ``latest-<kind>.json`` (or another ``latest`` name), so runs are kept and the newest is easy
to find."""

from __future__ import annotations

import json
from datetime import datetime, timezone
from pathlib import Path
from typing import Optional

RESULTS_DIR = Path(__file__).resolve().parent / "results"


def write_report(kind: str, report: dict, out_dir: Optional[Path] = None, latest: Optional[str] = None) -> Path:
    """Write ``report`` as the timestamped file and the ``latest`` copy; return the timestamped path."""
    out_dir = Path(out_dir) if out_dir is not None else RESULTS_DIR
    out_dir.mkdir(parents=True, exist_ok=True)
    stamp = datetime.now(timezone.utc).strftime("%Y%m%dT%H%M%SZ")
    text = json.dumps(report, indent=2) + "\n"
    path = out_dir / f"{kind}-{stamp}.json"
    path.write_text(text)
    (out_dir / (latest or f"latest-{kind}.json")).write_text(text)
    print(f"wrote {path}")
    return path
