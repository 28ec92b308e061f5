"""The trial in a web page (viser): robot meshes, workpiece and peg, x0 vs TCP, wrench arrows, stiffness
ellipsoids, the sequencer state, a time slider over every sample seen so far.

:class:`TrialView` draws :class:`~eda_ros.visual.scene.SceneSample` s; it never runs in the control loop:
a live trial appends samples to a list (:class:`~eda_ros.visual.sampler.TrialSampler`) and
:meth:`TrialView.follow` shows the newest from its own thread at ``refresh_hz`` of wall time.
"""

from __future__ import annotations

import bisect
import contextlib
import sys
import threading
import time
from collections.abc import Sequence
from typing import Any

import numpy as np
from numpy.typing import NDArray

from eda_ros.core import so3
from eda_ros.core.robot_model import RobotModel, default_urdf_path
from eda_ros.visual.fixture import displaced_fixture
from eda_ros.visual.scene import (
    FORCE_SCALE,
    ROTATIONAL_STIFFNESS_SCALE,
    TRANSLATIONAL_STIFFNESS_SCALE,
    SceneSample,
    arrow,
    link_poses,
    load_obj,
    prism_mesh,
    stiffness_ellipsoids,
    urdf_visuals,
)
from sim_bridge.workpieces import Workpiece

DEFAULT_PORT = 8080
# A live page shows at most REFRESH_HZ samples per second of wall time, and its draws (~3 ms of CPU each,
# in the trial's process; sending them costs about as much again in viser's thread) take at most CPU_SHARE
# of the process's CPU time: on a busy machine, where the
# trial gets less CPU, the page draws less often instead of slowing the trial. Replay draws at REPLAY_HZ.
REFRESH_HZ = 10.0
CPU_SHARE = 0.02
REPLAY_HZ = 25.0
PEG_RGB = (217, 166, 51)
FIXTURE_RGB = (150, 150, 158)
TABLE_RGB = (140, 115, 90)
X0_ELLIPSOID_RGB = (60, 200, 90)
ROT_ELLIPSOID_RGB = (170, 90, 220)
EST_WRENCH_RGB = (230, 30, 30)
TRUE_WRENCH_RGB = (30, 30, 230)
CAMERA_POSITION = (1.05, -0.85, 0.75)  # [m] world, where the page's camera starts
CAMERA_TARGET = (0.38, 0.0, 0.32)  # [m] world, what it looks at


def _set_value(handle: Any, value: object) -> None:
    """``handle.value = value`` for a viser GUI input (its setter is typed on a generic base mypy misses)."""
    handle.value = value


def _wxyz(R: NDArray[np.float64]) -> NDArray[np.float64]:
    x, y, z, w = so3.matrix_to_quat(R)
    return np.array([w, x, y, z])


class TrialView:
    """One viser server showing one trial.

    Args:
        workpiece: the peg and hole geometry; hole_p [m], hole_R: the hole entry frame in the world.
        table: (centre [m], half extents [m]) of the table, or None.
        port: TCP port of the page (127.0.0.1 unless ``host`` says otherwise).
    """

    def __init__(
        self,
        workpiece: Workpiece,
        hole_p: NDArray[np.float64],
        hole_R: NDArray[np.float64],
        table: tuple[NDArray[np.float64], NDArray[np.float64]] | None = None,
        port: int = DEFAULT_PORT,
        host: str = "127.0.0.1",
        robot: RobotModel | None = None,
    ) -> None:
        import viser

        if not 0 < port < 65536:
            raise ValueError(f"port: expected 1..65535, got {port!r}")
        self.robot = robot or RobotModel.from_urdf()
        self._data = self.robot.model.createData()
        with contextlib.redirect_stdout(sys.stderr):  # viser's banner: stdout stays the command's (--json)
            self.server = viser.ViserServer(host=host, port=port, label="eda_ros trial", verbose=False)
        # no share button: it would open a tunnel through viser's public server
        self.server.gui.configure_theme(show_share_button=False, control_width="large")
        self.url = f"http://{host}:{self.server.get_port()}"
        self.samples: Sequence[SceneSample] = []
        self.timeline: list[tuple[float, str]] = []
        self._lock = threading.Lock()
        self._shown = -1
        self._stop = threading.Event()
        self._following: threading.Event | None = None
        self._timeline_shown = ""
        self._build_scene(workpiece, hole_p, hole_R, table)
        self._build_gui()

    # ----------------------------------------------------------------- scene
    def _build_scene(self, wp: Workpiece, hole_p: NDArray[np.float64], hole_R: NDArray[np.float64],
                     table: tuple[NDArray[np.float64], NDArray[np.float64]] | None) -> None:
        sc = self.server.scene
        sc.set_up_direction("+z")
        sc.add_grid("/grid", width=2.0, height=2.0, cell_size=0.1, section_size=0.5)
        cam = self.server.initial_camera
        cam.position = CAMERA_POSITION
        cam.look_at = CAMERA_TARGET
        cam.up = (0.0, 0.0, 1.0)
        if table is not None:
            centre, half = table
            sc.add_box("/table", color=TABLE_RGB, dimensions=tuple(2.0 * half), position=tuple(centre))
        sc.add_frame("/hole", axes_length=0.04, axes_radius=0.0015, position=tuple(hole_p),
                     wxyz=tuple(_wxyz(hole_R)))
        for i, box in enumerate(wp.hole_boxes()):
            sc.add_box(f"/hole/box{i}", color=FIXTURE_RGB, dimensions=tuple(2.0 * box.half_extents),
                       position=tuple(box.centre), wxyz=tuple(_wxyz(box.rotation)))
        self._links: dict[str, Any] = {}
        for v in urdf_visuals(default_urdf_path()):
            if v.link not in self._links:
                self._links[v.link] = sc.add_frame(f"/robot/{v.link}", show_axes=False)
            verts, faces = load_obj(v.mesh)
            rgb = (round(255 * v.rgba[0]), round(255 * v.rgba[1]), round(255 * v.rgba[2]))
            sc.add_mesh_simple(f"/robot/{v.link}/{v.mesh.stem}", verts, faces, color=rgb,
                               position=tuple(v.p), wxyz=tuple(_wxyz(v.R)))
        self._links["peg"] = sc.add_frame("/robot/peg", show_axes=False)
        verts, faces = prism_mesh(wp.peg_polygon(), 0.0, wp.peg_length)
        sc.add_mesh_simple("/robot/peg/prism", verts, faces, color=PEG_RGB, flat_shading=True)
        self._tcp = sc.add_frame("/tcp", axes_length=0.04, axes_radius=0.0015)
        self._x0 = sc.add_frame("/x0", axes_length=0.07, axes_radius=0.003)
        self._k_trans = sc.add_icosphere("/x0_stiffness/translational", radius=1.0, color=X0_ELLIPSOID_RGB,
                                         opacity=0.35, subdivisions=2)
        self._k_rot = sc.add_icosphere("/x0_stiffness/rotational", radius=1.0, color=ROT_ELLIPSOID_RGB,
                                       opacity=0.25, subdivisions=2, wireframe=True)
        zero = np.zeros((1, 2, 3))
        self._f_est = sc.add_arrows("/wrench/estimated", zero, EST_WRENCH_RGB, shaft_radius=0.002,
                                    head_radius=0.005, head_length=0.01)
        self._f_true = sc.add_arrows("/wrench/true", zero, TRUE_WRENCH_RGB, shaft_radius=0.0015,
                                     head_radius=0.004, head_length=0.008)
        self._label = sc.add_label("/state", "", position=(0.0, 0.0, 0.0))

    def _build_gui(self) -> None:
        gui = self.server.gui
        self._slider_set = False
        self._slider = gui.add_slider("time [s]", min=0.0, max=1.0, step=0.01, initial_value=0.0)
        self._follow = gui.add_checkbox("follow live", initial_value=True)
        self._play = gui.add_button("play from slider")
        self._readout = gui.add_markdown("")
        self._timeline_md = gui.add_markdown("")
        gui.add_markdown(
            f"x0: thick axes, TCP: thin axes. Ellipsoids at x0: translational stiffness (green, "
            f"{1e3 * TRANSLATIONAL_STIFFNESS_SCALE * 1e3:g} mm per 1000 N/m), rotational (purple wireframe, "
            f"{1e3 * ROTATIONAL_STIFFNESS_SCALE * 100:g} mm per 100 Nm/rad). Force arrows at the TCP "
            f"({1e3 * FORCE_SCALE * 10:g} mm per 10 N): estimated (red), true contact (blue)."
        )

        @self._slider.on_update
        def _(_event: object) -> None:
            if self._slider_set:
                return
            _set_value(self._follow, False)
            self.show_time(float(self._slider.value))

        @self._play.on_click
        def _(_event: object) -> None:
            _set_value(self._follow, False)
            threading.Thread(target=self._replay, args=(float(self._slider.value),), daemon=True).start()

    # ----------------------------------------------------------------- drawing
    def show(self, sample: SceneSample) -> None:
        """Draw ``sample`` (poses, ellipsoids, arrows, state)."""
        poses = link_poses(self.robot.model, self._data, sample.q)
        trans, rot = stiffness_ellipsoids(sample.stiffness, sample.p0)
        with self.server.atomic():
            for name, handle in self._links.items():
                if name in poses:
                    p, R = poses[name]
                    handle.position, handle.wxyz = p, _wxyz(R)
            self._tcp.position, self._tcp.wxyz = sample.p, _wxyz(sample.R)
            self._x0.position, self._x0.wxyz = sample.p0, _wxyz(sample.R0)
            for ell, e, scale in ((self._k_trans, trans, TRANSLATIONAL_STIFFNESS_SCALE),
                                  (self._k_rot, rot, ROTATIONAL_STIFFNESS_SCALE)):
                ell.position, ell.wxyz = e.centre, _wxyz(e.axes)
                rx, ry, rz = (float(r) for r in e.radii(scale))
                ell.scale = (rx, ry, rz)
            self._f_est.points = np.array([arrow(sample.p, sample.wrench[:3], FORCE_SCALE)])
            if sample.true_wrench is not None:
                self._f_true.points = np.array([arrow(sample.p, sample.true_wrench[:3], FORCE_SCALE)])
            self._f_true.visible = sample.true_wrench is not None
            self._label.text = sample.state
            self._label.position = sample.p0 + np.array([0.0, 0.0, 0.12])
            f_est = float(np.linalg.norm(sample.wrench[:3]))
            true = "" if sample.true_wrench is None else \
                f", true {float(np.linalg.norm(sample.true_wrench[:3])):.1f} N"
            k = np.diag(sample.stiffness)
            self._readout.content = (
                f"**t = {sample.t:.2f} s**, state **{sample.state or '-'}**  \n"
                f"|F| estimated {f_est:.1f} N{true}  \n"
                f"|x0 - x| {1e3 * float(np.linalg.norm(sample.p0 - sample.p)):.1f} mm  \n"
                f"K diag (world) {k[0]:.0f} {k[1]:.0f} {k[2]:.0f} N/m, "
                f"{k[3]:.0f} {k[4]:.0f} {k[5]:.0f} Nm/rad"
            )
            timeline = self._timeline_text(sample.t)
            if timeline != self._timeline_shown:
                self._timeline_md.content = self._timeline_shown = timeline

    def _timeline_text(self, t: float) -> str:
        lines = ["**States**"]
        for i, (ts, name) in enumerate(self.timeline):
            now = ts <= t and (i + 1 == len(self.timeline) or self.timeline[i + 1][0] > t)
            lines.append(f"- {'**' if now else ''}{ts:.2f} s {name}{'**' if now else ''}")
        return "  \n".join(lines[:1]) + "\n" + "\n".join(lines[1:])

    def _set_slider(self, t: float) -> None:
        self._slider_set = True
        try:
            _set_value(self._slider, round(t, 2))
        finally:
            self._slider_set = False

    def show_index(self, i: int) -> None:
        """Draw sample ``i`` of :attr:`samples` and move the slider there."""
        with self._lock:
            sample = self.samples[i]
            self._shown = i
            self.show(sample)
            self._set_slider(sample.t)

    def show_time(self, t: float) -> None:
        """Draw the last sample at or before ``t`` [s]."""
        samples = self.samples
        if not samples:
            return
        times = [s.t for s in samples]
        self.show_index(max(bisect.bisect_right(times, t) - 1, 0))

    def _replay(self, t_start: float) -> None:
        """Play the samples from ``t_start`` [s] in real time (stops when the slider is moved)."""
        samples = self.samples
        times = [s.t for s in samples]
        i = max(bisect.bisect_right(times, t_start) - 1, 0)
        wall0 = time.monotonic() - (times[i] - times[0]) if times else 0.0
        while i < len(samples) and not self._stop.is_set() and not self._follow.value:
            self.show_index(i)
            nxt = i + 1
            while nxt < len(samples) and times[nxt] - times[0] < time.monotonic() - wall0:
                nxt += 1
            i = nxt
            time.sleep(1.0 / REPLAY_HZ)

    # ----------------------------------------------------------------- data
    def set_samples(self, samples: Sequence[SceneSample], timeline: list[tuple[float, str]]) -> None:
        """Show a whole recorded trial (the slider spans it); draws the first sample."""
        self.samples, self.timeline = samples, timeline
        _set_value(self._follow, False)
        if samples:
            self._slider.max = max(round(samples[-1].t, 2), 0.01)
            self.show_index(0)

    def follow(self, samples: Sequence[SceneSample], timeline: list[tuple[float, str]],
               refresh_hz: float = REFRESH_HZ) -> threading.Thread:
        """Show the newest of the growing ``samples`` at most at ``refresh_hz`` [Hz] and ``CPU_SHARE`` of
        the process's CPU (while "follow live" is ticked) from a daemon thread, until
        :meth:`stop_following` or :meth:`close`; returns the thread."""
        self.stop_following()
        self.samples, self.timeline = samples, timeline
        _set_value(self._follow, True)
        self._shown = -1
        stop = self._following = threading.Event()

        def loop() -> None:
            cost, since = 0.0, time.process_time()  # [s] CPU of the last draw; process CPU at its end
            seen = 0  # samples at the previous tick: none came since => the trial is over or paused
            while not stop.wait(1.0 / refresh_hz) and not self._stop.is_set():
                n, idle, seen = len(self.samples), len(self.samples) == seen, len(self.samples)
                if n == 0 or (not idle and time.process_time() - since < cost / CPU_SHARE):
                    continue
                c0 = time.thread_time()
                self._slider.max = max(round(self.samples[n - 1].t, 2), 0.01)
                if self._follow.value and n - 1 != self._shown:
                    self.show_index(n - 1)
                cost, since = time.thread_time() - c0, time.process_time()

        th = threading.Thread(target=loop, name="trial-view", daemon=True)
        th.start()
        return th

    def stop_following(self) -> None:
        """End the refresh thread of :meth:`follow` (the page keeps the samples and its slider)."""
        if self._following is not None:
            self._following.set()
            self._following = None

    def client_count(self) -> int:
        """Browsers connected now [-]."""
        return len(self.server.get_clients())

    def close(self) -> None:
        """Stop the refresh thread and the server."""
        self._stop.set()
        self.stop_following()
        with contextlib.redirect_stdout(sys.stderr):
            self.server.stop()


def open_view(shape: str, hole_dx: float = 0.0, hole_dy: float = 0.0, hole_yaw: float = 0.0,
              port: int = DEFAULT_PORT, host: str = "127.0.0.1") -> TrialView:
    """A :class:`TrialView` of workpiece ``shape`` with the hole where the simulator puts it (the configured
    nominal hole moved by (``hole_dx``, ``hole_dy``) [m], turned by ``hole_yaw`` [rad]) and the table."""
    fx = displaced_fixture(shape, hole_dx, hole_dy, hole_yaw)
    return TrialView(fx.workpiece, fx.hole_p, fx.hole_R, fx.table, port, host)
