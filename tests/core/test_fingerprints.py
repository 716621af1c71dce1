"""Every controller's results are those of the reference code, bit for bit.

``tests/data/fingerprints.json`` holds, per controller × detection × scenario (a 4 × 4 grid at
q = 540 for 30 min and a saturated 2 × 3 grid at q = 720 for 20 min, seed 3), the measures and
the SHA-256 of the whole decision history (every cost, window, choice and certainty of every
intersection and step). Refactoring and optimisation must leave all of them unchanged; a
change of the model itself rewrites the file on purpose (``python tests/core/test_fingerprints.py
--write``) and says why in its commit.
"""

from __future__ import annotations

import hashlib
import json
import sys
from pathlib import Path

import numpy as np
import pytest

from core.config import Scenario
from core.controllers import registry
from core.simulation import Simulation

REFERENCE = Path(__file__).resolve().parents[1] / "data" / "fingerprints.json"
SCENARIOS = (((4, 4), 540.0, 1800), ((2, 3), 720.0, 1200))
MEASURES = ("avg_delay_s", "vehicles_generated", "vehicles_completed", "switches_per_intersection_h",
            "uncertain_decision_share", "setup_share", "gridlock_s", "vehicles_not_generated")


def cases():
    for name in registry.names():
        for detection in ("rvd", "vsn"):
            for grid, q, duration in SCENARIOS:
                yield f"{name}/{detection}/{grid[0]}x{grid[1]}/q{int(q)}", Scenario(
                    grid=grid, q=q, duration_s=duration, controller=name, detection=detection, seed=3,
                    record_decisions=True)


def fingerprint(scenario: Scenario) -> dict:
    sim = Simulation(scenario)
    result = sim.run().to_dict()
    history = np.ascontiguousarray(sim.world.dec.history[: sim.t])
    return {"measures": {k: result[k] for k in MEASURES},
            "decisions_sha256": hashlib.sha256(history.tobytes()).hexdigest()}


REFERENCE_DATA = json.loads(REFERENCE.read_text()) if REFERENCE.exists() else {}


@pytest.mark.parametrize("key, scenario", list(cases()), ids=[k for k, _ in cases()])
def test_results_are_bit_identical_to_the_reference(key, scenario):
    assert key in REFERENCE_DATA, f"{key} missing from {REFERENCE.name}"
    assert fingerprint(scenario) == REFERENCE_DATA[key]


if __name__ == "__main__":
    if sys.argv[1:] != ["--write"]:
        sys.exit("usage: python tests/core/test_fingerprints.py --write   (after a deliberate model change)")
    REFERENCE.write_text(json.dumps({k: fingerprint(s) for k, s in cases()}, indent=1, sort_keys=True) + "\n")
    print(f"wrote {REFERENCE}")
