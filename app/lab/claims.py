"""The paper's claims (§5.3, SPEC §7) checked on the runs of Figs. 5–8 by paired differences
on common random numbers; :data:`CRITERIA` states the rules as ``summary.md`` prints them."""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Optional, Sequence

from app.lab.designs import PAPER_FIGURES, FigureDesign
from core.stats import paired_differences, summarize_points

INTERVAL_METHODS = ("soc2", "socm", "soc2m")
STATE_OF_THE_ART = ("sotl", "soc")
HIGH_FLOW_Q = 432.0       # claim 2: "q ≥ 432 veh/h"
LOW_FLOW_Q = 400.0        # claim 3: "below about 400 veh/h"
HALVING = 0.5             # claim 2: "more than 50 % below"
FLAT_BAND = 0.20          # claim 4: "nearly flat" = within ±20 % of the delay at f = 0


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



__all__ = ["Claim", "FigureData", "evaluate_claims", "CRITERIA", "INTERVAL_METHODS", "STATE_OF_THE_ART", "HIGH_FLOW_Q",
           "LOW_FLOW_Q", "HALVING", "FLAT_BAND"]
