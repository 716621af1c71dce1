"""The paper's experiment design (SPEC §7): Figs. 5–8, 234 points × 100 runs × 3 h."""

from __future__ import annotations

from dataclasses import dataclass

from app.lab.sweep import plan_runs
from core.config import Scenario
from core.run import RunSpec

__all__ = ["FigureDesign", "PAPER_FIGURES", "PAPER_DESIGN_POINTS", "PAPER_RUNS_PER_POINT", "PAPER_Q", "PAPER_F",
           "RVD_CONTROLLERS", "VSN_CONTROLLERS"]


RVD_CONTROLLERS = ("sotl", "soc", "soc2", "socm", "soc2m")
VSN_CONTROLLERS = ("soc", "soc2", "socm", "soc2m")
PAPER_Q = tuple(float(36 * k) for k in range(1, 21))        # 36, 72, …, 720 veh/h: 20 values
PAPER_F = tuple(k / 5 for k in range(6))                     # 0, 0.2, …, 1.0: 6 values


@dataclass(frozen=True)
class FigureDesign:
    """One of the paper's Figs. 5–8: detection, swept field and values, fixed field, controllers."""

    number: int
    detection: str
    axis: str                       # "q" or "slow_fraction"
    axis_values: tuple
    fixed: dict                     # the other of q / slow_fraction, held constant
    controllers: tuple
    title: str

    @property
    def n_points(self) -> int:
        return len(self.axis_values) * len(self.controllers)

    def base(self, grid=(4, 4), duration_s: int = 10800, seed: int = 1) -> Scenario:
        return Scenario(grid=grid, duration_s=duration_s, seed=seed, detection=self.detection, **self.fixed)

    def vary(self) -> dict:
        return {self.axis: list(self.axis_values), "controller": list(self.controllers)}

    def plan(self, runs: int, grid=(4, 4), duration_s: int = 10800, seed: int = 1) -> list[RunSpec]:
        return plan_runs(self.base(grid, duration_s, seed), self.vary(), runs)


PAPER_FIGURES: dict[int, FigureDesign] = {
    5: FigureDesign(5, "rvd", "q", PAPER_Q, {"slow_fraction": 0.2}, RVD_CONTROLLERS,
                    "Average delay vs. traffic flow volume (RVD scenario, f = 20 %)"),
    6: FigureDesign(6, "rvd", "slow_fraction", PAPER_F, {"q": 540.0}, RVD_CONTROLLERS,
                    "Average delay vs. percentage of slow vehicles (RVD scenario, q = 540 veh/h)"),
    7: FigureDesign(7, "vsn", "q", PAPER_Q, {"slow_fraction": 0.2}, VSN_CONTROLLERS,
                    "Average delay vs. flow volume (VSN scenario, f = 20 %)"),
    8: FigureDesign(8, "vsn", "slow_fraction", PAPER_F, {"q": 540.0}, VSN_CONTROLLERS,
                    "Average delay vs. percentage of slow vehicles (VSN scenario, q = 540 veh/h)"),
}

#: 20 × 5 + 6 × 5 + 20 × 4 + 6 × 4 = 100 + 30 + 80 + 24 = 234, the paper's count. Nine of them
#: are the same scenario twice (Fig. 5 at q = 540 is Fig. 6 at f = 20 %, five controllers; Figs.
#: 7/8 likewise, four): 225 distinct scenarios. Each figure keeps its own store, so a figure's
#: files stand alone; the shared points are run once per figure, as in the paper's count.
PAPER_DESIGN_POINTS = sum(fig.n_points for fig in PAPER_FIGURES.values())
PAPER_RUNS_PER_POINT = 100
