"""The viser view: the live session engine drawn in 3-D (started with the service).

``start_viser(settings, live)`` serves viser on ``settings.viser_host:viser_port`` (0
disables it). When the first browser connects it starts a live session through the same
:class:`~app.live.manager.LiveManager` as the dashboard (so it counts against
``max_live_sessions``) and subscribes to its frames; when the last one leaves it
unsubscribes and the session ends like any other. Every visitor's camera is aimed at the grid
when it connects (and ``server.initial_camera`` is the same pose, for "Reset view").

The scene is built once per session (STYLE §9): roads as one line-segment handle, vehicles as
one batched point cloud coloured by class, signal heads as one batched box mesh coloured by
state, each intersection's cost intervals as vertical bars per action (one line-segment
handle; the chosen action green, amber when the choice was uncertain). Each frame only assigns
to those handles, inside ``server.atomic()``. GUI folders: scenario (controller, detection,
q, f), run (pause / resume, step, speed) and a uPlot chart of the average delay.
"""

from __future__ import annotations

import logging
import threading
import time
from typing import Optional

import numpy as np

from app.live import CommandError, Frame, LiveManager, LiveSession, SessionLimit
from app.settings import Settings
from core.config import Scenario
from core.controllers import registry
from core.network import Network

log = logging.getLogger("socsim.viser")

SCALE = 0.1                       # world units per cell
BAR_HEIGHT = 1.5                  # world units of the highest cost at an intersection
CLASS_RGB = np.array([[37, 99, 235], [217, 119, 6]], np.uint8)          # fast, slow
STATE_RGB = np.array([[22, 163, 74], [245, 158, 11], [220, 38, 38]], np.uint8)   # green, setup, red
BAR_RGB = {"other": (100, 116, 139), "chosen": (22, 163, 74), "uncertain": (245, 158, 11)}
SPEEDS = ("1", "5", "10", "30", "100", "max")


def _box_mesh(size: float):
    h = size / 2
    v = np.array([[x, y, z] for x in (-h, h) for y in (-h, h) for z in (0, 2 * h)], np.float32)
    f = np.array([[0, 1, 3], [0, 3, 2], [4, 6, 7], [4, 7, 5], [0, 4, 5], [0, 5, 1], [2, 3, 7], [2, 7, 6],
                  [0, 2, 6], [0, 6, 4], [1, 5, 7], [1, 7, 3]], np.uint32)
    return v, f


class ViserView:
    def __init__(self, settings: Settings, live: LiveManager, scenario: Optional[Scenario] = None):
        import viser

        self.live = live
        self.scenario = scenario or Scenario(grid=(4, 4), controller="soc2m", detection="vsn",
                                             duration_s=min(10800, settings.max_duration_s))
        self.server = viser.ViserServer(host=settings.viser_host, port=settings.viser_port, verbose=False)
        self.session: Optional[LiveSession] = None
        self.token: Optional[int] = None
        self._lock = threading.Lock()
        self._last_draw = 0.0
        self._delay_t: list[float] = []
        self._delay: list[float] = []
        self._handles: dict = {}
        # the grid's extent is known before any session: every visitor's camera is aimed at it on
        # connect, and new clients (and "Reset view") start from it
        net = Network.grid(*self.scenario.grid, self.scenario.link_cells)
        xy = net.cell_xy.astype(np.float32) + 0.5
        self._extent = (float(xy[:, 0].max() * SCALE), float(xy[:, 1].max() * SCALE))
        self.camera_position, self.camera_look_at = self._camera_pose()
        self.server.initial_camera.position = self.camera_position
        self.server.initial_camera.look_at = self.camera_look_at
        self._build_gui()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    # -- GUI, once ------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        sc = self.scenario
        with gui.add_folder("Scenario"):
            self.gui_controller = gui.add_dropdown("controller", tuple(registry.names()), initial_value=sc.controller)
            self.gui_detection = gui.add_dropdown("detection", ("rvd", "vsn"), initial_value=sc.detection)
            self.gui_q = gui.add_slider("q (veh/h)", min=0, max=1800, step=36, initial_value=sc.q)
            self.gui_f = gui.add_slider("f (slow share)", min=0.0, max=1.0, step=0.1, initial_value=sc.slow_fraction)
        with gui.add_folder("Run"):
            self.gui_pause = gui.add_button("Pause / resume")
            self.gui_step = gui.add_button("Step 1 s")
            self.gui_speed = gui.add_dropdown("speed (× real time)", SPEEDS, initial_value="10")
            self.gui_clock = gui.add_text("t (s)", initial_value="–", disabled=True)
            self.gui_error = gui.add_text("message", initial_value="", disabled=True)
        with gui.add_folder("Delay"):
            self.gui_plot = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=({"label": "t (s)"}, {"label": "avg delay (s)", "stroke": "#2563eb", "width": 2}),
                title="average delay per vehicle", aspect=1.6, scales={"x": {"time": False}})

        self.gui_controller.on_update(lambda _: self._command({"cmd": "set", "controller": self.gui_controller.value}))
        self.gui_detection.on_update(lambda _: self._command({"cmd": "set", "detection": self.gui_detection.value}))
        self.gui_q.on_update(lambda _: self._command({"cmd": "set", "q": float(self.gui_q.value)}))
        self.gui_f.on_update(lambda _: self._command({"cmd": "set", "slow_fraction": round(float(self.gui_f.value), 3)}))
        self.gui_pause.on_click(lambda _: self._command(
            {"cmd": "resume" if self.session is not None and self.session.paused else "pause"}))
        self.gui_step.on_click(lambda _: self._command({"cmd": "step", "n": 1}))
        self.gui_speed.on_update(lambda _: self._command(
            {"cmd": "speed", "value": "max" if self.gui_speed.value == "max" else float(self.gui_speed.value)}))

    def _command(self, message: dict) -> None:
        session = self.session
        if session is None:
            return
        try:
            session.command(message, reply=self._reply)
        except CommandError as err:
            self.gui_error.value = err.msg

    def _reply(self, message) -> None:
        if isinstance(message, dict) and message.get("type") == "error":
            self.gui_error.value = message["msg"]
        elif isinstance(message, dict) and message.get("type") == "ack":
            self.gui_error.value = ""

    # -- clients and the session ------------------------------------------------------------
    def _connect(self, client) -> None:
        self._aim(client)
        with self._lock:
            if self.session is None or self.session.ended.is_set():
                scenario = self.scenario.replace(controller=self.gui_controller.value,
                                                 detection=self.gui_detection.value, q=float(self.gui_q.value),
                                                 slow_fraction=round(float(self.gui_f.value), 3))
                try:
                    self.session = self.live.create([scenario], speed=10.0)
                except SessionLimit as err:
                    self.gui_error.value = str(err)
                    self.session = None
                    return
                self._delay_t, self._delay = [], []
                self.token = None
            if self.token is None:
                self.token = self.session.subscribe(self._on_message)

    def _camera_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """Above the grid's south edge, looking at its centre (x east, y north in the scene)."""
        w, h = self._extent
        return (w / 2, -h * 1.1, h * 0.9), (w / 2, -h / 2, 0.0)

    def _aim(self, client) -> None:
        """Aim one client's camera at the grid: every visitor, not only the one that started the session."""
        position, look_at = self.camera_position, self.camera_look_at
        client.camera.position = position
        client.camera.look_at = look_at   # after the position: a position update moves look_at along

    def _disconnect(self, _client) -> None:
        with self._lock:
            if not self.server.get_clients() and self.session is not None and self.token is not None:
                self.session.unsubscribe(self.token)
                self.token = None

    def _on_message(self, message) -> None:
        if isinstance(message, dict):
            if message.get("type") == "hello":
                self._build_scene(message)
            elif message.get("type") == "end":
                with self._lock:
                    self.session, self.token = None, None
            return
        if isinstance(message, Frame):
            now = time.monotonic()
            if now - self._last_draw < 0.08:   # at most ~12 scene updates a second
                return
            self._last_draw = now
            self._draw(message.data)

    # -- scene, once per session ------------------------------------------------------------
    def _build_scene(self, hello: dict) -> None:
        session = self.session
        if session is None or not session.runs:
            return
        net = session.runs[0].sim.network
        arrays = net.arrays
        xy = net.cell_xy.astype(np.float32) + 0.5
        self._xyz = np.column_stack([xy[:, 0] * SCALE, -xy[:, 1] * SCALE, np.full(len(xy), 0.05 * SCALE)]
                                    ).astype(np.float32)
        scene = self.server.scene
        segments = []
        for lane in range(net.n_lanes):
            n = int(arrays.lane_len[lane])
            first, last = arrays.lane_cell[lane, 0], arrays.lane_cell[lane, n - 1]
            segments.append([self._xyz[first] * [1, 1, 0], self._xyz[last] * [1, 1, 0]])
        segments = np.array(segments, np.float32)
        scene.add_line_segments("/roads", segments, colors=(180, 180, 180), thickness=1.2 * SCALE)
        self._handles["vehicles"] = scene.add_point_cloud("/vehicles", np.zeros((1, 3), np.float32),
                                                         colors=np.zeros((1, 3), np.uint8),
                                                         point_size=0.9 * SCALE, point_shape="square")
        appr_cell = arrays.lane_cell[arrays.appr_lane, arrays.appr_stop - 1]
        self._appr_axis = arrays.appr_axis.astype(np.int64)
        pos = self._xyz[appr_cell].copy()
        pos[:, 2] = 0.0
        verts, faces = _box_mesh(1.4 * SCALE)
        n_appr = len(appr_cell)
        self._handles["signals"] = scene.add_batched_meshes_simple(
            "/signals", verts, faces, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n_appr, 1)).astype(np.float32),
            batched_positions=pos.astype(np.float32), batched_colors=np.tile(STATE_RGB[2], (n_appr, 1)), lod="off")
        centres = np.array(hello["int_xy"], np.float32)
        self._int_xyz = np.column_stack([centres[:, 0] * SCALE, -centres[:, 1] * SCALE, np.zeros(len(centres))])
        n_bars = len(centres) * len(hello["actions"])
        self._handles["bars"] = scene.add_line_segments(
            "/cost_intervals", np.zeros((n_bars, 2, 3), np.float32), colors=(100, 116, 139), thickness=2.5 * SCALE)

    def _draw(self, data: dict) -> None:
        if "vehicles" not in self._handles:
            return
        run = data["runs"][0]
        cells = run["veh_cell"]
        if len(cells):
            points, colors = self._xyz[cells], CLASS_RGB[run["veh_cls"].astype(np.int64)]
        else:   # an empty cloud is drawn as one point hidden below the ground
            points, colors = np.array([[0, 0, -10]], np.float32), np.zeros((1, 3), np.uint8)
        i_of = np.arange(len(self._appr_axis)) // 4
        setup = run["sig_setup"][i_of] > 0
        green = run["sig_action"][i_of] == self._appr_axis
        state = np.where(setup, 1, np.where(green, 0, 2))
        n_int = len(self._int_xyz)
        lo, hi = run["dec_lo"].reshape(n_int, -1), run["dec_hi"].reshape(n_int, -1)
        m = lo.shape[1]
        top = np.nanmax(np.where(np.isfinite(hi), hi, 0.0), axis=1, initial=0.0)
        scale = np.where(top > 0, BAR_HEIGHT / np.maximum(top, 1e-9), 0.0)
        seg = np.zeros((n_int, m, 2, 3), np.float32)
        for a in range(m):
            seg[:, a, :, 0] = self._int_xyz[:, 0, None] + (3 + 1.5 * a) * SCALE
            seg[:, a, :, 1] = self._int_xyz[:, 1, None] + 3 * SCALE
            seg[:, a, 0, 2] = np.nan_to_num(lo[:, a] * scale)
            seg[:, a, 1, 2] = np.nan_to_num(hi[:, a] * scale) + 0.02
        chosen = run["dec_chosen"].astype(np.int64)
        certain = run["dec_certain"].astype(bool)
        col = np.tile(np.array(BAR_RGB["other"], np.uint8), (n_int, m, 2, 1))
        mark = np.where(certain, 0, 1)
        rgb = np.array([BAR_RGB["chosen"], BAR_RGB["uncertain"]], np.uint8)[mark]
        col[np.arange(n_int), chosen] = rgb[:, None, :]
        col[run["dec_t"] < 0] = 0
        self._delay_t.append(float(data["t"]))
        self._delay.append(run["measures"]["avg_delay_s"] or 0.0)
        if len(self._delay_t) > 2000:
            self._delay_t.pop(0)
            self._delay.pop(0)
        with self.server.atomic():
            self._handles["vehicles"].points = points.astype(np.float32)
            self._handles["vehicles"].colors = colors
            self._handles["signals"].batched_colors = STATE_RGB[state]
            self._handles["bars"].points = seg.reshape(m * n_int, 2, 3)
            self._handles["bars"].colors = col.reshape(m * n_int, 2, 3)
            self.gui_clock.value = f"{data['t']}{' (paused)' if data['paused'] else ''}"
            self.gui_plot.data = (np.array(self._delay_t), np.array(self._delay))

    def stop(self) -> None:
        session = self.session
        if session is not None and self.token is not None:
            session.unsubscribe(self.token)
        self.server.stop()


def start_viser(settings: Settings, live: LiveManager) -> Optional[ViserView]:
    """The viser view on the settings' host and port; ``None`` (logged) if it cannot start."""
    try:
        view = ViserView(settings, live)
    except Exception as err:   # the REST service runs on without its 3-D view
        log.error("viser view not started on %s:%s: %s", settings.viser_host, settings.viser_port, err)
        return None
    log.info("viser view on http://%s:%d", settings.viser_host, settings.viser_port)
    return view
