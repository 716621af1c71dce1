"""One simulation of a live session, read only through :class:`~core.simulation.Simulation`'s API.

A :class:`LiveRun` advances its simulation with ``sim.step(n)`` in chunks no longer than the
simulation's decision ring (``decision_log_s`` = :data:`DECISION_RING_S`), and after every
chunk reads that chunk's decision records with ``sim.decisions(since=…)``, so that no decision
is lost however far a frame or a ``step`` command goes. From them it keeps the last decision
of every intersection (what a frame shows) and each intersection's last
:data:`~app.live.commands.HISTORY_STEPS` decided records and minimum greens held without a
decision (the history panel, answered as :func:`core.decisions.record_dicts`). Memory is bounded by the grid, never by the run: the
ring and the history store each hold about 10 floats per intersection and kept step
(≈ 3 MB and 6 MB on 16 × 16).
"""

from __future__ import annotations

import numpy as np

from app.live.commands import HISTORY_STEPS
from app.live.frames import num
from core.config import Scenario
from core.decisions import held_starts, record_dicts, record_fields
from core.simulation import Simulation

DECISION_RING_S = 300   # steps of decision records the simulation keeps between two reads


class LiveRun:
    """One simulation plus the last decision per intersection and the per-intersection history."""

    def __init__(self, scenario: Scenario):
        self.sim = Simulation(scenario, decision_log_s=DECISION_RING_S)
        net = self.sim.network
        self.actions = tuple(net.action_names)
        self.fields = record_fields(self.actions)
        n, m = net.n_intersections, len(self.actions)
        self.last_t = np.full(n, -1, np.int32)
        self.last_lo = np.full((n, m), np.nan, np.float32)
        self.last_hi = np.full((n, m), np.nan, np.float32)
        self.last_win = np.full((n, m), np.nan, np.float32)
        self.last_chosen = np.zeros(n, np.int8)
        self.last_certain = np.ones(n, np.uint8)
        self.hist_t = np.zeros((n, HISTORY_STEPS), np.int64)
        self.hist = np.full((n, HISTORY_STEPS, len(self.fields)), np.nan, np.float32)
        self.hist_n = np.zeros(n, np.int64)

    @property
    def finished(self) -> bool:
        return self.sim.finished

    def advance(self, n: int) -> int:
        """``n`` seconds (never past the scenario's end), reading the decisions of every chunk; the seconds done."""
        t0 = self.sim.t
        while n > self.sim.t - t0 and not self.sim.finished:
            since = self.sim.t
            # a chunk fits the ring: it keeps DECISION_RING_S steps, or the whole scenario when shorter
            self.sim.step(min(n - (since - t0), DECISION_RING_S))
            self._read(self.sim.decisions(since=since))
        return self.sim.t - t0

    def _read(self, rec: dict) -> None:
        """Take the records of some steps ({"t", column: [step, intersection]}, oldest first)."""
        decided = rec["decided"] > 0
        starts = held_starts(rec)                  # the first second of each minimum green held without a decision
        if starts.shape[0]:                        # ... unless the last chunk's last row kept began that one
            last = self.hist[np.arange(len(self.hist_n)), (self.hist_n - 1) % HISTORY_STEPS]
            going_on = (self.hist_n > 0) & (last[:, self.fields.index("decided")] <= 0) & \
                (last[:, self.fields.index("held_until")] == rec["held_until"][0])
            starts[0] &= ~going_on
        kept = decided | starts
        counts = kept.sum(axis=0)
        idx = np.flatnonzero(decided.any(axis=0))
        if counts.sum() == 0:
            return
        # the last decision of every intersection that decided
        k = decided.shape[0] - 1 - np.argmax(decided[::-1, idx], axis=0)
        self.last_t[idx] = rec["t"][k]
        for j, a in enumerate(self.actions):
            self.last_lo[idx, j] = rec[f"cost_lo_{a}"][k, idx]
            self.last_hi[idx, j] = rec[f"cost_hi_{a}"][k, idx]
            self.last_win[idx, j] = rec[f"window_{a}"][k, idx]
        self.last_chosen[idx] = rec["chosen"][k, idx]
        self.last_certain[idx] = rec["certain"][k, idx]
        # every kept record into its intersection's ring of HISTORY_STEPS (the last ones only)
        ii, ss = np.nonzero(kept.T)                 # by intersection, then step
        rank = np.arange(ii.size) - (np.cumsum(counts) - counts)[ii]
        keep = rank >= counts[ii] - HISTORY_STEPS
        ii, ss, rank = ii[keep], ss[keep], rank[keep]
        slot = (self.hist_n[ii] + rank) % HISTORY_STEPS
        self.hist_t[ii, slot] = rec["t"][ss]
        for j, name in enumerate(self.fields):
            self.hist[ii, slot, j] = rec[name][ss, ii]
        self.hist_n += counts

    def history(self, i: int, limit: int) -> list[dict]:
        """Intersection ``i``'s last ``limit`` decisions (at most HISTORY_STEPS), oldest first, as
        :func:`core.decisions.record_dicts`."""
        n = int(self.hist_n[i])
        k = min(n, HISTORY_STEPS, limit)
        slots = (n - k + np.arange(k)) % HISTORY_STEPS
        records = {"t": self.hist_t[i, slots]}
        records.update({name: self.hist[i, slots, j][:, None] for j, name in enumerate(self.fields)})
        return record_dicts(records, 0, self.actions)

    def measures(self, vehicles: dict) -> dict:
        """The running measures of a frame (``vehicles``: ``sim.vehicles()`` now)."""
        m = self.sim.measures()
        return {"avg_delay_s": num(m["avg_delay_s"]), "avg_stopped_s": num(m["avg_stopped_s"]),
                "vehicles_in_network": m["vehicles_in_network"],
                "vehicles_in_entry_queues": m["vehicles_in_entry_queues"],
                "halted_vehicles": int((vehicles["vel"] == 0).sum()),
                "vehicles_generated": m["vehicles_generated"], "vehicles_completed": m["vehicles_completed"],
                "switches": int(self.sim.signals()["switches"].sum()),
                "uncertain_decision_share": num(m["uncertain_decision_share"]), "gridlock_s": m["gridlock_s"]}

    def snapshot(self) -> dict:
        """This run's part of a frame (app.live.frames.RUN_FIELDS), arrays as numpy arrays."""
        sim = self.sim
        veh = sim.vehicles()
        sig = sim.signals()
        return {
            "controller": sim.scenario.controller, "detection": sim.scenario.detection, "q": sim.scenario.q,
            "slow_fraction": sim.scenario.slow_fraction, "n_veh": int(veh["cell"].shape[0]),
            "veh_cell": veh["cell"], "veh_cls": veh["cls"],
            "sig_action": sig["action"], "sig_setup": sig["setup_left"], "sig_held_until": sig["held_until"],
            "dec_t": self.last_t.copy(), "dec_lo": self.last_lo.copy(), "dec_hi": self.last_hi.copy(),
            "dec_win": self.last_win.copy(), "dec_chosen": self.last_chosen.copy(),
            "dec_certain": self.last_certain.copy(),
            "measures": self.measures(veh),
        }
