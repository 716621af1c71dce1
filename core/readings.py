"""The one defaults rule (SPEC §8; issue 28): which readings a scenario's defaults take.

On the paper's network — two-phase signals, straight routes (``turn_left = turn_right = 0``),
no pockets — every default is the paper's reading, so every result of Figs. 5–8 and the
ablation stays bit-identical. Wherever a scenario leaves it (turn shares > 0, another stage
set, pockets; from the next issues on every imported network) the physical readings are the
defaults:

- ``keep_clear = room`` (don't block the box: room behind it for the movement's vehicles);
- ``pocket_queues = coupled`` (an approach's lane and pocket stepped together);
- ``empty_stage = leave`` (an executed action ends when it is finished);
- max-pressure's ``variant = capacity`` (occupancy over capacity; a stage that can serve
  nobody now is passed over).

:func:`physical_defaults` is the rule, the only place it is decided. A network given to
:class:`core.simulation.Simulation` beside a scenario may leave the paper's network where the
scenario's own fields do not (stages or turns of its own): there the readings the scenario left to
the rule are decided again as the physical ones (:func:`core.simulation.readings_for_network`). A value set explicitly
(a scenario field, a controller parameter) always wins; ``Scenario.to_dict()`` records the
value used, so a stored run names its readings and its key (:func:`core.run.scenario_key`)
never depends on this rule. A reading that the rule decides is a scenario field listed in
:data:`FIELD_DEFAULTS` or a :class:`core.params.Choice` with a ``physical`` value.
"""

from __future__ import annotations

from typing import Any

__all__ = ["PAPER_NETWORK", "FIELD_DEFAULTS", "physical_defaults", "field_default"]

#: The fields whose values make a scenario the paper's network (SPEC §1, §2, §8).
PAPER_NETWORK: dict[str, Any] = {"turn_left": 0.0, "turn_right": 0.0, "stages": "two-phase", "pocket_cells": 0}

#: Scenario fields that are readings: name → (the paper's default, the physical default).
FIELD_DEFAULTS: dict[str, tuple[str, str]] = {"keep_clear": ("cell", "room")}


def physical_defaults(scenario: Any) -> bool:
    """True where ``scenario`` (anything with the :data:`PAPER_NETWORK` attributes) leaves the
    paper's network, so that its readings default to the physical ones; False on the paper's
    network (two-phase, straight routes, no pockets), where they default to the paper's."""
    return any(getattr(scenario, name) != value for name, value in PAPER_NETWORK.items())


def field_default(name: str, scenario: Any) -> str:
    """The default of the scenario field ``name`` (one of :data:`FIELD_DEFAULTS`) for
    ``scenario``, by :func:`physical_defaults`."""
    paper, physical = FIELD_DEFAULTS[name]
    return physical if physical_defaults(scenario) else paper
