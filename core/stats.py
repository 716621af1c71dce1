"""Statistics of a sweep (SPEC §7): per-point Student-t intervals, paired differences.

Definitions (also written into every ``summary.md`` the reproduce command produces):

- **Per point**: over the runs of one point (one value of every varied field; the runs
  differ only in their seed), the mean, the sample standard deviation ``sd`` (divisor n − 1),
  ``n`` and the two-sided Student-t confidence interval
  ``mean ± t_{(1+level)/2, n−1} · sd / √n`` (``level`` = 0.95 by default).
- **n = 1**: the mean is reported; ``sd``, ``ci_lo``, ``ci_hi`` and ``half_width`` are
  ``None`` (JSON ``null``): one run carries no estimate of its spread. ``n = 0`` gives
  ``mean = None`` too.
- **Paired differences**: two points that differ only in one field (``by``, e.g. the
  controller) were run on the same seeds (common random numbers). For every seed present in
  both, ``d = measure(a) − measure(b)``; the interval above is applied to the ``d``'s. Demand
  noise shared by both runs cancels in ``d``, which is why the paired interval is much
  narrower than the difference of two independent intervals. A difference is called
  *significant* when its interval excludes 0.
- Runs whose measure is ``None`` (e.g. an average over zero vehicles) are left out and
  counted in ``n_missing``.

**The t quantile without scipy.** ``core`` imports numpy and numba only (STYLE.md §4), so
scipy — the obvious library for ``t.ppf`` — would be a 40 MB dependency of the model for one
function. Sample sizes are integers, so the degrees of freedom ν are too, and for integer ν
the Student-t distribution function is a *finite* trigonometric series (Abramowitz & Stegun
26.7.3 odd ν, 26.7.4 even ν), exact up to rounding. :func:`t_quantile` inverts it by bisection
to full double precision; the tests check it against tabulated quantiles (and against scipy
when scipy happens to be installed).
"""

from __future__ import annotations

import json
import math
from functools import lru_cache
from typing import Any, Iterable, Mapping, Sequence

import numpy as np

from core.params import ConfigError

__all__ = ["t_quantile", "t_interval", "summarize_points", "paired_differences", "measure_value"]


# --------------------------------------------------------------------------------------
# Student-t quantile


def _t_central_probability(theta: float, df: int, ratios: np.ndarray) -> float:
    """A(t | ν) = P(|T| ≤ t) for t = √ν · tan θ (A&S 26.7.3 / 26.7.4).

    ``ratios`` are the term-to-term factors of the series without the cos² θ power:
    even ν: (2k − 1)/(2k), odd ν: 2k/(2k + 1), k = 1, 2, …
    """
    s, c = math.sin(theta), math.cos(theta)
    series = 1.0 + float(np.cumprod(ratios * (c * c)).sum()) if len(ratios) else 1.0
    if df % 2 == 0:  # A = sin θ (1 + ½ cos²θ + (1·3)/(2·4) cos⁴θ + … + cos^{ν−2}θ term)
        return s * series
    if df == 1:      # A = 2θ/π (Cauchy)
        return 2.0 * theta / math.pi
    # A = (2/π) (θ + sin θ cos θ (1 + ⅔ cos²θ + (2·4)/(3·5) cos⁴θ + … + cos^{ν−3}θ term))
    return 2.0 / math.pi * (theta + s * c * series)


@lru_cache(maxsize=4096)
def t_quantile(p: float, df: int) -> float:
    """The p-quantile of Student's t with ``df`` (integer ≥ 1) degrees of freedom, p in (0, 1).

    Exact series for integer ν (module docstring), inverted by bisection on θ = atan(t/√ν) in
    [0, π/2), where the central probability is increasing; 200 halvings exhaust double
    precision. ``t_quantile(0.975, 9)`` = 2.262157…
    """
    if isinstance(df, bool) or not isinstance(df, (int, np.integer)) or df < 1:
        raise ConfigError("df", f"must be an integer >= 1 (got {df!r})")
    if not (0.0 < p < 1.0):
        raise ConfigError("p", f"must be strictly between 0 and 1 (got {p!r})")
    df = int(df)
    if p == 0.5:
        return 0.0
    central = abs(2.0 * p - 1.0)           # P(|T| ≤ t) for the quantile's |t|
    k = np.arange(1, (df // 2) if df % 2 == 0 else (df - 1) // 2, dtype=np.float64)
    ratios = (2 * k - 1) / (2 * k) if df % 2 == 0 else (2 * k) / (2 * k + 1)
    lo, hi = 0.0, math.pi / 2
    for _ in range(200):
        mid = 0.5 * (lo + hi)
        if mid in (lo, hi):
            break
        if _t_central_probability(mid, df, ratios) < central:
            lo = mid
        else:
            hi = mid
    t = math.sqrt(df) * math.tan(0.5 * (lo + hi))
    return t if p > 0.5 else -t


# --------------------------------------------------------------------------------------
# intervals


def t_interval(values: Iterable[float], level: float = 0.95) -> dict:
    """Mean, sample sd, n and the two-sided Student-t ``level`` interval of ``values``.

    Returns ``{"mean", "sd", "n", "ci_lo", "ci_hi", "half_width", "level"}``. With n = 1,
    ``sd``/``ci_lo``/``ci_hi``/``half_width`` are ``None``; with n = 0 ``mean`` is ``None``
    too. Non-finite values are refused (ConfigError naming ``values``).
    """
    if isinstance(level, bool) or not isinstance(level, (int, float)) or not (0.0 < level < 1.0):
        raise ConfigError("level", f"must be strictly between 0 and 1 (got {level!r})")
    data = np.asarray([float(v) for v in values], dtype=np.float64)
    if not np.all(np.isfinite(data)):
        raise ConfigError("values", "must all be finite numbers (got NaN or infinity)")
    n = int(data.size)
    out: dict[str, Any] = {"mean": None, "sd": None, "n": n, "ci_lo": None, "ci_hi": None,
                           "half_width": None, "level": float(level)}
    if n == 0:
        return out
    mean = float(data.mean())
    out["mean"] = mean
    if n == 1:
        return out
    sd = float(data.std(ddof=1))
    half = t_quantile(0.5 + level / 2.0, n - 1) * sd / math.sqrt(n)
    out.update(sd=sd, ci_lo=mean - half, ci_hi=mean + half, half_width=half)
    return out


def measure_value(row: Mapping, measure: str) -> float | None:
    """A row's measure by dotted name (``avg_delay_s``, ``by_class.slow.avg_delay_s``)."""
    node: Any = row["measures"]
    for part in measure.split("."):
        if not isinstance(node, Mapping) or part not in node:
            raise ConfigError("measure", f"unknown measure {measure!r} (no {part!r} in the run's measures)")
        node = node[part]
    if node is None:
        return None
    if isinstance(node, bool) or not isinstance(node, (int, float)):
        raise ConfigError("measure", f"{measure!r} is not a number (got {type(node).__name__})")
    return float(node)


def _canon(values: Mapping) -> str:
    return json.dumps(values, sort_keys=True, separators=(",", ":"))


def summarize_points(rows: Sequence[Mapping], measure: str = "avg_delay_s", level: float = 0.95) -> list[dict]:
    """One entry per point (rows grouped by their varied ``values``), in point order.

    Each entry: ``point``, ``values``, ``measure``, the :func:`t_interval` keys, ``seeds``
    (sorted seeds of the runs that entered the mean) and ``n_missing`` (runs whose measure
    was ``None``).
    """
    groups: dict[str, dict] = {}
    for row in rows:
        g = groups.setdefault(_canon(row["values"]), {"point": row["point"], "values": dict(row["values"]),
                                                      "pairs": [], "n_missing": 0})
        g["point"] = min(g["point"], row["point"])
        value = measure_value(row, measure)
        if value is None:
            g["n_missing"] += 1
        else:
            g["pairs"].append((int(row["seed"]), value))
    out = []
    for g in sorted(groups.values(), key=lambda g: g["point"]):
        pairs = sorted(g["pairs"])
        entry = {"point": g["point"], "values": g["values"], "measure": measure}
        entry.update(t_interval([v for _, v in pairs], level))
        entry["seeds"] = [s for s, _ in pairs]
        entry["n_missing"] = g["n_missing"]
        out.append(entry)
    return out


def paired_differences(rows: Sequence[Mapping], by: str = "controller", measure: str = "avg_delay_s",
                       level: float = 0.95) -> list[dict]:
    """Paired differences between the values of ``by`` on shared seeds, per point-group.

    Rows are grouped by their varied ``values`` without ``by`` (the *group*, e.g. ``{"q":
    540.0}``); ``by``'s value is read from each row's full scenario, so ``by`` need not be
    varied. For every pair (a, b) of ``by``-values in order of first appearance (a first),
    on the seeds where both have the measure: ``d = measure(a) − measure(b)``. Entry keys:
    ``group``, ``by``, ``a``, ``b``, ``measure``, the :func:`t_interval` keys of d, ``seeds``,
    ``mean_a`` and ``mean_b`` (means over those same seeds). ``mean < 0`` means a is lower.
    """
    groups: dict[str, dict] = {}
    for row in rows:
        if by not in row["scenario"]:
            raise ConfigError("by", f"unknown scenario field {by!r}")
        group = {k: v for k, v in row["values"].items() if k != by}
        g = groups.setdefault(_canon(group), {"group": group, "first_point": row["point"], "levels": {}})
        g["first_point"] = min(g["first_point"], row["point"])
        level_value = row["scenario"][by]
        per_seed = g["levels"].setdefault(_canon(level_value), {"value": level_value, "first": row["point"],
                                                                "seeds": {}})
        per_seed["first"] = min(per_seed["first"], row["point"])
        value = measure_value(row, measure)
        if value is not None:
            per_seed["seeds"].setdefault(int(row["seed"]), value)
    out = []
    for g in sorted(groups.values(), key=lambda g: g["first_point"]):
        levels = sorted(g["levels"].values(), key=lambda lv: lv["first"])
        for i, la in enumerate(levels):
            for lb in levels[i + 1:]:
                seeds = sorted(set(la["seeds"]) & set(lb["seeds"]))
                a = np.array([la["seeds"][s] for s in seeds])
                b = np.array([lb["seeds"][s] for s in seeds])
                entry = {"group": dict(g["group"]), "by": by, "a": la["value"], "b": lb["value"], "measure": measure}
                entry.update(t_interval(a - b, level))
                entry["seeds"] = seeds
                entry["mean_a"] = float(a.mean()) if seeds else None
                entry["mean_b"] = float(b.mean()) if seeds else None
                out.append(entry)
    return out
