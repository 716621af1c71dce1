"""Shared fixtures. Kernels are cached on disk, once per machine (core/kernel_cache.py); warming
them once per session keeps compile time out of the individual tests."""

import os

import pytest
from hypothesis import settings

# Kernels may compile (or load from the cache) inside the first example: no per-example deadline.
settings.register_profile("socsim", deadline=None)
settings.load_profile("socsim")

from core.config import Scenario
from core.controllers import registry
from core.controllers.agent import PredictiveAgent
from core.simulation import Simulation


def warm_order(names, worker: str) -> list:
    """The controllers in the order a test worker warms them: the predictive agents (the longest
    compiles: one step loop per traffic model) first on even workers, last on odd ones. On a cold cache two
    workers then compile different kernels side by side and load the other's from the disk
    cache, instead of both compiling everything."""
    agents = [n for n in names if issubclass(registry.get(n), PredictiveAgent)]
    others = [n for n in names if n not in agents]
    index = int(worker[2:]) if worker.startswith("gw") and worker[2:].isdigit() else 0
    return agents + others if index % 2 == 0 else others + agents


@pytest.fixture(scope="session", autouse=True)
def warm_kernels():
    for name in warm_order(registry.names(), os.environ.get("PYTEST_XDIST_WORKER", "")):
        Simulation(Scenario(grid=(1, 1), duration_s=2, controller=name)).step(2)


def run(**fields):
    """Run a scenario to the end and return its measures."""
    return Simulation(Scenario(**fields)).run().measures
