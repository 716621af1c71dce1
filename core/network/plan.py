"""The network's plan, read from a description beside its arrays (:mod:`core.network.compiler`):
each signal's stages as the kernels' actions (``stage_mv``, the ``STAGE_SETS`` entry they are,
each signal's own stage names), its timing and fixed-time program (:func:`signal_plan`), and the
demand: the sources' rates and each approach's turn shares (:func:`demand_plan`). What today's
kernels cannot run (timing that differs between signals, turn ratios on only some approaches) is
refused naming the element."""

from __future__ import annotations

import numpy as np

from core.network.arrays import LEFT
from core.network.description import Description
from core.network.stages import STAGE_SETS, stage_tables
from core.network.validate import unsupported as _refuse


def _same(values: dict, where: str, what: str):
    """The one value of ``values`` (element → value), or a refusal naming two that differ."""
    distinct = sorted(set(values.values()), key=repr)
    if len(distinct) > 1:
        first = next(k for k, v in values.items() if v == distinct[0])
        second = next(k for k, v in values.items() if v == distinct[1])
        _refuse(where, f"{what} the same everywhere for now ({first}: {distinct[0]!r}, {second}: {distinct[1]!r})")
    return distinct[0] if distinct else None


def signal_plan(d: Description, g_of: dict, mu_of: dict, int_appr: np.ndarray, appr_dir: np.ndarray,
             n_mv: int) -> tuple:
    """The actions (stages) of every junction, the STAGE_SETS entry they are, and the signals'
    timing: one transition time, one minimum green, each junction's fixed-time program and stage
    names."""
    n_int = len(set(g_of.values()))
    own = {g_of[s.junctions[0]]: [st.name for st in s.stages] for s in d.signals}
    lists = {tuple(v) for v in own.values()}
    # one set of names where every signal has it (the grid), else the stages by number: each signal keeps its
    # own names in the plan (stage_names), where its program names them
    names = lists.pop() if len(lists) == 1 else (tuple(f"stage{k}" for k in range(max(map(len, lists))))
                                                 if lists else None)
    stage_mv = np.zeros((n_int, max(len(names or ()), 1), n_mv), np.bool_)
    n_actions = np.ones(n_int, np.int32)
    signalled = {g_of[s.junctions[0]] for s in d.signals}
    for c in d.connections:                       # an unsignalised junction: one stage showing every connection
        if g_of[c.junction] not in signalled:
            stage_mv[g_of[c.junction], 0, mu_of[c.id]] = True
    programs = [None] * n_int
    for k, s in enumerate(d.signals):
        i = g_of[s.junctions[0]]
        n_actions[i] = len(s.stages)
        for act, st in enumerate(s.stages):
            for c in st.green + st.permissive:
                stage_mv[i, act, mu_of[c]] = True
        if any(t.kept_green for t in s.transitions):
            _refuse(f"signals[{k}] {s.id!r}.transitions", "links kept green through a transition come next")
        if len(s.transitions) != len(s.stages) * (len(s.stages) - 1):
            _refuse(f"signals[{k}] {s.id!r}.transitions", "a transition between every two stages, for now")
        if s.program is not None:
            programs[i] = {"order": list(s.program.order), "green_s": list(s.program.green_s),
                           "offset_s": s.program.offset_s}
    setup = _same({f"{s.id} {t.source} → {t.target}": t.time_s for s in d.signals for t in s.transitions}, "signals",
                  "transition times")
    min_green = _same({f"{s.id} {st.name}": st.min_green_s for s in d.signals for st in s.stages}, "signals",
                      "minimum greens")
    stages = "custom"
    compass = int_appr.shape[1] == 4 and (int_appr >= 0).all() and all(   # every junction four-leg, by heading
        appr_dir[int_appr[i, k]] == k for i in range(n_int) for k in range(4))
    for key, table in STAGE_SETS.items():
        if compass and names == tuple(n for n, _, _ in table) and np.array_equal(
                stage_tables(int_appr, key)["stage_mv"], stage_mv):
            stages = key
    if not d.signals:
        names = ("all",)
    return names, stage_mv, n_actions, stages, {"setup_time_s": setup, "min_green_s": min_green,
                                                "programs": programs,
                                                "stage_names": [own.get(i, list(names)) for i in range(n_int)]}


def demand_plan(d: Description, mv_of: dict, n_appr: int) -> dict:
    """The sources' mean rate (``q``), each entry's share of the demand where the rates differ
    (``entry_weights``, mean 1; :meth:`core.network.Network.entry_weights`) and each approach's turn shares (``appr_shares``:
    straight, left, right; None without turn ratios), with ``turn_left`` and ``turn_right``
    where every approach has the same."""
    rates = np.array([s.rate_veh_h for s in d.sources], np.float64)   # in entry order
    q = float(rates.mean()) if len(rates) else None
    weights = None if len(set(rates.tolist())) < 2 else (rates / rates.mean()).tolist()
    shares = np.zeros((n_appr, 3))
    for r in d.routing.turn_ratios:
        for c, share in r.shares:
            a, turn = mv_of[c]
            shares[a, turn] += share
    given = {mv_of[c][0] for r in d.routing.turn_ratios for c, _ in r.shares}
    if len(given) not in (0, n_appr):
        _refuse("routing.turn_ratios", f"turn ratios on every approach or none, for now (got {len(given)} of "
                                       f"{n_appr})")
    if not given:
        return {"q": q, "entry_weights": weights, "turn_left": 0.0, "turn_right": 0.0, "appr_shares": None}
    same = bool(np.all(shares == shares[0]))
    return {"q": q, "entry_weights": weights, "turn_left": float(shares[0, LEFT]) if same else None,
            "turn_right": float(shares[0, 2]) if same else None, "appr_shares": shares.tolist()}
