"""Simulation lifecycle: scenario → :class:`Simulation` → step / run → :class:`SimulationResult`.

::

    sim = Simulation(Scenario(controller="maxpressure", q=540, seed=1))
    result = sim.run(progress=lambda done, total: ...)
    result.to_dict()["avg_delay_s"]

The Python layer only builds arrays, grows entry queues between chunks and reads results;
every step runs inside the controller's jitted ``run_chunk``.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Callable, Optional

import numba
import numpy as np

import core
from core import rng
from core.ca import Env, make_traffic, push_vehicle
from core.config import ConfigError, Scenario
from core.controllers import registry
from core.decisions import make_decisions, read_records
from core.demand import CLASS_NAMES, queue_room
from core.engine import World
from core.jit import numba_threads
from core.metrics import SERIES_COLUMNS, make_metrics, summarize
from core.network import STAGE_SETS, TURN_NAMES, Network
from core.readings import FIELD_DEFAULTS, physical_defaults
from core.signals import make_signals, min_green_left

DEFAULT_CHUNK_S = 600


@dataclass
class SimulationResult:
    """Measures of a finished (or stopped) run, stamped with scenario, seed and version."""

    scenario: dict
    measures: dict
    timeseries: dict = field(default_factory=dict)
    version: str = core.__version__

    def to_dict(self, timeseries: bool = False) -> dict:
        out = dict(self.measures)
        out["scenario"] = self.scenario
        out["seed"] = self.scenario["seed"]
        out["version"] = self.version
        if timeseries:
            out["timeseries"] = self.timeseries
        return out


def entry_probability(scenario: Scenario, net: Network) -> float:
    """Probability of an arrival per entry and second where every entry has the same demand:
    q / 3600 with q per entry, q / 3600 / (the network's entries) with q for the whole network
    (``Scenario.demand``)."""
    per_entry = scenario.q if scenario.demand == "per_entry" else scenario.q / net.n_entries
    return per_entry / 3600.0


def entry_probabilities(scenario: Scenario, net: Network) -> np.ndarray:
    """Each entry's arrival probability per second, ``[entry]``: :func:`entry_probability`,
    times the entry's share where the network's sources have rates of their own
    (:meth:`core.network.Network.entry_weights`, mean 1: ``q`` stays the mean per entry, or the
    network's total)."""
    p = np.full(net.n_entries, entry_probability(scenario, net))
    weights = net.entry_weights()
    return p if weights is None else p * weights


def _check_network(scenario: Scenario, net: Network) -> None:
    """A network given to :class:`Simulation` beside its scenario must have what the scenario's
    controllers and rules read of it: the stage set, the pockets, and links long enough for
    ``keep_clear = "room"``; a mismatch is a :class:`ConfigError` naming the scenario's field."""
    custom_fits = net.stages == "custom" and net.max_actions <= len(STAGE_SETS[scenario.stages])
    if net.stages != scenario.stages and not custom_fits:
        raise ConfigError("stages", f"the network's signals show {net.stages!r} stages ({net.max_actions} per "
                                    f"junction), the scenario says {scenario.stages!r}")
    if net.pocket_cells != scenario.pocket_cells:
        raise ConfigError("pocket_cells", f"the network has {net.pocket_cells}-cell pockets, the scenario says "
                                          f"{scenario.pocket_cells}")
    if net.own_turn_shares() is not None and (scenario.turn_left or scenario.turn_right):
        raise ConfigError("turn_left", "the network gives each approach its own turn shares (its description's turn "
                                       "ratios); leave the scenario's turn_left and turn_right at 0")
    weights = net.entry_weights()
    if weights is not None and entry_probability(scenario, net) * weights.max() > 1.0:
        raise ConfigError("q", f"the network's busiest source takes {weights.max():.2f} × the mean demand: at most "
                               f"{3600.0 / weights.max() * (1 if scenario.demand == 'per_entry' else net.n_entries):.0f}"
                               " veh/h here (one arrival per entry and second)")
    shortest, need = _room_after_junctions(net)
    if scenario.keep_clear == "room" and shortest < need:
        raise ConfigError("keep_clear", f"'room' needs links of at least {need} cells after every junction (the "
                                        f"network has one of {shortest}); set keep_clear = 'cell'")


def _room_after_junctions(net: Network) -> tuple:
    """The shortest link after a junction, and what ``keep_clear = "room"`` needs there: one
    more cell than the longest path through a junction."""
    if not net.n_intersections:
        return 1 << 30, 0
    exits = np.bincount(net.arrays.cell_link[net.arrays.cell_link >= 0])[net.arrays.cell_link[net.arrays.mv_exit.ravel()]]
    return int(exits.min()), (net.plan or {}).get("longest_path", 3) + 1


def leaves_paper_network(net: Network) -> bool:
    """Whether a network given beside a scenario is not the paper's network whatever the
    scenario says: stages of its own (any junction that is not the grid's two-phase cross: a T,
    a priority junction, …) or turning traffic of its own (its description's turn ratios)."""
    own = net.own_turn_shares()
    return net.stages == "custom" or (own is not None and bool(own[:, 1:].sum() > 0))


def readings_for_network(scenario: Scenario, net: Network) -> Scenario:
    """``scenario`` with the readings that the defaults rule decided (core.readings) decided
    again for the network it runs on: where the network leaves the paper's network
    (:func:`leaves_paper_network`) but the scenario's own fields do not (its turn shares 0, as a
    network with its own turns asks), every reading the scenario left to the rule takes its
    physical value, set explicitly, so that the scenario still says what runs (``keep_clear``
    only where every link after a junction has room for it). A reading set explicitly stays."""
    if physical_defaults(scenario) or not leaves_paper_network(net):
        return scenario
    fields = {name: FIELD_DEFAULTS[name][1] for name in scenario.defaulted_fields}
    shortest, need = _room_after_junctions(net)
    if fields.get("keep_clear") == "room" and shortest < need:
        del fields["keep_clear"]                  # no room for it after some junction: the cell rule stays
    spec = registry.get(scenario.controller)
    params = {p.name: p.physical for p in spec.params
              if getattr(p, "physical", None) is not None and p.name in scenario.defaulted_params}
    if not fields and not params:
        return scenario
    return scenario.replace(**fields, controller_params={**dict(scenario.controller_params), **params})


def _turns_on(shares: np.ndarray, net: Network) -> bool:
    """Whether a run keeps the turning machinery on (``Env.turns``): some movement but straight
    has a share, or a lane's straight movement differs from junction to junction (the movement
    numbering is each junction's own), so a box vehicle's movement is not its lane's one."""
    a = net.arrays
    same = np.array_equal(a.line_mv[np.arange(len(a.appr_int)), 0], a.lane_mv[a.appr_lane])
    return bool(shares[:, 1:].sum() > 0) or not same or _foes_go_together(a)


def _foes_go_together(a) -> bool:
    """Whether straight movements that are foes are shown green together (an unsignalised
    junction: priority, right before left) or an all-way stop stops every vehicle: then the gap
    rule, which runs with the turning machinery, is their right of way even without turns."""
    if a.kind_stop.any():
        return True
    for i, row in enumerate(a.int_appr):
        mvs = [int(a.line_mv[x, 0]) for x in row if x >= 0 and a.mv_lane[x, 0] >= 0]
        foes = a.kind_conflict[a.int_kind[i]]
        for act in range(int(a.int_n_actions[i])):
            green = [m for m in mvs if a.stage_mv[i, act, m]]
            if any(foes[x, y] for x in green for y in green):
                return True
    return False


class Simulation:
    """One run of one scenario on one network."""

    def __init__(self, scenario: Scenario, network: Optional[Network] = None, decision_log_s: int = 0,
                 threads: int = 1):
        """``decision_log_s``: keep the decision records of the last that many steps (a ring,
        read with :meth:`decisions`) even without ``scenario.record_decisions``, which keeps
        every step's. ``threads``: how many threads one step may use (lanes move, and the
        predictive agents observe and decide, side by side) (at most numba's ``NUMBA_NUM_THREADS``; the run is the same, bit for bit,
        with any number; it pays on big grids only, see README "Performance")."""
        if isinstance(decision_log_s, bool) or not isinstance(decision_log_s, int) or decision_log_s < 0:
            raise ValueError(f"decision_log_s: must be an integer >= 0 (got {decision_log_s!r})")
        if isinstance(threads, bool) or not isinstance(threads, int) or threads < 1:
            raise ValueError(f"threads: must be an integer >= 1 (got {threads!r})")
        self.threads = min(threads, numba_threads())
        if network is not None:
            scenario = readings_for_network(scenario, network)
        self.scenario = scenario
        self.network = network if network is not None else Network.for_scenario(scenario)
        net = self.network
        if network is not None:
            _check_network(scenario, net)
        self.controller = registry.get(scenario.controller)(scenario, net, self.threads)
        history = scenario.duration_s if scenario.record_decisions else min(decision_log_s, scenario.duration_s)
        keys = np.array([rng.stream_key(scenario.seed, s)
                         for s in (rng.STREAM_ARRIVAL, rng.STREAM_CLASS, rng.STREAM_BRAKE, rng.STREAM_TURN)],
                        np.uint64)
        cls_p = np.array([scenario.p_fast, scenario.p_slow])
        shares = net.turn_shares(scenario)
        env = Env(
            keys=keys,
            demand_prob=entry_probabilities(scenario, net),
            slow_fraction=np.array([scenario.slow_fraction]),
            cls_vmax=np.full(2, scenario.v_max, np.int64),
            cls_p53=np.array([rng.threshold53(p) for p in cls_p], np.int64),
            ff_speed=scenario.v_max - cls_p,
            entry_drop=np.array([scenario.entry == "drop"], np.bool_),
            threads=np.array([self.threads], np.int64),
            turns=np.array([_turns_on(shares, net)], np.bool_),
            turn_p53=np.array([[rng.threshold53(left), rng.threshold53(left + right)]
                               for _, left, right in shares.tolist()], np.int64).reshape(-1, 2),
            gap_cells=np.array([scenario.turn_gap_cells], np.int64),
            keep_room=np.array([scenario.keep_clear == "room"], np.bool_),
        )
        self.world = World(
            net=net.arrays,
            tr=make_traffic(net.n_cells, net.arrays.lane_len, net.n_entries, net.n_links,
                            len(net.arrays.line_appr)),
            env=env,
            sig=make_signals(self.controller.initial_actions(), scenario.setup_time_s, scenario.min_green_s,
                             net.max_actions),
            dec=make_decisions(net.n_intersections, history, net.max_actions),
            met=make_metrics(scenario.duration_s),
        )
        self._placed = 0

    # ----------------------------------------------------------------------------------
    @property
    def t(self) -> int:
        """Seconds simulated so far."""
        return int(self.world.tr.clock[0])

    @property
    def finished(self) -> bool:
        return self.t >= self.scenario.duration_s

    def step(self, n: int = 1) -> None:
        """Advance ``n`` seconds (never past the scenario's duration)."""
        if n < 0:
            raise ValueError(f"n: must be >= 0 (got {n})")
        t_end = min(self.t + n, self.scenario.duration_s)
        if self.threads > 1:
            numba.set_num_threads(self.threads)  # per calling thread: the parallel kernels' share
        while self.t < t_end:
            chunk_end = min(t_end, self.t + DEFAULT_CHUNK_S)
            self._make_queue_room(chunk_end - self.t)
            self.controller.advance(self.world, chunk_end)

    def run(self, progress: Optional[Callable[[int, int], None]] = None,
            chunk_s: int = DEFAULT_CHUNK_S) -> SimulationResult:
        """Run to the end; ``progress(done_s, total_s)`` is called after every chunk."""
        total = self.scenario.duration_s
        while not self.finished:
            self.step(min(chunk_s, total - self.t))
            if progress is not None:
                progress(self.t, total)
        return self.result()

    def measures(self) -> dict:
        """The measures of SPEC §6 now (what :meth:`result` reports, without the time series)."""
        w = self.world
        return summarize(w.tr, w.env, w.met, w.sig, w.dec, self.t, self.network.n_intersections)

    def result(self) -> SimulationResult:
        w = self.world
        measures = self.measures()
        series = w.met.series[: self.t // 60]
        timeseries = {name: [None if np.isnan(x) else float(x) for x in series[:, k]]
                      for k, name in enumerate(SERIES_COLUMNS)}
        return SimulationResult(scenario=self.scenario.to_dict(), measures=measures, timeseries=timeseries)

    # -- what-if changes mid-run (live views) ----------------------------------------------
    def set_demand(self, q: Optional[float] = None, slow_fraction: Optional[float] = None) -> None:
        """Change the demand from the next step on: ``q`` (veh/h, read as the scenario's
        ``demand`` says: at every entry or for the network) and/or the
        slow fraction ``f``. Validated with the scenario's limits (:class:`ConfigError` naming
        the field); ``self.scenario`` is replaced so that it always describes what runs.
        Arrivals keep their random streams, so the same seed still gives the same draws."""
        changes = {}
        if q is not None:
            changes["q"] = q
        if slow_fraction is not None:
            changes["slow_fraction"] = slow_fraction
        if not changes:
            return
        scenario = self.scenario.replace(**changes)
        self.world.env.demand_prob[:] = entry_probabilities(scenario, self.network)
        self.world.env.slow_fraction[0] = scenario.slow_fraction
        self.scenario = scenario

    def switch_controller(self, controller: str, detection: Optional[str] = None,
                          params: Optional[dict] = None) -> None:
        """Hand every intersection to a new controller (and optionally a new detection) from
        the next step on. Traffic, signal states (action, setup time, green and red times)
        and measures are kept; the new controller starts from its own fresh state — under RVD
        a fresh detection estimate with no vehicles known, which fills as detector events
        arrive (docs/model.md, "Live changes"). ``params`` are the new controller's
        parameters (defaults for those left out). Validated like a scenario."""
        changes: dict = {"controller": controller, "controller_params": dict(params or {})}
        if detection is not None:
            changes["detection"] = detection
        scenario = self.scenario.replace(**changes)
        self.controller = registry.get(scenario.controller)(scenario, self.network, self.threads)
        self.scenario = scenario

    # -- inspection (tests, live views) ---------------------------------------------------
    def vehicles(self) -> dict:
        """Every vehicle in the network now, lane by lane, front to back: field → array."""
        tr = self.world.tr
        cap = tr.lv_pos.shape[1]
        lanes, rings = [], []
        for lane in range(len(tr.lane_count)):
            rings.append((tr.lane_head[lane] + np.arange(tr.lane_count[lane])) % cap)
            lanes.append(np.full(tr.lane_count[lane], lane, np.int64))
        lane = np.concatenate(lanes) if lanes else np.zeros(0, np.int64)
        ring = np.concatenate(rings) if rings else np.zeros(0, np.int64)
        pos = tr.lv_pos[lane, ring]
        return {
            "lane": lane,
            "pos": pos,
            "cell": self.network.arrays.lane_cell[lane, pos].astype(np.int64),
            "vel": tr.lv_vel[lane, ring],
            "cls": tr.lv_cls[lane, ring],
            "serial": tr.lv_serial[lane, ring],
            "generated_s": tr.lv_gen[lane, ring],
            "movement": tr.lv_mv[lane, ring].astype(np.int64),  # its movement at its next (or current) box
            "turn": self.network.arrays.mv_turn[tr.lv_mv[lane, ring]].astype(np.int64),  # 0 straight, 1 left, 2 right
            "travelled": pos - tr.lv_origin[lane, ring],        # cells along its route so far
            "boxes_passed": tr.lv_hops[lane, ring],              # intersections it has driven through
        }

    @property
    def decision_log_s(self) -> int:
        """How many steps of decision records are kept (the run's length with
        ``record_decisions``; 0: none)."""
        return int(self.world.dec.history.shape[0])

    def decisions(self, since: int = 0) -> dict:
        """The decision records of steps ``since`` … t − 1 that are kept (every step with
        ``record_decisions``, the last :attr:`decision_log_s` otherwise): ``{"t": the steps,
        column: array [step, intersection]}``, columns :func:`core.decisions.record_fields`.
        Steps older than the log are gone: ``t`` starts at the oldest kept."""
        return read_records(self.world.dec.history, self.t, since, self.network.action_names)

    def decision_history(self) -> dict:
        """Per-step decision records (needs ``record_decisions``): field → [step, intersection]."""
        records = self.decisions(0)
        del records["t"]
        return records

    def signals(self) -> dict:
        """The signal state now, per intersection: ``action`` served (or set up), ``setup_left``
        seconds of setup time left, ``green_time`` / ``red_time`` per action, ``switches``, and
        ``held_until``: the second from which the signal executes a switch where its green is
        still in the minimum green, −1 otherwise (:func:`core.signals.min_green_left`)."""
        sig = self.world.sig
        left = np.array([min_green_left.py_func(sig.setup_left, sig.green_time, sig.timing, i)
                         for i in range(len(sig.action))], np.int64)
        return {"action": sig.action.copy(), "setup_left": sig.setup_left.copy(), "green_time": sig.green_time.copy(),
                "red_time": sig.red_time.copy(), "switches": sig.switches.copy(),
                "held_until": np.where(left > 0, self.t + left, -1)}

    def last_decisions(self) -> dict:
        """This step's decision records (the latest step): ``decided``, ``chosen``, ``certain``
        per intersection and ``cost_lo``, ``cost_hi``, ``window`` per intersection and action."""
        d = self.world.dec
        return {"decided": d.decided.copy(), "chosen": d.chosen.copy(), "certain": d.certain.copy(),
                "cost_lo": d.cost_lo.copy(), "cost_hi": d.cost_hi.copy(), "window": d.window.copy()}

    def place_vehicle(self, lane: int, pos: int, cls: int = 0, vel: Optional[int] = None,
                      turn: Optional[str] = None) -> None:
        """Put a vehicle directly in the network (tests, demonstrations).

        Vehicles join the back of their lane's queue, so place each lane's vehicles from the
        front (largest ``pos``) to the back. ``turn`` ("straight", "left", "right"): its
        movement at the next box, on an incoming link only (default: its route's draw, straight
        without turns; in a left-turn pocket always left); later boxes follow its route's draws.
        """
        net, tr = self.network.arrays, self.world.tr
        if not (0 <= lane < len(net.lane_len)) or not (0 <= pos < net.lane_len[lane]):
            raise ValueError(f"lane/pos: no cell {pos} on lane {lane}")
        if cls not in (0, 1):
            raise ValueError(f"cls: must be 0 ({CLASS_NAMES[0]}) or 1 ({CLASS_NAMES[1]})")
        if tr.occ[net.lane_cell[lane, pos]] >= 0:
            raise ValueError(f"lane/pos: cell {pos} of lane {lane} is occupied")
        n = tr.lane_count[lane]
        if n > 0 and pos >= tr.lv_pos[lane, (tr.lane_head[lane] + n - 1) % tr.lv_pos.shape[1]]:
            raise ValueError("pos: place a lane's vehicles from the front (largest pos) to the back")
        pocket = bool(np.any(net.appr_pocket == lane))
        if pocket:  # a left-turn pocket (core.network.pockets) holds left turns only
            if turn not in (None, "left"):
                raise ValueError(f"turn: a left-turn pocket holds left turns only (got {turn!r})")
            turn = "left"
        if turn is not None:
            if turn not in TURN_NAMES:
                raise ValueError(f"turn: must be one of {', '.join(TURN_NAMES)} (got {turn!r})")
            if net.lane_appr[lane, pos] < 0 and not pocket:
                raise ValueError(f"turn: cell {pos} of lane {lane} is on no incoming link")
            if not pocket and net.mv_lane[net.lane_appr[lane, pos], TURN_NAMES.index(turn)] < 0:
                raise ValueError(f"turn: approach {int(net.lane_appr[lane, pos])} has no {turn} movement")
        vmax = int(self.world.env.cls_vmax[cls])  # checked: from here on the vehicle is placed
        self._placed += 1
        serial = (1 << 48) + self._placed  # never collides with generated vehicles' serials
        self.world.met.generated[cls] += 1
        m = push_vehicle(tr, self.world.env, net, lane, pos, cls, vmax if vel is None else vel, self.t, serial)
        if turn is not None and not self.world.env.turns[0]:
            # the turning machinery on (with shares 0 every draw is straight); it keeps the box
            # vehicles' movements in occ_mv, which without turns is each lane's straight one
            occupied = tr.occ >= 0
            tr.occ_mv[occupied] = net.lane_mv[tr.occ[occupied]]
            self.world.env.turns[0] = True
        if turn is not None:
            k = TURN_NAMES.index(turn)
            line = net.lane_stop[lane, pos + net.lane_stop_ahead[lane, pos]]   # its stop line ahead
            tr.lv_mv[lane, m] = net.line_mv[line, k]
            # in a pocket it leaves at the second box cell, as a left turn handed over from the taper
            tr.lv_merge[lane, m] = net.lane_len[lane] - 1 if pocket else net.mv_merge[net.lane_appr[lane, pos], k]

    # ----------------------------------------------------------------------------------
    def _make_queue_room(self, steps: int) -> None:
        tr = self.world.tr
        q_gen, q_cls, q_head = queue_room(tr.q_gen, tr.q_cls, tr.q_head, tr.q_count, steps)
        if q_gen is not tr.q_gen:
            self.world = self.world._replace(tr=tr._replace(q_gen=q_gen, q_cls=q_cls, q_head=q_head))

