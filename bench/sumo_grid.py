"""Run Eclipse SUMO on the socsim benchmark grid, for side-by-side timing.

Scenario mapping (socsim -> SUMO)
---------------------------------
* Network: an R x C grid of signalised intersections, two-way streets with one lane
  per direction and ``link_m`` (300 m) between consecutive intersections, built by
  ``netgenerate --grid``. ``--grid.attach-length`` adds, at every boundary street, a
  300 m link from a fringe node to the first intersection (and back), so each
  boundary street has an entry and an exit link. Turnarounds are disabled.
* Signals: only the R*C inner junctions get a traffic light (``--tls.set`` with
  their ids); the 2*(R+C) fringe nodes stay unsignalised dead ends. The lights
  use SUMO's own actuated controller (``--tls.default-type actuated``) with the
  programs netgenerate builds. The net is checked to hold exactly R*C
  ``tlLogic`` elements.
* Routes: no turning. For every fringe node, the route follows the street
  straight across the grid to the opposite fringe node: the net XML is walked,
  taking at each junction the outgoing edge whose direction matches the incoming
  edge's. Each route is checked to be connected, to run along one street and to
  have the right number of edges.
* Demand: at each of the 2*(R+C) entries, Bernoulli arrivals once per second with
  probability q/3600 (a SUMO ``<flow probability=...>``) for the whole run. Each
  vehicle draws its type from a ``vTypeDistribution``: with probability 1 - f a
  car of maxSpeed 15 m/s (2 cells of 7.5 m per second), with probability f a slow
  one of maxSpeed 9 m/s and sigma 0.8. Both are Krauss cars of length 5 m plus a
  2.5 m minGap (7.5 m, one cell) with speedFactor 1, so they drive at their own
  maxSpeed on 15 m/s streets; the fast type keeps the default sigma (0.5).
  Vehicles enter at the highest safe speed (``departSpeed="max"``).
* Time: step length 1 s, ``duration_s`` simulated seconds, one random seed.

Statistics come from SUMO's ``--statistic-output`` XML: vehicles loaded, inserted,
still running or waiting at the end, teleports, and for arrived vehicles the
count and mean ``timeLoss`` (delay against free-flow travel). ``wall_s`` is the
wall-clock time of the ``sumo`` subprocess alone (network loading included).

Run ``python bench/sumo_grid.py`` to print ``bench_sumo()`` with the defaults as JSON.
"""

from __future__ import annotations

import json
import math
import os
import shutil
import subprocess
import sys
import tempfile
import time
import xml.etree.ElementTree as ET
from pathlib import Path

NET_FILE = "net.net.xml"
ROUTE_FILE = "routes.rou.xml"
CONFIG_FILE = "run.sumocfg"
STATS_FILE = "statistics.xml"

CELL_M = 7.5  # socsim cell length: one vehicle length including its gap
FAST_SPEED_M_S = 15.0  # 2 cells per second
SLOW_SPEED_M_S = 9.0
SLOW_SIGMA = 0.8


# --------------------------------------------------------------------- binaries


def _sumo_home_candidates() -> list[Path]:
    """SUMO installation folders that may hold native binaries in their ``bin/``."""
    homes = []
    if os.environ.get("SUMO_HOME"):
        homes.append(Path(os.environ["SUMO_HOME"]))
    try:
        import sumo  # the eclipse-sumo wheel; its bin/ holds the native binaries
    except ImportError:
        pass
    else:
        homes.append(Path(sumo.SUMO_HOME))
    return homes


def _find_binary(name: str) -> Path | None:
    """Locate a SUMO executable.

    Native binaries under ``$SUMO_HOME/bin`` or the eclipse-sumo wheel come first:
    the wheel's console scripts (``.venv/bin/sumo``) are Python wrappers whose
    interpreter start-up would be counted in the timing. Then the folder of
    ``sys.executable`` (a venv's bin) and ``PATH``.
    """
    for home in _sumo_home_candidates():
        candidate = home / "bin" / name
        if candidate.is_file() and os.access(candidate, os.X_OK):
            return candidate
    found = shutil.which(name, path=str(Path(sys.executable).parent)) or shutil.which(name)
    return Path(found) if found else None


def _require_binary(name: str) -> Path:
    path = _find_binary(name)
    if path is None:
        raise RuntimeError(
            f"SUMO binary {name!r} not found (looked in $SUMO_HOME/bin, the eclipse-sumo "
            "package, next to sys.executable and on PATH); install it with "
            "`pip install eclipse-sumo`"
        )
    return path


def sumo_available() -> bool:
    """True if both ``sumo`` and ``netgenerate`` can be found."""
    return _find_binary("sumo") is not None and _find_binary("netgenerate") is not None


def _run_tool(binary: Path, args: list[str], cwd: Path) -> subprocess.CompletedProcess:
    """Run a SUMO tool, raising with its output if it fails."""
    env = dict(os.environ)
    env.setdefault("SUMO_HOME", str(binary.resolve().parent.parent))
    proc = subprocess.run(
        [str(binary), *args], cwd=cwd, env=env, capture_output=True, text=True
    )
    if proc.returncode != 0:
        raise RuntimeError(
            f"{binary.name} failed with exit status {proc.returncode}:\n"
            f"{proc.stdout}\n{proc.stderr}"
        )
    return proc


def _sumo_version(sumo_bin: Path) -> str:
    first_line = _run_tool(sumo_bin, ["--version"], Path.cwd()).stdout.splitlines()[0]
    return first_line.removeprefix("Eclipse SUMO sumo").strip()


# ---------------------------------------------------------------------- network


def _netgenerate(netgenerate: Path, workdir: Path, rows: int, cols: int, link_m: float,
                 tls_nodes: list[str], turn_lanes: bool = False) -> Path:
    """Generate the grid net, signalising ``tls_nodes`` only (with ``turn_lanes``, a left-turn
    lane before every junction, netgenerate's ``--turn-lanes 1``); returns the net path."""
    args = [
        "--grid",
        "--grid.x-number", str(cols),
        "--grid.y-number", str(rows),
        "--grid.length", str(link_m),
        "--grid.attach-length", str(link_m),
        "--default.lanenumber", "1",
        "--default.speed", str(FAST_SPEED_M_S),
        "--no-turnarounds", "true",
        "--tls.default-type", "actuated",
        "--output-file", NET_FILE,
    ]
    if tls_nodes:
        args += ["--tls.set", ",".join(tls_nodes)]
    if turn_lanes:
        args += ["--turn-lanes", "1"]
    _run_tool(netgenerate, args, workdir)
    return workdir / NET_FILE


def _inner_junctions(net_root: ET.Element) -> list[str]:
    """Ids of the grid intersections: every real junction that is not a dead end."""
    return sorted(
        j.get("id")
        for j in net_root.iter("junction")
        if j.get("type") not in ("internal", "dead_end")
    )


def _check_traffic_lights(net_root: ET.Element, rows: int, cols: int, inner: set | None = None) -> int:
    """Assert the net has one traffic light per intersection (``inner``: their ids, by default
    every junction that is not a dead end) and none at the fringe."""
    tls_ids = {t.get("id") for t in net_root.iter("tlLogic")}
    inner = set(_inner_junctions(net_root)) if inner is None else inner
    fringe_tls = [
        j.get("id")
        for j in net_root.iter("junction")
        if j.get("type") == "dead_end" and j.get("id") in tls_ids
    ]
    if len(tls_ids) != rows * cols or tls_ids != inner or fringe_tls:
        raise RuntimeError(
            f"expected {rows * cols} traffic lights at the {rows}x{cols} intersections, "
            f"the net has {len(tls_ids)} (at fringe nodes: {fringe_tls})"
        )
    return len(tls_ids)


def _straight_routes(net_root: ET.Element, rows: int, cols: int) -> dict[str, list[str]]:
    """Walk the net: one straight route per fringe node, named after that node.

    From a dead-end node's outgoing edge, keep taking at each junction the outgoing
    edge whose direction vector matches the current one, until a dead end is reached.
    Each route is checked to be connected (a ``<connection>`` joins each edge pair),
    to keep one x or one y coordinate, and to cross the whole grid.
    """
    pos = {
        j.get("id"): (float(j.get("x")), float(j.get("y")))
        for j in net_root.iter("junction")
        if j.get("type") != "internal"
    }
    dead_ends = {j.get("id") for j in net_root.iter("junction") if j.get("type") == "dead_end"}
    edges = {
        e.get("id"): (e.get("from"), e.get("to"))
        for e in net_root.iter("edge")
        if e.get("function") != "internal"
    }
    outgoing: dict[str, list[str]] = {}
    for edge_id, (src, _) in edges.items():
        outgoing.setdefault(src, []).append(edge_id)
    connections = {(c.get("from"), c.get("to")) for c in net_root.iter("connection")}

    def direction(edge_id: str) -> tuple[float, float]:
        (x0, y0), (x1, y1) = (pos[n] for n in edges[edge_id])
        norm = math.hypot(x1 - x0, y1 - y0)
        return (x1 - x0) / norm, (y1 - y0) / norm

    routes = {}
    for entry in sorted(dead_ends & outgoing.keys()):
        route = list(outgoing[entry])
        if len(route) != 1:
            raise RuntimeError(f"fringe node {entry} has {len(route)} outgoing edges")
        while edges[route[-1]][1] not in dead_ends:
            dx, dy = direction(route[-1])
            node = edges[route[-1]][1]
            best = max(outgoing[node], key=lambda e: dx * direction(e)[0] + dy * direction(e)[1])
            bx, by = direction(best)
            if dx * bx + dy * by < 0.999:
                raise RuntimeError(f"no straight continuation of {route[-1]} at {node}")
            if (route[-1], best) not in connections:
                raise RuntimeError(f"edges {route[-1]} -> {best} are not connected")
            route.append(best)
        nodes = [edges[route[0]][0]] + [edges[e][1] for e in route]
        along_x = len({pos[n][1] for n in nodes}) == 1  # horizontal street: same y
        along_y = len({pos[n][0] for n in nodes}) == 1
        expected = cols + 1 if along_x else rows + 1
        if not (along_x or along_y) or len(route) != expected:
            raise RuntimeError(f"route from {entry} is not one straight street: {route}")
        routes[entry] = route
    if len(routes) != 2 * (rows + cols):
        raise RuntimeError(f"expected {2 * (rows + cols)} entries, found {len(routes)}")
    return routes


def _entry_edges(net_root: ET.Element) -> dict[str, str]:
    """The one edge leaving each fringe (dead-end) node."""
    dead_ends = {j.get("id") for j in net_root.iter("junction") if j.get("type") == "dead_end"}
    return {e.get("from"): e.get("id") for e in net_root.iter("edge")
            if e.get("function") != "internal" and e.get("from") in dead_ends}


# ----------------------------------------------------------------------- demand


def _write_routes(path: Path, routes: dict[str, list[str]], q_veh_h: float,
                  slow_fraction: float, duration_s: int) -> None:
    """Vehicle types and one Bernoulli flow (probability q/3600 per second) per entry."""
    probability = q_veh_h / 3600.0
    if not 0.0 < probability <= 1.0:
        raise ValueError(f"q_veh_h must be in (0, 3600], got {q_veh_h}")
    if not 0.0 <= slow_fraction <= 1.0:
        raise ValueError(f"slow_fraction must be in [0, 1], got {slow_fraction}")
    common = {"length": "5", "minGap": "2.5", "speedFactor": "1", "carFollowModel": "Krauss"}
    types = [
        ("fast", 1.0 - slow_fraction, {"maxSpeed": str(FAST_SPEED_M_S)}),
        ("slow", slow_fraction, {"maxSpeed": str(SLOW_SPEED_M_S), "sigma": str(SLOW_SIGMA)}),
    ]
    root = ET.Element("routes")
    mix = ET.SubElement(root, "vTypeDistribution", id="mix")
    for type_id, share, attrs in types:
        if share > 0.0:
            ET.SubElement(mix, "vType", id=type_id, probability=repr(share), **common, **attrs)
    for entry, route in routes.items():
        ET.SubElement(root, "route", id=f"r_{entry}", edges=" ".join(route))
    for entry in routes:
        ET.SubElement(
            root, "flow", id=f"f_{entry}", type="mix", route=f"r_{entry}",
            begin="0", end=str(duration_s), probability=repr(probability),
            departSpeed="max",
        )
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


FLOW_FILE = "flows.xml"


def _turning_routes(workdir: Path, routes: dict[str, list[str]], q_veh_h: float, slow_fraction: float,
                    duration_s: int, turn_left: float, turn_right: float, seed: int) -> None:
    """Routes with turns: the same flows from each entry edge, routed per vehicle by SUMO's
    ``jtrrouter`` with the turning shares at every junction (right, straight, left) until the
    vehicle leaves the grid: socsim's per-vehicle route draws, SUMO's way."""
    _write_routes(workdir / FLOW_FILE, routes, q_veh_h, slow_fraction, duration_s)
    tree = ET.parse(workdir / FLOW_FILE)
    root = tree.getroot()
    for route in list(root.iter("route")):
        root.remove(route)
    for flow in root.iter("flow"):
        entry = flow.attrib.pop("route")[2:]
        flow.set("from", routes[entry][0])
    tree.write(workdir / FLOW_FILE, encoding="utf-8", xml_declaration=True)
    shares = [100 * turn_right, 100 * (1 - turn_left - turn_right), 100 * turn_left]
    _run_tool(_require_binary("jtrrouter"), [
        "--net-file", NET_FILE, "--route-files", FLOW_FILE, "--output-file", ROUTE_FILE,
        "--turn-defaults", ",".join(f"{x:g}" for x in shares), "--accept-all-destinations", "true",
        "--seed", str(seed), "--no-warnings", "true", "--ignore-errors", "true",
    ], workdir)


def _write_config(path: Path, duration_s: int, seed: int) -> None:
    root = ET.Element("configuration")
    ET.SubElement(root, "input")
    ET.SubElement(root[0], "net-file", value=NET_FILE)
    ET.SubElement(root[0], "route-files", value=ROUTE_FILE)
    time_el = ET.SubElement(root, "time")
    ET.SubElement(time_el, "begin", value="0")
    ET.SubElement(time_el, "end", value=str(duration_s))
    ET.SubElement(time_el, "step-length", value="1")
    ET.SubElement(ET.SubElement(root, "random_number"), "seed", value=str(seed))
    ET.indent(root)
    ET.ElementTree(root).write(path, encoding="utf-8", xml_declaration=True)


# ------------------------------------------------------------------------ API


def build_scenario(workdir: Path, rows: int = 4, cols: int = 4, link_m: float = 300.0,
                   q_veh_h: float = 540.0, slow_fraction: float = 0.2,
                   duration_s: int = 10800, seed: int = 1, turn_left: float = 0.0,
                   turn_right: float = 0.0) -> dict:
    """Write ``net.net.xml``, ``routes.rou.xml`` and ``run.sumocfg`` into ``workdir``.

    With turning shares, the net has left-turn lanes and the routes turn
    (:func:`_turning_routes`). Returns the three paths plus the traffic-light and entry counts.
    """
    turning = turn_left > 0 or turn_right > 0
    workdir = Path(workdir)
    workdir.mkdir(parents=True, exist_ok=True)
    netgenerate = _require_binary("netgenerate")
    # First pass without lights just to learn the ids netgenerate gives the
    # intersections; the second pass signalises exactly those.
    plain = ET.parse(_netgenerate(netgenerate, workdir, rows, cols, link_m, [])).getroot()
    inner = _inner_junctions(plain)
    net_path = _netgenerate(netgenerate, workdir, rows, cols, link_m, inner, turn_lanes=turning)
    net_root = ET.parse(net_path).getroot()
    traffic_lights = _check_traffic_lights(net_root, rows, cols, set(inner))
    if turning:  # the turn lanes split every link before its junction: only the entry edges matter
        routes = {entry: [edge] for entry, edge in _entry_edges(net_root).items()}
        if len(routes) != 2 * (rows + cols):
            raise RuntimeError(f"expected {2 * (rows + cols)} entries, found {len(routes)}")
        _turning_routes(workdir, routes, q_veh_h, slow_fraction, duration_s, turn_left, turn_right, seed)
    else:
        routes = _straight_routes(net_root, rows, cols)
        _write_routes(workdir / ROUTE_FILE, routes, q_veh_h, slow_fraction, duration_s)
    _write_config(workdir / CONFIG_FILE, duration_s, seed)
    return {
        "net": workdir / NET_FILE,
        "routes": workdir / ROUTE_FILE,
        "config": workdir / CONFIG_FILE,
        "traffic_lights": traffic_lights,
        "entries": len(routes),
    }


def run_sumo(workdir: Path, duration_s: int = 10800, seed: int = 1) -> dict:
    """Run ``sumo`` on the scenario in ``workdir`` and return timing and statistics.

    ``wall_s`` covers the subprocess alone. ``avg_time_loss_s`` is the mean
    ``timeLoss`` of the vehicles that arrived.
    """
    workdir = Path(workdir)
    sumo_bin = _require_binary("sumo")
    args = [
        "--configuration-file", CONFIG_FILE,
        "--end", str(duration_s),
        "--seed", str(seed),
        "--statistic-output", STATS_FILE,
        "--duration-log.statistics", "true",
        "--no-step-log", "true",
        "--no-warnings", "true",
    ]
    start = time.perf_counter()
    _run_tool(sumo_bin, args, workdir)
    wall_s = time.perf_counter() - start

    stats = ET.parse(workdir / STATS_FILE).getroot()
    vehicles = stats.find("vehicles")
    trips = stats.find("vehicleTripStatistics")
    teleports = stats.find("teleports")
    net_root = ET.parse(workdir / NET_FILE).getroot()
    return {
        "wall_s": wall_s,
        "vehicles_loaded": int(vehicles.get("loaded")),
        "vehicles_inserted": int(vehicles.get("inserted")),
        "vehicles_arrived": int(trips.get("count")),
        "vehicles_running_at_end": int(vehicles.get("running")),
        "vehicles_waiting_at_end": int(vehicles.get("waiting")),
        "teleports": int(teleports.get("total")),
        "avg_time_loss_s": float(trips.get("timeLoss")),
        "avg_trip_duration_s": float(trips.get("duration")),
        "avg_depart_delay_s": float(trips.get("departDelay")),
        "sumo_version": _sumo_version(sumo_bin),
        "traffic_lights": sum(1 for _ in net_root.iter("tlLogic")),
    }


def bench_sumo(rows: int = 4, cols: int = 4, q_veh_h: float = 540.0,
               slow_fraction: float = 0.2, duration_s: int = 10800, seed: int = 1,
               repeats: int = 1, turn_left: float = 0.0, turn_right: float = 0.0) -> dict:
    """Build the scenario in a temporary folder and run it ``repeats`` times.

    Returns the statistics of the fastest run (all runs share the seed, so they
    simulate the same traffic), with ``wall_s`` its time and ``walls_s`` all times.
    """
    with tempfile.TemporaryDirectory(prefix="sumo_grid_") as tmp:
        workdir = Path(tmp)
        build_scenario(workdir, rows, cols, q_veh_h=q_veh_h, slow_fraction=slow_fraction,
                       duration_s=duration_s, seed=seed, turn_left=turn_left, turn_right=turn_right)
        runs = [run_sumo(workdir, duration_s, seed) for _ in range(max(1, repeats))]
    best = min(runs, key=lambda r: r["wall_s"])
    return {
        **best,
        "walls_s": [r["wall_s"] for r in runs],
        "rows": rows,
        "cols": cols,
        "q_veh_h": q_veh_h,
        "slow_fraction": slow_fraction,
        "duration_s": duration_s,
        "seed": seed,
        "turn_left": turn_left,
        "turn_right": turn_right,
        "repeats": len(runs),
    }


def reference_wall_s() -> float | None:
    """R, the reference of the start-up benchmarks: the wall time of SUMO's 3 h run of the 4 x 4
    bench grid (actuated, q = 540, f = 0.2, seed 1); None where SUMO is not installed."""
    if not sumo_available():
        return None
    return float(bench_sumo(rows=4, cols=4, q_veh_h=540.0, slow_fraction=0.2, duration_s=10800, seed=1)["wall_s"])


if __name__ == "__main__":
    print(json.dumps(bench_sumo(), indent=2))
