"""The interval model of SOC_2, SOC_M and SOC_2M on approaches with a left-turn pocket, the
lane and the pocket coupled at the taper (the reading ``pocket_queues = coupled``;
:mod:`core.interval_pair`, docs/model.md, "Turn pockets").

With pockets every stop line is a row of the observation (``n_approaches + a`` is approach
``a``'s pocket) and every stage shows a line all its turns or none (the lines are plain,
:func:`core.network.stages.line_stage_tables`). The apart reading (:mod:`core.controllers.interval_model`)
simulates each line's queue on its own; these kernels simulate each approach's two rows
together, each line under the action's plan for it (:func:`~core.controllers.interval_model.stream_plan`),
so that left turns queued back beyond a full pocket hold up the lane in the prediction:

* :func:`pair_costs` — SOC_2 / SOC_2M's C(α) (eqs. 3–6), each row's zeros over its own
  stream's horizon;
* their T(α) (eq. 13): :func:`core.controllers.interval_model.interval_windows` with G_α the
  coupled clear time (:func:`core.interval_pair.pair_green_needed`);
* SOC_M's eq. 12: :func:`core.controllers.interval_model.interval_eq12_costs` with G and N
  from the coupled model (:func:`core.interval_pair.pair_green_needed`,
  :func:`core.interval_pair.pair_waiting`; stepped afresh: a line's red run depends on its
  neighbour's plan, so the RVD red-run records of
  :func:`~core.controllers.interval_model.memo_waiting` do not apply).

Where no left turn is on the lane, each gives exactly the apart reading's values (tested).
"""

from __future__ import annotations

from core import decisions
from core.controllers.interval_model import stream_plan
from core.interval_pair import pair_zeros
from core.jit import kernel

@kernel
def pair_costs(i, current, n_actions, int_lines, line_serving, obs_n, xlo, xhi, vlo, vhi, stop, vmax_lo, vmax_hi,
               tau, min_green, cost_lo, cost_hi, window, sx, sv, acc, common_horizon, taper):
    """C(α) for every action (:func:`core.controllers.interval_model.interval_costs` with each
    approach's lane and pocket simulated together)."""
    m = cost_lo.shape[1]
    n_appr = obs_n.shape[0] // 2
    acc[:] = 0.0  # S⁻ of each action, then S⁺ of each action
    for d in range(int_lines.shape[1]):
        a = int_lines[i, d]
        if a < 0 or a >= n_appr:
            continue  # the approaches; each brings its pocket's row k
        k = a + n_appr
        nl, nk = obs_n[a], obs_n[k]
        if nl + nk == 0:
            continue
        for action in range(n_actions):
            kept = action == current
            g_lane, h_lane = stream_plan(line_serving[a, current], line_serving[a, action], kept, tau, min_green,
                                         common_horizon)
            g_pocket, h_pocket = stream_plan(line_serving[k, current], line_serving[k, action], kept, tau, min_green,
                                             common_horizon)
            acc[action] += pair_zeros(xlo, vlo, a, k, nl, nk, vmax_lo, stop, taper, g_lane, g_pocket, h_lane,
                                      h_pocket, sx, sv)
            acc[m + action] += pair_zeros(xhi, vhi, a, k, nl, nk, vmax_hi, stop, taper, g_lane, g_pocket, h_lane,
                                          h_pocket, sx, sv)
    for action in range(n_actions):
        lo, hi = acc[action], acc[m + action]
        decisions.set_cost(cost_lo, cost_hi, window, i, action, min(lo, hi), max(lo, hi), 0.0)
