"""``socsim reproduce``: the paper's Figs. 5–8 (SPEC §7) as CSV, PNG and a claims summary.

For each figure requested, its sweep (:data:`core.experiments.PAPER_FIGURES`) runs through
:func:`core.experiments.run_sweep` into ``<out>/fig<N>-runs.jsonl`` (one row per run; an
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
from core.experiments import (
    CORE_HASH,
    PAPER_FIGURES,
    Executor,
    FigureDesign,
    JsonlStore,
    ProcessExecutor,
    SerialExecutor,
    paired_differences,
    run_sweep,
    summarize_points,
)

INTERVAL_METHODS = ("soc2", "socm", "soc2m")
STATE_OF_THE_ART = ("sotl", "soc")
HIGH_FLOW_Q = 432.0       # claim 2: "q ≥ 432 veh/h"
LOW_FLOW_Q = 400.0        # claim 3: "below about 400 veh/h"
HALVING = 0.5             # claim 2: "more than 50 % below"
FLAT_BAND = 0.20          # claim 4: "nearly flat" = within ±20 % of the delay at f = 0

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
            rows_by_fig[number] = run_sweep(specs, store, executor, progress=_bar(f"Fig. {number}") if progress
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
        from app.figures import plot_figure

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


def _bar(desc: str):
    """A progress callable drawing a tqdm bar (runs done, runs/s, ETA) on stderr."""
    import sys

    from tqdm import tqdm

    state: dict = {}

    def update(done: int, total: int) -> None:
        bar = state.get("bar")
        if bar is None:
            bar = state["bar"] = tqdm(total=total, initial=done, unit="run", desc=desc, file=sys.stderr,
                                      dynamic_ncols=True, smoothing=0.1)
        bar.update(done - bar.n)
        if done >= total:
            bar.close()

    return update


def points_csv(design: FigureDesign, points: Sequence[Mapping], prov: Provenance) -> str:
    """The CSV of one figure: ``#`` provenance lines, then one row per point."""
    buf = io.StringIO()
    buf.write(f"# socsim reproduce: Fig. {design.number}. {design.title}\n")
    for line in prov.lines():
        buf.write(f"# {line}\n")
    writer = csv.writer(buf, lineterminator="\n")
    writer.writerow(CSV_COLUMNS)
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


# --------------------------------------------------------------------------------------
# the claims


def _flip(d: Mapping) -> dict:
    return dict(d, a=d["b"], b=d["a"], mean=-d["mean"] if d["mean"] is not None else None,
                ci_lo=-d["ci_hi"] if d["ci_hi"] is not None else None,
                ci_hi=-d["ci_lo"] if d["ci_lo"] is not None else None, mean_a=d["mean_b"], mean_b=d["mean_a"])


def _lower(d: Mapping) -> bool:
    """a significantly below b."""
    return d["ci_hi"] is not None and d["ci_hi"] < 0


def _higher(d: Mapping) -> bool:
    return d["ci_lo"] is not None and d["ci_lo"] > 0


def _rel(value: Optional[float], reference: Optional[float]) -> Optional[float]:
    if value is None or not reference:
        return None
    return value / reference


def _pct(x: Optional[float], signed: bool = True) -> str:
    if x is None:
        return "n/a"
    return f"{100 * x:+.0f} %" if signed else f"{100 * x:.0f} %"


def _s(x: Optional[float]) -> str:
    return "n/a" if x is None else f"{x:.1f} s"


def _ci(d: Mapping) -> str:
    if d["ci_lo"] is None:
        return "no CI (n = 1)" if d["n"] == 1 else "no CI"
    return f"[{d['ci_lo']:+.1f}, {d['ci_hi']:+.1f}] s"


class FigureData:
    """Means and paired differences of one figure, looked up by (x, controller)."""

    def __init__(self, design: FigureDesign, rows: Sequence[Mapping]):
        self.design = design
        self.xs = list(design.axis_values)
        self.controllers = list(design.controllers)
        self.point = {(p["values"][design.axis], p["values"]["controller"]): p for p in summarize_points(rows)}
        self._diff = {}
        for d in paired_differences(rows, by="controller"):
            x = d["group"][design.axis]
            self._diff[(x, d["a"], d["b"])] = d
            self._diff[(x, d["b"], d["a"])] = _flip(d)
        self._along = {}
        for d in paired_differences(rows, by=design.axis):
            c = d["group"]["controller"]
            self._along[(c, d["a"], d["b"])] = d
            self._along[(c, d["b"], d["a"])] = _flip(d)

    def mean(self, x, controller) -> Optional[float]:
        p = self.point.get((x, controller))
        return None if p is None else p["mean"]

    def diff(self, x, a, b) -> dict:
        """Paired difference a − b at x (on their shared seeds)."""
        return self._diff[(x, a, b)]

    def along(self, controller, x_a, x_b) -> dict:
        """Paired difference of one controller between two axis values (same seeds)."""
        return self._along[(controller, x_a, x_b)]

    def lowest(self, x, among) -> str:
        return min((c for c in among if self.mean(x, c) is not None), key=lambda c: self.mean(x, c))

    def label(self, x) -> str:
        return f"q = {x:g}" if self.design.axis == "q" else f"f = {100 * x:g} %"


def _verdict(n_for: int, n_against: int, n: int) -> str:
    if n == 0:
        return "not evaluated"
    if n_against == 0 and n_for > n / 2:
        return "supported"
    if n_against > n_for:
        return "not supported"
    if n_for == 0 and n_against == 0:
        return "mixed (inconclusive: nothing significant)"
    return "mixed"


@dataclass
class Claim:
    number: int
    text: str
    data: str
    verdict: str = "not evaluated"
    numbers: str = ""
    details: list = field(default_factory=list)


def _lowest_at(fd, x, name, claim, prefix):
    """Whether ``name`` is lowest at ``x`` (:func:`_is_lowest`) and which controller has the
    lowest mean there, with a line of numbers added to the claim's details."""
    outcome = _is_lowest(fd, x, name)
    low = fd.lowest(x, fd.controllers)
    claim.details.append(f"{prefix}{fd.label(x)}: lowest mean {low} {_s(fd.mean(x, low))}, {name} "
                         f"{_s(fd.mean(x, name))} → {outcome}")
    return outcome, low


def _is_lowest(fd: FigureData, x, controller: str) -> str:
    """'for' if ``controller`` is significantly below every other controller at x, 'against'
    if some other is significantly below it, else 'undecided'."""
    others = [c for c in fd.controllers if c != controller]
    diffs = [fd.diff(x, controller, c) for c in others]
    if all(_lower(d) for d in diffs):
        return "for"
    if any(_higher(d) for d in diffs):
        return "against"
    return "undecided"


def _count(outcomes: Sequence[str]) -> tuple[int, int, int]:
    return outcomes.count("for"), outcomes.count("against"), outcomes.count("undecided")


def evaluate_claims(rows_by_fig: Mapping[int, Sequence[Mapping]]) -> list[Claim]:
    """The four claims of SPEC §7 checked on the figures present (criteria: CRITERIA)."""
    figs = {n: FigureData(PAPER_FIGURES[n], rows) for n, rows in rows_by_fig.items()}
    return [_claim_interval_beats_sota(figs), _claim_soc2m_high_flow(figs), _claim_soc2_low_flow(figs),
            _claim_soc2m_flat(figs)]


def _claim_interval_beats_sota(figs: Mapping[int, FigureData]) -> Claim:
    claim = Claim(1, "The interval methods (soc2, socm, soc2m) beat the state of the art (sotl, soc)",
                  "Figs. 5–8, every point")
    outcomes, rels, per_fig, per_method = [], [], [], {m: [] for m in INTERVAL_METHODS}
    for n, fd in sorted(figs.items()):
        fig_out = []
        for x in fd.xs:
            sota = fd.lowest(x, [c for c in STATE_OF_THE_ART if c in fd.controllers])
            best = fd.lowest(x, [c for c in INTERVAL_METHODS if c in fd.controllers])
            d = fd.diff(x, best, sota)
            outcome = "for" if _lower(d) else "against" if _higher(d) else "undecided"
            rel = _rel(d["mean"], d["mean_b"])
            fig_out.append(outcome)
            rels.append(rel)
            for m in INTERVAL_METHODS:
                if m in fd.controllers:
                    dm = fd.diff(x, m, sota)
                    per_method[m].append("for" if _lower(dm) else "against" if _higher(dm) else "undecided")
            claim.details.append(f"Fig. {n}, {fd.label(x)}: best interval method {best} {_s(d['mean_a'])} vs "
                                 f"state of the art {sota} {_s(d['mean_b'])}: difference {d['mean']:+.1f} s "
                                 f"{_ci(d)} ({_pct(rel)}) → {outcome}")
        outcomes += fig_out
        per_fig.append(f"Fig. {n} {'/'.join(map(str, _count(fig_out)))}")
    w, l, u = _count(outcomes)
    claim.verdict = _verdict(w, l, len(outcomes))
    if outcomes:
        finite = sorted(r for r in rels if r is not None)
        med = finite[len(finite) // 2] if finite else None
        claim.numbers = (f"best interval method significantly below the state of the art at {w} of {len(outcomes)} "
                         f"points, significantly above at {l}, undecided at {u} (for/against/undecided: "
                         f"{', '.join(per_fig)}); relative difference median {_pct(med)}, range "
                         f"{_pct(finite[0] if finite else None)} … {_pct(finite[-1] if finite else None)}. "
                         f"Each method vs the state of the art (for/against/undecided): "
                         + ", ".join(f"{m} {'/'.join(map(str, _count(o)))}" for m, o in per_method.items() if o))
    return claim


def _claim_soc2m_high_flow(figs: Mapping[int, FigureData]) -> Claim:
    claim = Claim(2, "At high flow (q ≥ 432 veh/h, RVD) soc2m has the lowest delay, more than 50 % below the "
                     "state of the art at the highest flow", "Fig. 5, q = 432 … 720")
    fd = figs.get(5)
    if fd is None:
        claim.numbers = "Fig. 5 not run"
        return claim
    xs = [x for x in fd.xs if x >= HIGH_FLOW_Q]
    outcomes, lowest_mean = [], 0
    for x in xs:
        outcome, low = _lowest_at(fd, x, "soc2m", claim, "")
        lowest_mean += low == "soc2m"
        outcomes.append(outcome)
    part_a = _verdict(*_count(outcomes)[:2], len(outcomes))
    x_max = max(fd.xs)
    sota = fd.lowest(x_max, list(STATE_OF_THE_ART))
    d = fd.diff(x_max, "soc2m", sota)
    red = _rel(-d["mean"], d["mean_b"])
    red_lo = _rel(-d["ci_hi"], d["mean_b"]) if d["ci_hi"] is not None else None
    red_hi = _rel(-d["ci_lo"], d["mean_b"]) if d["ci_lo"] is not None else None
    if red_lo is not None and red_lo > HALVING:
        part_b = "supported"
    elif red_hi is not None and red_hi < HALVING:
        part_b = "not supported"
    else:
        part_b = "mixed"
    claim.details.append(f"q = {x_max:g}: soc2m {_s(d['mean_a'])} vs state of the art {sota} {_s(d['mean_b'])}: "
                         f"reduction {_pct(red, False)} (95 % CI {_pct(red_lo, False)} … {_pct(red_hi, False)}) "
                         f"→ {part_b}")
    kinds = {"supported" if v == "supported" else "not" if v.startswith("not") else "mixed" for v in (part_a, part_b)}
    if kinds == {"supported"}:
        claim.verdict = "supported"
    elif "supported" not in kinds and "not" in kinds:
        claim.verdict = "not supported"
    else:
        claim.verdict = "mixed"
    f, a, u = _count(outcomes)
    claim.numbers = (f"(a) soc2m significantly lowest at {f} of {len(xs)} points, significantly beaten at {a}, "
                     f"undecided at {u}; lowest mean at {lowest_mean} of {len(xs)} → {part_a}. (b) q = {x_max:g}: "
                     f"soc2m {_s(d['mean_a'])} vs {sota} {_s(d['mean_b'])}, reduction {_pct(red, False)} "
                     f"(CI {_pct(red_lo, False)} … {_pct(red_hi, False)}) → {part_b}")
    return claim


def _claim_soc2_low_flow(figs: Mapping[int, FigureData]) -> Claim:
    claim = Claim(3, "Below about 400 veh/h soc2 is best", "Figs. 5 and 7, q = 36 … 396")
    outcomes, lowest_mean, per_fig = [], 0, []
    for n in (5, 7):
        fd = figs.get(n)
        if fd is None:
            continue
        fig_out = []
        for x in (x for x in fd.xs if x < LOW_FLOW_Q):
            outcome, low = _lowest_at(fd, x, "soc2", claim, f"Fig. {n}, ")
            lowest_mean += low == "soc2"
            fig_out.append(outcome)
        outcomes += fig_out
        per_fig.append(f"Fig. {n} {'/'.join(map(str, _count(fig_out)))}")
    if not outcomes:
        claim.numbers = "Figs. 5 and 7 not run"
        return claim
    f, a, u = _count(outcomes)
    claim.verdict = _verdict(f, a, len(outcomes))
    claim.numbers = (f"soc2 significantly lowest at {f} of {len(outcomes)} points, significantly beaten at {a}, "
                     f"undecided at {u} (for/against/undecided: {', '.join(per_fig)}); lowest mean at "
                     f"{lowest_mean} of {len(outcomes)}")
    return claim


def _claim_soc2m_flat(figs: Mapping[int, FigureData]) -> Claim:
    claim = Claim(4, "soc2m stays nearly flat as f grows", "Fig. 6 (RVD, as in the paper); Fig. 8 for context")
    fd = figs.get(6)
    if fd is None:
        claim.numbers = "Fig. 6 not run"
        return claim
    f0 = min(fd.xs)
    outcomes, worst = [], 0.0
    for x in (x for x in fd.xs if x != f0):
        d = fd.along("soc2m", x, f0)
        rc = _rel(d["mean"], d["mean_b"])
        lo = _rel(d["ci_lo"], d["mean_b"]) if d["ci_lo"] is not None else None
        hi = _rel(d["ci_hi"], d["mean_b"]) if d["ci_hi"] is not None else None
        if lo is not None and -FLAT_BAND < lo and hi < FLAT_BAND:
            outcome = "for"
        elif lo is not None and (lo > FLAT_BAND or hi < -FLAT_BAND):
            outcome = "against"
        else:
            outcome = "undecided"
        outcomes.append(outcome)
        worst = max(worst, abs(rc)) if rc is not None else worst
        claim.details.append(f"Fig. 6, {fd.label(x)}: soc2m {_s(d['mean_a'])} vs {_s(d['mean_b'])} at f = 0: change "
                             f"{_pct(rc)} (95 % CI {_pct(lo)} … {_pct(hi)}) → {outcome}")
    f, a, u = _count(outcomes)
    claim.verdict = _verdict(f, a, len(outcomes))
    f1 = max(fd.xs)
    context = []
    for n in (6, 8):
        other = figs.get(n)
        if other is None:
            continue
        changes = []
        for c in other.controllers:
            d = other.along(c, f1, f0)
            changes.append(f"{c} {_pct(_rel(d['mean'], d['mean_b']))}")
        context.append(f"Fig. {n}: " + ", ".join(changes))
    claim.numbers = (f"soc2m within ±{100 * FLAT_BAND:.0f} % of its f = 0 delay (whole CI) at {f} of "
                     f"{len(outcomes)} values of f, outside at {a}, undecided at {u}; largest change "
                     f"{_pct(worst, False)}. Change from f = 0 to f = 100 %, every controller: " + "; ".join(context))
    return claim


CRITERIA = f"""\
All comparisons use the **paired differences** of SPEC §7's common random numbers: the runs of
two points share their seeds, d = delay(a) − delay(b) per seed, and the 95 % Student-t interval
of the d's (mean ± t₀.₉₇₅,ₙ₋₁ · sd/√n). *a significantly below b* means the whole interval is
below 0. With one run per point there are no intervals and nothing is significant.

- **State of the art** at a point: the better (lower mean delay) of sotl and soc; in the VSN
  figures (7, 8), where sotl is not run, soc.
- **Claim 1.** At each point of every figure run, the best interval method (lowest mean of soc2,
  socm, soc2m) is compared with the state of the art: *for* if significantly below, *against*
  if significantly above, else *undecided*. (Choosing the best of each side by its mean
  favours neither side.)
- **Claim 2.** (a) At each q ≥ {HIGH_FLOW_Q:g} veh/h of Fig. 5: *for* if soc2m is significantly
  below every other controller, *against* if some controller is significantly below soc2m,
  else *undecided*; rated by the rule below. (b) At the highest flow (q = 720): the reduction
  r = (state of the art − soc2m) / state of the art, its interval the paired interval divided by
  the state of the art's mean (that mean taken as fixed); *supported* if the whole interval of r
  is above {100 * HALVING:.0f} %, *not supported* if it is below, else *mixed*. The claim is
  *supported* if (a) and (b) are, *not supported* if neither is supported and one is not
  supported, else *mixed*.
- **Claim 3.** At each q < {LOW_FLOW_Q:g} veh/h of Figs. 5 and 7: *for* if soc2 is significantly below
  every other controller, *against* if some controller is significantly below soc2, else
  *undecided*.
- **Claim 4.** For each f > 0 of Fig. 6: the relative change of soc2m's delay against f = 0,
  c = (delay(f) − delay(0)) / delay(0) on shared seeds, its interval the paired interval
  divided by delay(0); *for* if the whole interval lies within ±{100 * FLAT_BAND:.0f} % ("nearly flat"),
  *against* if it lies wholly outside, else *undecided*.
- **Verdict** from the point outcomes: *supported* if no point is against and more than half are
  for; *not supported* if more points are against than for; *mixed* otherwise (*inconclusive*
  when no point is significant either way). A claim whose figures were not run is *not
  evaluated*.
"""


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
        from app.behaviour import behaviour_markdown

        out += behaviour_markdown(rows_by_fig)
    out += ["## Details", ""]
    for c in claims:
        out.append(f"### Claim {c.number}: {c.text}")
        out.append("")
        out += [f"- {line}" for line in c.details] or ["- not evaluated"]
        out.append("")
    return "\n".join(out)


__all__ = ["reproduce", "evaluate_claims", "summary_markdown", "points_csv", "Provenance", "CRITERIA", "seed_text"]
