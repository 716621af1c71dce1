"""Shared fixtures. Kernels are cached on disk (core/__init__.py); warming them once per
session keeps compile time out of the individual tests."""

import pytest
from hypothesis import settings

# Kernels may compile (or load from the cache) inside the first example: no per-example deadline.
settings.register_profile("socsim", deadline=None)
settings.load_profile("socsim")

from core.config import Scenario
from core.controllers import registry
from core.simulation import Simulation


@pytest.fixture(scope="session", autouse=True)
def warm_kernels():
    for name in registry.names():
        Simulation(Scenario(grid=(1, 1), duration_s=2, controller=name)).step(2)


def run(**fields):
    """Run a scenario to the end and return its measures."""
    return Simulation(Scenario(**fields)).run().measures
