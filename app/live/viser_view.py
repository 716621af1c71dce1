"""The viser view: the live session engine drawn in 3-D (started with the service).

``start_viser(settings, live)`` serves viser on ``settings.viser_host:viser_port`` (0 disables it),
on the dashboard's default live scenario (``static/live-defaults.json``, one file for both). The
static scene (roads, signal heads, bars, labels) is built at start, so a visitor sees the grid at
once; the first visitor (with ``SOCSIM_API_TOKEN`` set: the first who entered the token in their
own "Access" folder) starts a live session through the dashboard's :class:`LiveManager`; the
session ends when the last visitor leaves. Without the token a visitor starts and steers nothing
(their GUI changes are undone, and they are told why). Every camera frames the grid from above.
Each frame assigns to the handles inside ``server.atomic()``: vehicles (a point cloud by class),
a signal head per movement (boxes by state) and one bar per action (stage) on one shared scale, in the glyph of the
controller's family as on the dashboard (static/js/glyphs.js); GUI: scenario, run, legend, delay.
"""

from __future__ import annotations

import logging
import math
import threading
import time
from typing import Optional

import numpy as np

from app.deps import token_matches
from app.live import CommandError, Frame, LiveManager, LiveSession, SessionLimit
from app.live.viser_scene import (ASPECT, ELEVATION, FAMILY_TEXT, FOV, FREE_X, bar_values, box_mesh, default_scenario,
                                  family, head_states, held_text, movement_heads, nice_ceil, project)
from app.settings import Settings
from core.config import LIMITS, Scenario
from core.controllers import registry
from core.network import Network
from core.network.drawing import junction_centres

log = logging.getLogger("socsim.viser")

SCALE = 0.1                       # world units per cell
BAR_HEIGHT = 1.2                  # world units of the shared scale's top
CLASS_RGB = np.array([[37, 99, 235], [147, 51, 234]], np.uint8)                 # fast blue, slow violet
STATE_RGB = np.array([[22, 163, 74], [245, 158, 11], [220, 38, 38]], np.uint8)  # green, setup amber, red
BAR_RGB = np.array([[71, 85, 105], [21, 128, 61], [194, 65, 12]], np.uint8)    # other, chosen, chosen uncertain
SPEEDS = ("1", "5", "10", "30", "100", "max")


class ViserView:
    def __init__(self, settings: Settings, live: LiveManager, scenario: Optional[Scenario] = None):
        import viser

        self.live = live
        self.settings = settings
        self.scenario = scenario or default_scenario(settings)
        self.token_required = bool(settings.api_token)
        self.server = viser.ViserServer(host=settings.viser_host, port=settings.viser_port, verbose=False)
        self.session: Optional[LiveSession] = None
        self.token: Optional[int] = None
        self.authorized: set[int] = set()
        self._access: dict[int, tuple] = {}      # client id → its Access folder and token field
        self._lock = threading.Lock()
        self._last_draw = 0.0
        self._delay_t: list[float] = []
        self._delay: list[float] = []
        self._handles: dict = {}
        self._scale: dict[str, float] = {}
        self._since = 0
        self._controller = self.scenario.controller
        self._legend_key = None
        self._user_at = 0.0
        self.net = Network.for_scenario(self.scenario)
        xy = self.net.cell_xy.astype(np.float32) + 0.5
        self._extent = (float(xy[:, 0].max() * SCALE), float(xy[:, 1].max() * SCALE))
        self.camera_position, self.camera_look_at = self._camera_pose()
        self.server.initial_camera.fov = FOV
        self.server.initial_camera.position = self.camera_position
        self.server.initial_camera.look_at = self.camera_look_at
        self._build_gui()
        self._build_scene()
        self.server.on_client_connect(self._connect)
        self.server.on_client_disconnect(self._disconnect)

    # -- GUI, once ------------------------------------------------------------------------
    def _build_gui(self) -> None:
        gui = self.server.gui
        gui.main_panel.dock_right()        # beside the scene, not over it: the camera frames the grid in the rest
        sc = self.scenario
        q_max = LIMITS["q"][1]
        with gui.add_folder("Scenario"):
            self.gui_controller = gui.add_dropdown("controller", tuple(registry.names()), initial_value=sc.controller)
            self.gui_detection = gui.add_dropdown("detection", ("rvd", "vsn"), initial_value=sc.detection)
            self.gui_q = gui.add_slider("q (veh/h)", min=0, max=q_max, step=12, initial_value=sc.q)
            self.gui_f = gui.add_slider("f (slow share)", min=0.0, max=1.0, step=0.05, initial_value=sc.slow_fraction)
        with gui.add_folder("Run"):
            self.gui_pause = gui.add_button("Pause / resume")
            self.gui_step = gui.add_button("Step 1 s")
            self.gui_speed = gui.add_dropdown("speed (× real time)", SPEEDS, initial_value="10")
            self.gui_clock = gui.add_text("t (s)", initial_value="–", disabled=True)
            self.gui_held = gui.add_text("minimum green", initial_value="–", disabled=True,
                                         hint="intersections whose signal refuses any switch until second t "
                                              "(the agents decide nothing meanwhile)")
            self.gui_error = gui.add_text("message", initial_value="", disabled=True)
        with gui.add_folder("Legend"):
            self.gui_legend = gui.add_markdown(self._legend_text(family(sc.controller), 1.0))
        with gui.add_folder("Delay"):
            self.gui_plot = gui.add_uplot(
                data=(np.zeros(1), np.zeros(1)),
                series=({"label": "t (s)"}, {"label": "avg delay (s)", "stroke": "#2563eb", "width": 2}),
                title="average delay per vehicle", aspect=1.6, scales={"x": {"time": False}})
        value = lambda h: h.value  # noqa: E731
        self.gui_controller.on_update(lambda ev: self._gui(ev, {"cmd": "set", "controller": value(ev.target)}))
        self.gui_detection.on_update(lambda ev: self._gui(ev, {"cmd": "set", "detection": value(ev.target)}))
        self.gui_q.on_update(lambda ev: self._gui(ev, {"cmd": "set", "q": float(value(ev.target))}))
        self.gui_f.on_update(lambda ev: self._gui(ev, {"cmd": "set", "slow_fraction": round(float(value(ev.target)), 3)}))
        self.gui_pause.on_click(lambda ev: self._gui(ev, {"cmd": "resume" if self.session is not None
                                                          and self.session.paused else "pause"}))
        self.gui_step.on_click(lambda ev: self._gui(ev, {"cmd": "step", "n": 1}))
        self.gui_speed.on_update(lambda ev: self._gui(ev, {"cmd": "speed", "value": "max" if ev.target.value == "max"
                                                           else float(ev.target.value)}))

    def _legend_text(self, fam: str, scale: float) -> str:
        what, unit = FAMILY_TEXT[fam]
        stages = " · ".join(self.net.action_names)
        bars = (f"**Bars** beside each intersection, one per stage from west to east ({stages}): each stage's {what}; "
                f"height {BAR_HEIGHT:g} = **{scale:g} {unit}** (one scale for all); green: chosen"
                + (", orange: chosen but uncertain" if fam == "interval" else "") + ".") if fam != "none" else \
            "**Bars**: none — a fixed cycle decides nothing."
        return ("**Vehicles**: blue fast, violet slow.  \n**Signal heads**, one per movement beside each stop line "
                "(from the road outwards: left, straight, right): green, amber = setup time (all red), red.  \n" + bars)

    def allowed(self, event) -> bool:
        """A GUI event from a visitor who may steer (every visitor when no token is set). An event
        the server caused itself (``client`` None: a value synced from the session) is no command."""
        client = getattr(event, "client", None)
        if client is None:
            return False
        return not self.token_required or client.client_id in self.authorized

    def _gui(self, event, message: dict) -> None:
        if self.allowed(event):
            self._user_at = time.monotonic()
            self._command(message)
            return
        if getattr(event, "client", None) is None:
            return
        self._sync_controls()             # undo what a visitor without the token changed
        try:
            event.client.add_notification("Locked", "Enter the API token in the Access folder to steer the simulation.",
                                          auto_close_seconds=5.0, color="red")
        except Exception:   # the visitor left meanwhile
            pass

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

    def _sync_controls(self, run: Optional[dict] = None) -> None:
        """The controls show what runs (assigning fires their callbacks with no client: no command)."""
        session = self.session
        if run is not None and time.monotonic() - self._user_at < 1.5:
            return                        # a visitor is moving a control: the session catches up first
        if run is None:
            sc = session.runs[0].sim.scenario if session is not None and session.runs else self.scenario
            run = {"controller": sc.controller, "detection": sc.detection, "q": sc.q, "slow_fraction": sc.slow_fraction}
        for handle, key in ((self.gui_controller, "controller"), (self.gui_detection, "detection"),
                            (self.gui_q, "q"), (self.gui_f, "slow_fraction")):
            if handle.value != run[key]:
                handle.value = run[key]

    # -- clients and the session ------------------------------------------------------------
    def _connect(self, client) -> None:
        self._aim(client)
        if self.token_required:
            self._add_access(client)
            with self._lock:
                if self.session is not None and self.token is None and not self.session.ended.is_set():
                    self.token = self.session.subscribe(self._on_message)
            return
        self._ensure_session()

    def _add_access(self, client) -> None:
        """A visitor's own token field (SOCSIM_API_TOKEN is set)."""
        folder = client.gui.add_folder("Access", order=-1)
        with folder:
            client.gui.add_markdown("This service needs its **API token** to start or steer a simulation.")
            field = client.gui.add_text("API token", initial_value="")
            button = client.gui.add_button("Unlock")
        button.on_click(lambda _ev: self.unlock(client, field.value))
        self._access[client.client_id] = (folder, field)

    def unlock(self, client, token: str) -> bool:
        """Authorise ``client`` when ``token`` is the service's; then its session can start."""
        if not token_matches(self.settings, token):
            client.add_notification("Wrong token", "That is not this service's API token.", auto_close_seconds=5.0,
                                    color="red")
            return False
        self.authorized.add(client.client_id)
        access = self._access.pop(client.client_id, None)
        if access is not None:
            access[0].remove()
        self._ensure_session()
        return True

    def _ensure_session(self) -> None:
        with self._lock:
            if self.session is None or self.session.ended.is_set():
                scenario = self.scenario.replace(controller=self.gui_controller.value,
                                                 detection=self.gui_detection.value, q=float(self.gui_q.value),
                                                 slow_fraction=round(float(self.gui_f.value), 3))
                speed = self.gui_speed.value
                try:
                    self.session = self.live.create([scenario], speed=None if speed == "max" else float(speed))
                except SessionLimit as err:
                    self.gui_error.value = str(err)
                    self.session = None
                    return
                self._delay_t, self._delay = [], []
                self._since, self._controller, self._scale = 0, scenario.controller, {}
                self.token = None
            if self.token is None:
                self.token = self.session.subscribe(self._on_message)

    def _camera_pose(self) -> tuple[tuple[float, float, float], tuple[float, float, float]]:
        """From the south, ELEVATION above the ground (x east, y north in the scene), at the nearest
        distance that shows the whole grid left of the control panel on a 3 : 2 screen."""
        w, h = self._extent
        corners = np.array([[0, 0, 0], [w, 0, 0], [0, -h, 0], [w, -h, 0]], np.float64)
        back = np.array([0.0, -math.cos(ELEVATION), math.sin(ELEVATION)])
        t = math.tan(FOV / 2)
        look = np.array([w / 2, -h / 2, 0.0])
        for d in np.linspace(0.3, 4.0, 120) * max(w, h):
            for _ in range(4):     # centre the grid in the part of the screen the panel leaves free
                x, y = project(corners, look + d * back, look, FOV, ASPECT)
                look[0] += ((x.min() + x.max()) / 2 - sum(FREE_X) / 2) * d * t * ASPECT
            if FREE_X[0] <= x.min() and x.max() <= FREE_X[1] and -0.9 <= y.min() and y.max() <= 0.9:
                break
        return tuple(float(v) for v in look + d * back), tuple(float(v) for v in look)

    def _aim(self, client) -> None:
        """Aim one client's camera at the grid: every visitor, not only the one that started the session."""
        client.camera.fov = FOV
        client.camera.position = self.camera_position
        client.camera.look_at = self.camera_look_at   # after the position: a position update moves look_at along

    def _disconnect(self, client) -> None:
        self.authorized.discard(client.client_id)
        self._access.pop(client.client_id, None)
        with self._lock:
            if not self.server.get_clients() and self.session is not None and self.token is not None:
                self.session.unsubscribe(self.token)
                self.token = None

    def _on_message(self, message) -> None:
        if isinstance(message, dict):
            if message.get("type") == "end":
                with self._lock:
                    self.session, self.token = None, None
            elif message.get("type") == "status":   # the session waits for its kernels (app.live.session)
                self.gui_error.value = message.get("message", "") if message.get("state") == "compiling" else ""
            return
        if isinstance(message, Frame):
            now = time.monotonic()
            if now - self._last_draw < 0.08:   # at most ~12 scene updates a second
                return
            self._last_draw = now
            self._draw(message.data)

    # -- the static scene, once ----------------------------------------------------------------
    def _build_scene(self) -> None:
        net, arrays = self.net, self.net.arrays
        scene = self.server.scene
        scene.configure_environment_map(None)                 # plain lights: saturated, not washed-out colours
        scene.configure_default_lights(enabled=True, cast_shadow=False)
        xy = net.cell_xy.astype(np.float32) + 0.5
        self._xyz = np.column_stack([xy[:, 0] * SCALE, -xy[:, 1] * SCALE, np.full(len(xy), 0.05 * SCALE)]
                                    ).astype(np.float32)
        segments = []
        for lane in range(net.n_lanes):
            n = int(arrays.lane_len[lane])
            first, last = arrays.lane_cell[lane, 0], arrays.lane_cell[lane, n - 1]
            segments.append([self._xyz[first] * [1, 1, 0], self._xyz[last] * [1, 1, 0]])
        scene.add_line_segments("/roads", np.array(segments, np.float32), colors=(148, 163, 184), thickness=1.1 * SCALE)
        self._handles["vehicles"] = scene.add_point_cloud("/vehicles", np.array([[0, 0, -10]], np.float32),
                                                         colors=np.zeros((1, 3), np.uint8),
                                                         point_size=0.95 * SCALE, point_shape="square")
        # a signal head per movement (viser_scene.movement_heads), coloured by the current stage's stage_mv
        self._heads = movement_heads(net)
        self._stage_mv = np.asarray(arrays.stage_mv, bool)
        hxy = self._heads["xy"]
        pos = np.column_stack([hxy[:, 0] * SCALE, -hxy[:, 1] * SCALE, np.zeros(len(hxy))])
        verts, faces = box_mesh()
        n_heads = len(pos)
        self._handles["signals"] = scene.add_batched_meshes_simple(
            "/signals", verts, faces, batched_wxyzs=np.tile([1.0, 0, 0, 0], (n_heads, 1)).astype(np.float32),
            batched_positions=pos.astype(np.float32), batched_scales=np.tile([0.8 * SCALE, 0.8 * SCALE, 2.5 * SCALE],
                                                                             (n_heads, 1)).astype(np.float32),
            batched_colors=np.tile(STATE_RGB[2], (n_heads, 1)), lod="off", material="toon3", flat_shading=True,
            cast_shadow=False, receive_shadow=False)
        box = junction_centres(net) + 0.5   # the centre of the cells' squares (a cell is drawn from its corner)
        self._int_xyz = np.column_stack([box[:, 0] * SCALE, -box[:, 1] * SCALE, np.zeros(len(box))]).astype(np.float32)
        m = len(net.action_names)
        self._n_bars = net.n_intersections * m
        self._bar_w = 1.3 * SCALE
        self._bar_xy = np.zeros((net.n_intersections, m, 2), np.float32)
        for a in range(m):
            self._bar_xy[:, a, 0] = self._int_xyz[:, 0] + (3.5 + 2.2 * a) * SCALE
            self._bar_xy[:, a, 1] = self._int_xyz[:, 1] + 3.5 * SCALE
        self._handles["bars"] = scene.add_batched_meshes_simple(
            "/cost_bars", verts, faces, batched_wxyzs=np.tile([1.0, 0, 0, 0], (self._n_bars, 1)).astype(np.float32),
            batched_positions=self._hidden_positions(), batched_scales=np.full((self._n_bars, 3), 1e-4, np.float32),
            batched_colors=np.tile(BAR_RGB[0], (self._n_bars, 1)), lod="off", material="toon3", flat_shading=True,
            cast_shadow=False, receive_shadow=False)
        # the stages of the bars, in their order, once at the north-west intersection, and the scale beside it
        names = " · ".join(net.action_names)
        scene.add_label("/labels/actions", f"bars: {names}", position=(*self._bar_xy[0].mean(axis=0), 0.0),
                        anchor="top-center", font_screen_scale=0.75)
        self._handles["scale"] = scene.add_label("/labels/scale", "", position=(*self._bar_xy[0, -1] + [0.3, 0],
                                                 BAR_HEIGHT), anchor="center-left", font_screen_scale=0.75)

    def _hidden_positions(self) -> np.ndarray:
        pos = np.zeros((self._n_bars, 3), np.float32)
        pos[:, :2] = self._bar_xy.reshape(-1, 2)
        pos[:, 2] = -50.0
        return pos

    # -- one frame ---------------------------------------------------------------------------
    def bars(self, run: dict, t: int) -> tuple[np.ndarray, np.ndarray, np.ndarray, str, float]:
        """Positions, scales and colours of the cost bars for a run's decisions; its family and scale."""
        controller = run["controller"]
        if controller != self._controller:
            self._since, self._controller = t, controller       # older decisions are the old controller's
        fam = family(controller)
        n_int, m = self._bar_xy.shape[:2]
        lo, hi = run["dec_lo"].reshape(n_int, m).astype(np.float64), run["dec_hi"].reshape(n_int, m).astype(np.float64)
        v0, v1 = bar_values(fam, lo, hi)
        fresh = (run["dec_t"] >= max(self._since, 0))[:, None] & np.isfinite(v0) & np.isfinite(v1)
        top = float(np.max(np.abs(np.where(fresh, v1, 0.0)), initial=0.0))
        cur = self._scale.get(fam)
        want = nice_ceil(top)
        if cur is None or want > cur or want < cur / 4:
            self._scale[fam] = cur = want
        k = BAR_HEIGHT / cur
        z0 = np.clip(np.minimum(v0, v1) * k, -BAR_HEIGHT, BAR_HEIGHT)
        z1 = np.clip(np.maximum(v0, v1) * k, -BAR_HEIGHT, BAR_HEIGHT)
        height = np.maximum(z1 - z0, 0.03)
        show = fresh & (fam != "none")
        pos = self._hidden_positions().reshape(n_int, m, 3)
        pos[..., 2] = np.where(show, np.nan_to_num(z0), -50.0)
        scales = np.zeros((n_int, m, 3), np.float32)
        scales[..., 0] = scales[..., 1] = np.where(show, self._bar_w, 1e-4)
        scales[..., 2] = np.where(show, np.nan_to_num(height), 1e-4)
        chosen = run["dec_chosen"].astype(np.int64)
        mark = np.where(run["dec_certain"].astype(bool) | (fam != "interval"), 1, 2)
        idx = np.zeros((n_int, m), np.int64)
        idx[np.arange(n_int), chosen] = mark
        return pos.reshape(-1, 3), scales.reshape(-1, 3), BAR_RGB[idx].reshape(-1, 3), fam, cur

    def head_states(self, run: dict) -> np.ndarray:
        """Each signal head's row of STATE_RGB for a run now (0 green, 1 setup, 2 red)."""
        return head_states(self._stage_mv, self._heads, run["sig_action"], run["sig_setup"])

    def _draw(self, data: dict) -> None:
        if "vehicles" not in self._handles:
            return
        run = data["runs"][0]
        cells = run["veh_cell"]
        if len(cells):
            points, colors = self._xyz[cells], CLASS_RGB[run["veh_cls"].astype(np.int64)]
        else:   # an empty cloud is drawn as one point hidden below the ground
            points, colors = np.array([[0, 0, -10]], np.float32), np.zeros((1, 3), np.uint8)
        state = self.head_states(run)
        pos, scales, bar_rgb, fam, scale = self.bars(run, int(data["t"]))
        self._delay_t.append(float(data["t"]))
        self._delay.append(run["measures"]["avg_delay_s"] or 0.0)
        if len(self._delay_t) > 2000:
            self._delay_t.pop(0)
            self._delay.pop(0)
        with self.server.atomic():
            self._handles["vehicles"].points = points.astype(np.float32)
            self._handles["vehicles"].colors = colors
            self._handles["signals"].batched_colors = STATE_RGB[state]
            self._handles["bars"].batched_positions = pos.astype(np.float32)
            self._handles["bars"].batched_scales = scales.astype(np.float32)
            self._handles["bars"].batched_colors = bar_rgb
            if self._legend_key != (fam, scale):
                self._legend_key = (fam, scale)
                self.gui_legend.content = self._legend_text(fam, scale)
                unit = FAMILY_TEXT[fam][1]
                self._handles["scale"].text = f"bar top = {scale:g} {unit}" if fam != "none" else ""
            self.gui_held.value = held_text(run.get("sig_held_until"))
            self.gui_clock.value = f"{data['t']}{' (paused)' if data['paused'] else ''}" \
                                   f"{' (finished)' if data['finished'] else ''}"
            self.gui_plot.data = (np.array(self._delay_t), np.array(self._delay))
            self._sync_controls(run)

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
