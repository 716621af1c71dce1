"""``socsim reproduce``: the paper's Figs. 5–8 (SPEC §7) as CSV, PNG and a claims summary
(the claims and their criteria: :mod:`app.lab.claims`).

For each figure requested, its sweep (:data:`app.lab.designs.PAPER_FIGURES`) runs through
:func:`app.lab.sweep.run_sweep` into ``<out>/fig<N>-runs.jsonl`` (one row per run; an
interrupted reproduce resumes), then ``fig<N>.csv`` (one line per point: mean, sd, n, 95 %
Student-t interval, seeds) and ``fig<N>.png`` are written. ``summary.md`` checks the paper's
claims on every figure whose runs are complete in ``<out>`` for the same runs, hours, grid and
seed — so figures reproduced one at a time still add up to one summary.

Every file starts with the exact command, the runs per point and the hours per run.
"""

from __future__ import annotations

import csv
import io
from dataclasses import dataclass, field
from datetime import datetime, timezone
from pathlib import Path
from typing import Callable, Iterable, Mapping, Optional, Sequence

import core
from core.config import ConfigError
from app.lab.claims import CRITERIA, Claim, evaluate_claims
from app.lab.designs import PAPER_FIGURES, FigureDesign
from app.lab.executors import Executor, ProcessExecutor, SerialExecutor
from app.lab.store import JsonlStore
from app.lab.sweep import progress_bar, run_sweep
from core.run import CORE_HASH
from core.stats import summarize_points

CSV_COLUMNS = ["figure", "detection", "controller", "q_veh_h", "slow_fraction", "n", "mean_delay_s",
               "sd_delay_s", "ci95_lo_s", "ci95_hi_s", "ci95_half_width_s", "seeds"]


@dataclass
class Provenance:
    """What every results file states at its top."""

    command: str
    runs: int
    hours: float
    grid: tuple
    seed: int
    when: str = field(default_factory=lambda: datetime.now(timezone.utc).isoformat(timespec="seconds"))

    @property
    def seeds(self) -> str:
        return seed_text(range(self.seed, self.seed + self.runs))

    def lines(self) -> list[str]:
        return [f"command: {self.command}",
                f"runs per point: {self.runs}; hours per run: {self.hours:g}; grid: {self.grid[0]}x{self.grid[1]}; "
                f"seeds: {self.seeds} (the same for every point)",
                f"socsim {core.__version__} (core sources {CORE_HASH}); written {self.when}"]

    def header(self) -> dict:
        return {"command": self.command, "runs_per_point": self.runs, "hours_per_run": self.hours,
                "grid": list(self.grid), "seed": self.seed, "version": core.__version__, "core_hash": CORE_HASH,
                "when": self.when}


def seed_text(seeds: Iterable[int]) -> str:
    """``1..100`` for a contiguous run of seeds, else the seeds separated by spaces."""
    seeds = sorted(seeds)
    if not seeds:
        return ""
    if len(seeds) > 2 and seeds == list(range(seeds[0], seeds[-1] + 1)):
        return f"{seeds[0]}..{seeds[-1]}"
    return " ".join(str(s) for s in seeds)


# --------------------------------------------------------------------------------------
# running


def reproduce(figures: Sequence[int], runs: int, hours: float, out: str | Path, *, grid=(4, 4), seed: int = 1,
              workers: Optional[int] = None, progress: bool = True, command: str = "",
              executor: Optional[Executor] = None, log: Callable[[str], None] = lambda text: None) -> dict:
    """Run the requested figures, write their CSV and PNG and ``summary.md``; return the paths
    and the claim verdicts. ``workers`` = 1 runs in this process."""
    if not (isinstance(hours, (int, float)) and hours > 0):
        raise ConfigError("hours", f"must be > 0 (got {hours!r})")
    for number in figures:
        if number not in PAPER_FIGURES:
            raise ConfigError("figure", f"must be one of 5, 6, 7, 8 or all (got {number!r})")
    duration_s = max(1, round(hours * 3600))
    prov = Provenance(command=command, runs=runs, hours=hours, grid=tuple(grid), seed=seed)
    plans = {n: fig.plan(runs, grid=grid, duration_s=duration_s, seed=seed) for n, fig in PAPER_FIGURES.items()}
    out = Path(out)  # created only once every argument has been validated (plan refuses bad runs, grid, seed)
    out.mkdir(parents=True, exist_ok=True)

    own = executor is None
    if own:
        pending = sum(len(plans[n]) for n in figures)
        executor = SerialExecutor() if workers == 1 or pending <= 1 else ProcessExecutor(workers)
    rows_by_fig: dict[int, list[dict]] = {}
    commands: dict[int, list[str]] = {}
    try:
        for number in sorted(set(figures)):
            specs = plans[number]
            store = JsonlStore(out / f"fig{number}-runs.jsonl", header=prov.header())
            left = len(specs) - len(store.done_keys() & {s.key for s in specs})
            log(f"Fig. {number}: {PAPER_FIGURES[number].n_points} points × {runs} runs = {len(specs)} runs, "
                f"{left} to go")
            rows_by_fig[number] = run_sweep(specs, store, executor, progress=progress_bar(f"Fig. {number}") if progress
                                            else False)
            commands[number] = _commands(store)
    finally:
        if own:
            executor.close()

    written = {}
    for number in sorted(rows_by_fig):
        design = PAPER_FIGURES[number]
        points = summarize_points(rows_by_fig[number])
        csv_path = out / f"fig{number}.csv"
        csv_path.write_text(points_csv(design, points, prov))
        png_path = out / f"fig{number}.png"
        from app.lab.figures import plot_figure

        plot_figure(design, points, png_path, caption="  ·  ".join(prov.lines()))
        written[number] = {"csv": str(csv_path), "png": str(png_path), "runs": str(out / f"fig{number}-runs.jsonl")}

    # Figures reproduced earlier into the same folder with the same design count too.
    for number, specs in plans.items():
        path = out / f"fig{number}-runs.jsonl"
        if number in rows_by_fig or not path.exists():
            continue
        store = JsonlStore(path)
        if {s.key for s in specs} <= store.done_keys():
            rows_by_fig[number] = run_sweep(specs, store, SerialExecutor(), progress=False)
            commands[number] = _commands(store)
    claims = evaluate_claims(rows_by_fig)
    summary_path = out / "summary.md"
    summary_path.write_text(summary_markdown(claims, prov, commands, rows_by_fig))
    return {"figures": written, "summary": str(summary_path), "claims": claims}


def _commands(store: JsonlStore) -> list[str]:
    """The distinct commands that wrote to a store, oldest first."""
    seen: list[str] = []
    for header in store.headers():
        command = header.get("command", "")
        if command and command not in seen:
            seen.append(command)
    return seen


def csv_start(title: str, prov: Provenance, columns: Sequence[str]) -> tuple:
    """A results CSV's buffer and writer: ``#`` lines with ``title`` and the provenance, then the
    column row."""
    buf = io.StringIO()
    buf.write(f"# socsim reproduce: {title}\n")
    for line in prov.lines():
        buf.write(f"# {line}\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(columns)
    return buf, writer


def points_csv(design: FigureDesign, points: Sequence[Mapping], prov: Provenance) -> str:
    """The CSV of one figure: ``#`` provenance lines, then one row per point."""
    buf, writer = csv_start(f"Fig. {design.number}. {design.title}", prov, CSV_COLUMNS)
    fixed = design.fixed
    for p in points:
        v = p["values"]
        q = v.get("q", fixed.get("q"))
        f = v.get("slow_fraction", fixed.get("slow_fraction"))
        writer.writerow([design.number, design.detection, v["controller"], f"{q:g}", f"{f:g}", p["n"],
                         *("" if p[k] is None else f"{p[k]:.6g}" for k in ("mean", "sd", "ci_lo", "ci_hi",
                                                                            "half_width")),
                         seed_text(p["seeds"])])
    return buf.getvalue()


def summary_markdown(claims: Sequence[Claim], prov: Provenance, commands: Mapping[int, Sequence[str]],
                     rows_by_fig: Optional[Mapping[int, Sequence[Mapping]]] = None) -> str:
    """``summary.md``: provenance, one table row per claim, the criteria, the controllers'
    switching behaviour (with ``rows_by_fig``), per-point details. ``commands``: figure → the
    commands that wrote its runs (the figures evaluated)."""
    out = ["# Reproduction of Płaczek's Figs. 5–8: the paper's claims", ""]
    out += [f"- {line}" for line in prov.lines()]
    out.append(f"- figures evaluated: {', '.join(f'Fig. {n}' for n in sorted(commands)) or 'none'} "
               f"(runs in `fig<N>-runs.jsonl`, points in `fig<N>.csv`)")
    for number, cmds in sorted(commands.items()):
        out.append(f"- Fig. {number} runs written by: " + "; ".join(f"`{c}`" for c in cmds))
    out += ["", "| # | claim (paper §5.3, SPEC §7) | data | verdict | numbers |", "|---|---|---|---|---|"]
    for c in claims:
        out.append(f"| {c.number} | {c.text} | {c.data} | **{c.verdict}** | {c.numbers.replace('|', '/')} |")
    out += ["", "## Criteria", "", CRITERIA]
    if rows_by_fig:
        from app.lab.behaviour import behaviour_markdown

        out += behaviour_markdown(rows_by_fig)
    out += ["## Details", ""]
    for c in claims:
        out.append(f"### Claim {c.number}: {c.text}")
        out.append("")
        out += [f"- {line}" for line in c.details] or ["- not evaluated"]
        out.append("")
    return "\n".join(out)


__all__ = ["reproduce", "evaluate_claims", "summary_markdown", "points_csv", "Provenance", "CRITERIA", "seed_text"]
