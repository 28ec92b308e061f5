"""``SimWorld``: the iiwa 14 with a peg over a peg-in-hole fixture in PyBullet, torque controlled, no ROS.

Units SI; poses are (position [m], quaternion (x, y, z, w)) in the world frame (robot base at the origin,
z up). One ``step(tau)`` applies the joint torques for one physics step of ``SimConfig.timestep``.
"""

from __future__ import annotations

import copy
import hashlib
import math
import os
import struct
import tempfile
import zlib
from dataclasses import dataclass
from operator import itemgetter
from pathlib import Path
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from eda_ros.core.kernels import NON_FINITE, clamped_copy
from eda_ros.core.validation import finite_array, finite_scalar
from sim_bridge.config import MAX_HOLE_OFFSET, SimConfig
from sim_bridge.load_error import LoadError, urdf_tool_load
from sim_bridge.urdf_merge import MergedFrame, merge_fixed_links
from sim_bridge.workpieces import Workpiece, load_workpieces, rotation_to_quat_xyzw


def _import_pybullet() -> Any:
    """The pybullet module, imported with file descriptor 2 on /dev/null: its module init writes a
    'pybullet build time' line to stderr, which every command (``eda-ros --help`` too) printed."""
    saved = os.dup(2)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 2)
        import pybullet

        return pybullet
    finally:
        os.dup2(saved, 2)
        os.close(saved)
        os.close(devnull)


pb = _import_pybullet()

JOINT_NAMES = tuple(f"lbr_iiwa_joint_{i}" for i in range(1, 8))
PEG_MARKER = "<!-- PEG_COLLISION -->"
#: Collision margin of table and fixture shapes [m]: 10 um rounding; 0 would break rayTest, and the
#: default 1 mm would round the chamfer edges. Boxes keep their size (margin inside), convex hulls grow by
#: it, so the prisms are built inset by it. Box-box contacts ignore margins anyway.
FIXTURE_MARGIN = 1e-5
# fields of pb.getJointStates: position, velocity, the velocity motor's torque (the drive friction)
_JOINT_POSITION, _JOINT_VELOCITY, _MOTOR_TORQUE = itemgetter(0), itemgetter(1), itemgetter(3)
# The table and the prism fixture are static rigid bodies, not multibodies with a fixed base: the same
# contacts (depth, force and penetration of the trials agree to 1 um / 1 mN, all sweeps succeed), 5-15 %
# less time per contact step (bench/trial_speed.py). The compounds of the "boxes" fixture stay
# multibodies: as rigid bodies their chamfer edges were found 0.16 mm off (test_sim_world.py).
_STATIC: dict[str, Any] = {"useMaximalCoordinates": True}
_CONTACT_DISTANCE = itemgetter(8)  # field of pb.getContactPoints [m], negative = penetration
_AT_REST = [0.0] * 7  # the drive friction motors' target velocities [rad/s]


@dataclass(frozen=True)
class WorldState:
    """A snapshot of a :class:`SimWorld` between two steps (:meth:`SimWorld.save_state`): PyBullet's
    in-memory state ``bullet_id`` of the world built by reset number ``generation``, and the world's own
    per-step values (joint state, torques, step count, penetration, the sensor noise generator)."""

    generation: int
    bullet_id: int
    values: dict[str, Any]


# the attributes of SimWorld that change from step to step (the rest is set by reset)
_STEP_ATTRIBUTES = ("_q", "_dq", "_friction", "_tau_measured", "_tau_applied", "_clamped", "_n_steps",
                    "_max_pen")


def _trial_draw(seed: int, stream: int, spread: float) -> float:
    """A trial's draw from [-spread, spread] on its own seeded stream (``stream`` >= 1 keeps it apart from
    the torque sensor noise of the same seed); 0 without a spread."""
    return float(np.random.default_rng([seed, stream]).uniform(-spread, spread)) if spread > 0.0 else 0.0


def _peg_xml(wp: Workpiece, mesh_path: Path | None) -> str:
    """URDF collision + visual elements of the peg, in the peg link frame."""
    if mesh_path is None:
        s = wp.peg_inscribed_diameter
        geom = f'<box size="{s:.9f} {s:.9f} {wp.peg_length:.9f}"/>'
        origin = f'<origin rpy="0 0 0" xyz="0 0 {0.5 * wp.peg_length:.9f}"/>'
    else:
        geom = f'<mesh filename="{mesh_path}"/>'
        origin = '<origin rpy="0 0 0" xyz="0 0 0"/>'
    return (f"<collision>{origin}<geometry>{geom}</geometry></collision>\n"
            f"    <visual>{origin}<geometry>{geom}</geometry>"
            f'<material name="PegColor"><color rgba="0.85 0.65 0.2 1"/></material></visual>')


def _link_place(infos: list[tuple[Any, ...]], frames: dict[str, MergedFrame],
                link: str) -> tuple[int, tuple[list[float], list[float]]]:
    """PyBullet link index carrying URDF link ``link`` and the link's frame on it (position [m],
    quaternion xyzw); ``infos`` are the robot's ``getJointInfo`` tuples, ``frames`` the merged links."""
    fr = frames.get(link)
    host = link if fr is None else fr.host
    index = next((j for j, info in enumerate(infos) if info[12].decode() == host), None)
    if index is None:
        raise ValueError(f"urdf: link {link!r} must hang below a movable joint (it sits on {host!r})")
    if fr is None:
        return index, ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
    return index, (fr.position.tolist(), rotation_to_quat_xyzw(fr.rotation).tolist())


def _tilted(R: NDArray[np.float64], tilt: tuple[float, ...]) -> NDArray[np.float64]:
    """``R`` turned about world x by ``tilt[0]``, then about world y by ``tilt[1]`` [rad]."""
    cx, sx, cy, sy = math.cos(tilt[0]), math.sin(tilt[0]), math.cos(tilt[1]), math.sin(tilt[1])
    Rx = np.array([[1.0, 0.0, 0.0], [0.0, cx, -sx], [0.0, sx, cx]])
    Ry = np.array([[cy, 0.0, sy], [0.0, 1.0, 0.0], [-sy, 0.0, cy]])
    return Ry @ Rx @ R


def _write_atomic(path: Path, text: str) -> None:
    tmp = path.with_suffix(path.suffix + f".{os.getpid()}.tmp")
    tmp.write_text(text, encoding="utf-8")
    os.replace(tmp, path)


def build_robot_urdf(urdf_path: Path, wp: Workpiece, cache_dir: Path) -> tuple[Path, dict[str, MergedFrame]]:
    """Write the iiwa URDF with the peg geometry of ``wp`` into ``cache_dir``, its fixed joints collapsed
    (``sim_bridge.urdf_merge``); returns its path and where each merged link's frame now sits.

    Replaces the ``PEG_COLLISION`` marker and makes mesh paths absolute. File names carry a content hash,
    so concurrent processes never see a half-written file.
    """
    src = urdf_path.read_text(encoding="utf-8")
    if PEG_MARKER not in src:
        raise ValueError(f"urdf: marker {PEG_MARKER!r} not found in {urdf_path}")
    cache_dir.mkdir(parents=True, exist_ok=True)
    mesh_path: Path | None = None
    if not wp.uses_box_peg:
        obj = wp.peg_mesh_obj()
        mesh_path = cache_dir / f"peg_{wp.name}_{hashlib.sha1(obj.encode()).hexdigest()[:12]}.obj"
        if not mesh_path.exists():
            _write_atomic(mesh_path, obj)
    mesh_dir = (urdf_path.parent / "meshes").resolve()
    text = src.replace(PEG_MARKER, _peg_xml(wp, mesh_path))
    text, frames = merge_fixed_links(text.replace('filename="meshes/', f'filename="{mesh_dir}/'))
    out = cache_dir / f"iiwa14_{wp.name}_{hashlib.sha1(text.encode()).hexdigest()[:12]}.urdf"
    if not out.exists():
        _write_atomic(out, text)
    return out, frames


def write_png(path: str | Path, rgb: NDArray[np.uint8]) -> None:
    """Write an (H, W, 3) uint8 image as an 8-bit RGB PNG (zlib + struct, no imaging library)."""
    img = np.ascontiguousarray(rgb, dtype=np.uint8)
    if img.ndim != 3 or img.shape[2] != 3:
        raise ValueError(f"rgb: expected shape (H, W, 3), got {img.shape}")
    h, w, _ = img.shape
    raw = b"".join(b"\x00" + img[r].tobytes() for r in range(h))

    def chunk(tag: bytes, data: bytes) -> bytes:
        crc = zlib.crc32(tag + data) & 0xFFFFFFFF
        return struct.pack(">I", len(data)) + tag + data + struct.pack(">I", crc)

    png = (b"\x89PNG\r\n\x1a\n" + chunk(b"IHDR", struct.pack(">IIBBBBB", w, h, 8, 2, 0, 0, 0))
           + chunk(b"IDAT", zlib.compress(raw, 6)) + chunk(b"IEND", b""))
    Path(path).write_bytes(png)


class SimWorld:
    """PyBullet world: iiwa 14 (torque controlled, fixed base) with a peg, a table and a hole fixture.

    Call ``reset(...)`` before stepping. Each instance owns its own PyBullet client: DIRECT (headless), or
    with ``gui=True`` a GUI window (needs a display; at most one per process).
    """

    def __init__(self, config: SimConfig | None = None, gui: bool = False) -> None:
        self.config = config if config is not None else SimConfig.from_yaml()
        self.workpieces: dict[str, Workpiece] = load_workpieces(
            self.config.resolve(self.config.workpieces_file))
        self._urdf_src = self.config.urdf_path()
        cache = self.config.cache_dir or os.path.join(tempfile.gettempdir(), "eda_ros_sim_bridge")
        self._cache_dir = Path(cache)
        if gui and not (os.environ.get("DISPLAY") or os.environ.get("WAYLAND_DISPLAY")):
            raise RuntimeError("gui: no display (DISPLAY/WAYLAND_DISPLAY unset); run headless (gui false)")
        self._cid = pb.connect(pb.GUI if gui else pb.DIRECT)
        if self._cid < 0:
            raise RuntimeError(f"pybullet: could not connect a {'GUI' if gui else 'DIRECT'} client")
        self._robot = -1
        self._fixture_ids: list[int] = []
        self._table = -1
        self._wp: Workpiece | None = None
        self._joint_ids: list[int] = []
        self._peg_link = self._tip_link = -1
        self._peg_offset: tuple[list[float], list[float]] = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
        self._load_error: LoadError | None = None
        self._offset = np.zeros(7)
        self._has_offset = False
        self._tip_offset: tuple[list[float], list[float]] = ([0.0, 0.0, 0.0], [0.0, 0.0, 0.0, 1.0])
        self._effort = np.zeros(7)
        self._coulomb = np.zeros(7)
        self._load_friction = np.zeros(7)
        self._has_load_friction = False
        self._tau_applied = np.zeros(7)
        self._clamped = False
        self._n_steps = 0
        self._max_pen = 0.0
        self._rng = np.random.default_rng(0)
        #: the peg's Coulomb coefficient of this trial (``lateral_friction``, drawn per reset when spread)
        self.lateral_friction = self.config.lateral_friction
        #: this trial's factor on the drive friction (1; drawn per reset with ``joint_friction_spread``)
        self.friction_factor = 1.0
        self._hole_pos = np.zeros(3)
        self._hole_rot = np.eye(3)
        self._generation = 0  # counts the resets: a WorldState restores only into its own build

    def close(self) -> None:
        """Disconnect the PyBullet client (idempotent)."""
        if self._cid >= 0:
            try:
                pb.disconnect(physicsClientId=self._cid)
            except pb.error:
                pass
            self._cid = -1

    def __enter__(self) -> SimWorld:
        return self

    def __exit__(self, *exc: object) -> None:
        self.close()

    def __del__(self) -> None:
        try:
            self.close()
        except Exception:
            pass

    # ------------------------------------------------------------------ setup
    def reset(self, workpiece: str = "square", hole_dx: float = 0.0, hole_dy: float = 0.0,
              hole_yaw: float = 0.0, q0: ArrayLike | None = None, seed: int = 0) -> None:
        """Rebuild the world: ``workpiece`` fixture with its entry centre at the configured hole position
        shifted by (``hole_dx``, ``hole_dy``) [m] and turned by ``hole_yaw`` [rad] plus the configured
        ``hole_yaw_error`` about z; robot at ``q0`` [rad] (default ``q_home``) at rest; time 0; ``seed``
        seeds the torque sensor noise and the trial's contact and drive friction
        (``lateral_friction_spread``, ``joint_friction_spread``).
        """
        if workpiece not in self.workpieces:
            raise ValueError(f"workpiece: unknown {workpiece!r}, expected one of {sorted(self.workpieces)}")
        dx = finite_scalar("hole_dx", hole_dx)
        dy = finite_scalar("hole_dy", hole_dy)
        yaw = finite_scalar("hole_yaw", hole_yaw)
        for name, v in (("hole_dx", dx), ("hole_dy", dy)):
            if abs(v) > MAX_HOLE_OFFSET:
                raise ValueError(f"{name}: at most {MAX_HOLE_OFFSET} m from the nominal hole, got {v!r}")
        q_init = finite_array("q0", self.config.q_home if q0 is None else q0, (7,))
        if isinstance(seed, bool) or not isinstance(seed, (int, np.integer)):
            raise ValueError(f"seed: expected an integer, got {seed!r}")
        wp = self.workpieces[workpiece]
        cfg = self.config
        cid = self._cid
        self._generation += 1
        pb.resetSimulation(physicsClientId=cid)
        pb.setPhysicsEngineParameter(fixedTimeStep=cfg.timestep, numSolverIterations=cfg.solver_iterations,
                                     numSubSteps=0, deterministicOverlappingPairs=1,
                                     contactBreakingThreshold=cfg.contact_breaking_threshold,
                                     physicsClientId=cid)
        pb.setGravity(0.0, 0.0, -cfg.gravity, physicsClientId=cid)

        self._hole_pos = np.array(cfg.hole_position) + np.array([dx, dy, 0.0])
        c, s = math.cos(yaw + cfg.hole_yaw_error), math.sin(yaw + cfg.hole_yaw_error)
        self._hole_rot = _tilted(np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]]), cfg.hole_tilt)
        hole_q = rotation_to_quat_xyzw(self._hole_rot)

        th = np.array(cfg.table_half_extents)
        table_top = self._hole_pos[2] - wp.fixture_height
        table_pos = [cfg.hole_position[0], cfg.hole_position[1], table_top - th[2]]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=th.tolist(), physicsClientId=cid)
        vis = pb.createVisualShape(pb.GEOM_BOX, halfExtents=th.tolist(), rgbaColor=[0.55, 0.45, 0.35, 1],
                                   physicsClientId=cid)
        self._table = pb.createMultiBody(0.0, col, vis, basePosition=table_pos, **_STATIC,
                                         physicsClientId=cid)

        self._fixture_ids = []
        if cfg.fixture_shapes == "prisms":
            self._build_prism_fixture(wp, hole_q)
        for group in ([] if cfg.fixture_shapes == "prisms" else wp.box_groups()):
            kw: dict[str, Any] = dict(
                halfExtents=[b.half_extents.tolist() for b in group],
                physicsClientId=cid,
            )
            poses = dict(
                collisionFramePositions=[b.centre.tolist() for b in group],
                collisionFrameOrientations=[b.quaternion_xyzw().tolist() for b in group],
            )
            col = pb.createCollisionShapeArray([pb.GEOM_BOX] * len(group), **kw, **poses)
            vis = pb.createVisualShapeArray(
                [pb.GEOM_BOX] * len(group), **kw,
                visualFramePositions=poses["collisionFramePositions"],
                visualFrameOrientations=poses["collisionFrameOrientations"],
                rgbaColors=[[0.3, 0.45, 0.7, 1.0]] * len(group))
            body = pb.createMultiBody(0.0, col, vis, basePosition=self._hole_pos.tolist(),
                                      baseOrientation=hole_q.tolist(), physicsClientId=cid)
            self._fixture_ids.append(body)
        for body in [self._table, *self._fixture_ids]:
            pb.changeDynamics(body, -1, collisionMargin=FIXTURE_MARGIN, lateralFriction=1.0,
                              spinningFriction=0.0, rollingFriction=0.0, restitution=0.0, physicsClientId=cid)

        urdf, frames = build_robot_urdf(self._urdf_src, wp, self._cache_dir)
        self._robot = pb.loadURDF(str(urdf), basePosition=[0, 0, 0], useFixedBase=True,
                                  flags=pb.URDF_USE_INERTIA_FROM_FILE, physicsClientId=cid)
        infos = [pb.getJointInfo(self._robot, j, physicsClientId=cid)
                 for j in range(pb.getNumJoints(self._robot, physicsClientId=cid))]
        names = {info[1].decode(): j for j, info in enumerate(infos)}
        self._joint_ids = [names[n] for n in JOINT_NAMES]
        self._peg_link, self._peg_offset = _link_place(infos, frames, "peg")
        load = LoadError(urdf_tool_load(self._urdf_src.read_text(encoding="utf-8")), cfg.tool_mass_error,
                         np.array(cfg.tool_com_error), cfg.gravity)
        self._load_error = load if load.active else None
        self._tip_link, self._tip_offset = _link_place(infos, frames, "peg_tip")
        self._effort = np.array([infos[j][10] for j in self._joint_ids])
        for link in range(-1, pb.getNumJoints(self._robot, physicsClientId=cid)):
            pb.changeDynamics(self._robot, link, linearDamping=0.0, angularDamping=0.0, jointDamping=0.0,
                              physicsClientId=cid)
        # Bullet multiplies the two bodies' coefficients: fixture 1.0 x peg mu = mu.
        self.lateral_friction = cfg.lateral_friction + _trial_draw(int(seed), 1, cfg.lateral_friction_spread)
        pb.changeDynamics(self._robot, self._peg_link, lateralFriction=self.lateral_friction,
                          spinningFriction=0.0, rollingFriction=0.0, restitution=0.0, physicsClientId=cid)
        if cfg.contact_stiffness > 0.0:
            pb.changeDynamics(self._robot, self._peg_link, contactStiffness=cfg.contact_stiffness,
                              contactDamping=cfg.contact_damping, physicsClientId=cid)
        if cfg.drive7_inertia_error != 0.0:
            self._add_drive7_inertia(cfg.drive7_inertia_error)
        margin = pb.getDynamicsInfo(self._robot, self._peg_link, physicsClientId=cid)[-1]
        if not wp.uses_box_peg and abs(margin - wp.peg_edge_radius) > 1e-9:
            raise ValueError(f"{wp.name}.peg_edge_radius: must equal PyBullet's URDF collision margin "
                             f"{margin} m (the peg mesh is inset by it), got {wp.peg_edge_radius!r}")
        for j, qj in zip(self._joint_ids, q_init, strict=True):
            pb.resetJointState(self._robot, j, float(qj), 0.0, physicsClientId=cid)
        # Drive friction: each joint's velocity motor at zero target speed, its force capped at the
        # Coulomb friction, is a stiction constraint that Bullet solves with the contacts (it holds the
        # joint still below the cap and brakes it with the cap above). The torques are then added on top.
        # With joint_friction_load_coefficient mu_L each step sets the caps to F_c + mu_L |tau| of the
        # torque tau the drives apply in that step.
        self.friction_factor = 1.0 + _trial_draw(int(seed), 2, cfg.joint_friction_spread)
        scale = self.friction_factor * cfg.drive_friction_residual
        self._coulomb = scale * np.array(cfg.joint_coulomb_friction)
        self._load_friction = scale * np.array(cfg.joint_friction_load_coefficient)
        self._has_load_friction = bool(np.any(self._load_friction > 0.0))
        pb.setJointMotorControlArray(self._robot, self._joint_ids, pb.VELOCITY_CONTROL,
                                     targetVelocities=_AT_REST, forces=self._coulomb.tolist(),
                                     physicsClientId=cid)
        self._viscous = scale * np.array(cfg.joint_viscous_friction)
        self._offset = np.array(cfg.joint_torque_offset)
        self._has_offset = bool(np.any(self._offset != 0.0))
        self._has_viscous = bool(np.any(self._viscous > 0.0))

        self._wp = wp
        self._tau_applied = np.zeros(7)
        self._read_joints()
        self._tau_measured = self._friction.copy()
        self._clamped = False
        self._n_steps = 0
        self._max_pen = 0.0
        self._rng = np.random.default_rng(int(seed))

    def _add_drive7_inertia(self, extra: float) -> None:
        """Add ``extra`` [kg m^2] to the inertia of link 7 (the peg's link) about joint 7's axis, raising
        the two others to half of it if they are smaller (a physical tensor, as the URDF's link 7 does);
        its inertial frame must lie on that axis, aligned with it (true of the shipped URDF)."""
        cid = self._cid
        info = pb.getDynamicsInfo(self._robot, self._peg_link, physicsClientId=cid)
        diag, com, orn = list(info[2]), info[3], info[4]
        axis = pb.getJointInfo(self._robot, self._joint_ids[6], physicsClientId=cid)[13]
        if (abs(com[0]) > 1e-9 or abs(com[1]) > 1e-9 or any(abs(a - b) > 1e-9 for a, b in
                                                              zip(orn, (0.0, 0.0, 0.0, 1.0), strict=True))
                or any(abs(a - b) > 1e-9 for a, b in zip(axis, (0.0, 0.0, 1.0), strict=True))):
            raise ValueError("drive7_inertia_error: link 7's inertial frame is not on joint 7's axis "
                             f"(centre {com}, orientation {orn}, axis {axis})")
        diag[2] += extra
        diag[0] = diag[1] = max(diag[0], diag[1], 0.5 * diag[2])  # a physical tensor, as in the URDF
        pb.changeDynamics(self._robot, self._peg_link, localInertiaDiagonal=diag, physicsClientId=cid)

    def _build_prism_fixture(self, wp: Workpiece, hole_q: NDArray[np.float64]) -> None:
        """Fixture as one static convex-hull body per side (wall, chamfer and top in one) plus the floor box;
        visuals are the equivalent boxes of ``hole_boxes`` on the floor body."""
        cid = self._cid
        pos = self._hole_pos.tolist()
        for verts in wp.side_prisms(inset=FIXTURE_MARGIN):
            col = pb.createCollisionShape(pb.GEOM_MESH, vertices=verts.tolist(), physicsClientId=cid)
            self._fixture_ids.append(pb.createMultiBody(0.0, col, -1, basePosition=pos, **_STATIC,
                                                        baseOrientation=hole_q.tolist(), physicsClientId=cid))
        floor = wp.floor_box()
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=floor.half_extents.tolist(),
                                      collisionFramePosition=floor.centre.tolist(), physicsClientId=cid)
        boxes = wp.hole_boxes()[:15]
        vis = pb.createVisualShapeArray(
            [pb.GEOM_BOX] * len(boxes), halfExtents=[b.half_extents.tolist() for b in boxes],
            visualFramePositions=[b.centre.tolist() for b in boxes],
            visualFrameOrientations=[b.quaternion_xyzw().tolist() for b in boxes],
            rgbaColors=[[0.3, 0.45, 0.7, 1.0]] * len(boxes), physicsClientId=cid)
        self._fixture_ids.append(pb.createMultiBody(0.0, col, vis, basePosition=pos, **_STATIC,
                                                    baseOrientation=hole_q.tolist(), physicsClientId=cid))

    # ------------------------------------------------------------------ stepping
    def step(self, tau: ArrayLike) -> None:
        """Apply joint torques ``tau`` (7,) [Nm] for one physics step.

        Raises ``ValueError`` on wrong length, NaN or inf. Torques beyond the URDF effort limits are
        clamped; ``torque_clamped`` tells whether this step clamped.
        """
        self._require_reset()
        if type(tau) is not np.ndarray or tau.dtype != np.float64 or tau.shape != (7,):
            tau = finite_array("tau", tau, (7,))
        applied = np.empty(7)
        flags = clamped_copy(tau, self._effort, applied)
        if flags & NON_FINITE:
            finite_array("tau", tau, (7,))  # raises, naming the field
        self._clamped = bool(flags)
        drive = applied - self._viscous * self._dq if self._has_viscous else applied
        if self._has_offset:  # the torque loop holds the offset sensor at the command
            drive = drive - self._offset
        if self._has_load_friction:  # the brakes of this step grow with the torque the drives apply in it
            cap = self._coulomb + self._load_friction * np.abs(drive)
            pb.setJointMotorControlArray(self._robot, self._joint_ids, pb.VELOCITY_CONTROL,
                                         targetVelocities=_AT_REST, forces=cap.tolist(),
                                         physicsClientId=self._cid)
        pb.setJointMotorControlArray(self._robot, self._joint_ids, pb.TORQUE_CONTROL, forces=drive.tolist(),
                                     physicsClientId=self._cid)
        if self._load_error is not None:
            self._apply_load_error(self._load_error)
        pb.stepSimulation(physicsClientId=self._cid)
        self._n_steps += 1
        self._tau_applied = applied
        self._read_joints()
        # the iiwa's torque sensors sit on each drive's output: they see the torque minus drive friction
        sensed = drive + self._friction
        if self._has_offset:
            sensed = sensed + self._offset
        if self.config.torque_noise_std > 0.0:
            sensed = sensed + self._rng.normal(0.0, self.config.torque_noise_std, 7)
        self._tau_measured = sensed  # never changed in place
        if self.config.track_penetration:
            pts = pb.getContactPoints(bodyA=self._robot, physicsClientId=self._cid)
            if pts:
                self._max_pen = max(self._max_pen, -min(map(_CONTACT_DISTANCE, pts)))

    def _apply_load_error(self, load: LoadError) -> None:
        """Apply the tool's uncompensated gravity (``sim_bridge.load_error``) to the peg link for the next
        step, at the link's pose after the last one (Bullet clears external forces after each step)."""
        ls = pb.getLinkState(self._robot, self._peg_link, computeForwardKinematics=True,
                             physicsClientId=self._cid)
        p, quat = pb.multiplyTransforms(ls[4], ls[5], *self._peg_offset, physicsClientId=self._cid)
        R = np.array(pb.getMatrixFromQuaternion(quat)).reshape(3, 3)
        for point, force in load.forces(np.array(p), R):
            pb.applyExternalForce(self._robot, self._peg_link, force.tolist(), point.tolist(), pb.WORLD_FRAME,
                                  physicsClientId=self._cid)

    def save_state(self) -> WorldState:
        """The whole state between two steps (PyBullet's ``saveState`` in memory, bodies, contacts and
        the solver's warm start included; the world's own values); :meth:`restore_state` goes back to it
        until the next ``reset``. Free it with :meth:`remove_state`."""
        self._require_reset()
        values = {name: getattr(self, name) for name in _STEP_ATTRIBUTES}
        values = {k: v.copy() if isinstance(v, np.ndarray) else v for k, v in values.items()}
        values["_rng"] = copy.deepcopy(self._rng)
        return WorldState(self._generation, pb.saveState(physicsClientId=self._cid), values)

    def can_restore(self, state: WorldState) -> bool:
        """True if ``state`` was saved from the world as it is built now (no ``reset`` since)."""
        return self._wp is not None and state.generation == self._generation

    def restore_state(self, state: WorldState) -> None:
        """Go back to ``state`` (:meth:`save_state`); ValueError if a ``reset`` rebuilt the world since."""
        if not self.can_restore(state):
            raise ValueError(f"state: saved from build {state.generation} of the world, it is at build "
                             f"{self._generation} (reset since)")
        pb.restoreState(stateId=state.bullet_id, physicsClientId=self._cid)
        for name, v in state.values.items():
            setattr(self, name, v.copy() if isinstance(v, np.ndarray) else copy.deepcopy(v))

    def remove_state(self, state: WorldState) -> None:
        """Free PyBullet's memory of ``state`` (nothing to do once a ``reset`` rebuilt the world)."""
        if self.can_restore(state):
            pb.removeState(state.bullet_id, physicsClientId=self._cid)

    @property
    def seed_free(self) -> bool:
        """True if ``reset``'s seed changes nothing: no torque sensor noise, no friction spreads."""
        cfg = self.config
        return (cfg.torque_noise_std == 0.0 and cfg.lateral_friction_spread == 0.0
                and cfg.joint_friction_spread == 0.0)

    @property
    def torque_clamped(self) -> bool:
        """True if the last ``step`` clamped at least one torque to its effort limit."""
        return self._clamped

    @property
    def effort_limits(self) -> NDArray[np.float64]:
        """URDF joint effort limits (7,) [Nm]."""
        return self._effort.copy()

    @property
    def time(self) -> float:
        """Simulated time since reset [s]."""
        return self._n_steps * self.config.timestep

    @property
    def workpiece(self) -> Workpiece:
        """The mounted workpiece."""
        self._require_reset()
        assert self._wp is not None
        return self._wp

    # ------------------------------------------------------------------ state
    def joint_state(self) -> tuple[NDArray[np.float64], NDArray[np.float64], NDArray[np.float64]]:
        """(q [rad], dq [rad/s], tau_measured [Nm]) of the 7 joints after the last step; tau_measured is
        what an output-side joint torque sensor reads: the commanded torque after clamping, less the
        drive friction (Coulomb and viscous), plus the configured sensor noise (a sensor offset,
        ``joint_torque_offset``, is not in it: the torque loop holds the reading at the command and the
        joint delivers the command minus the offset)."""
        self._require_reset()
        return self._q.copy(), self._dq.copy(), self._tau_measured.copy()

    @property
    def drive_friction(self) -> NDArray[np.float64]:
        """Coulomb drive friction torque (7,) [Nm] the joints' brakes applied in the last step (opposing
        the motion; 0 without ``joint_coulomb_friction`` and ``joint_friction_load_coefficient``)."""
        return self._friction.copy()

    def _read_joints(self) -> None:
        """Cache q, dq and the Coulomb friction torque of the joints from PyBullet (once per step)."""
        st = pb.getJointStates(self._robot, self._joint_ids, physicsClientId=self._cid)
        self._q = np.fromiter(map(_JOINT_POSITION, st), np.float64, 7)
        self._dq = np.fromiter(map(_JOINT_VELOCITY, st), np.float64, 7)
        self._friction = np.fromiter(map(_MOTOR_TORQUE, st), np.float64, 7)

    def peg_pose(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pose of ``peg_tip`` in the world: (position [m], quaternion xyzw)."""
        self._require_reset()
        ls = pb.getLinkState(self._robot, self._tip_link, computeForwardKinematics=True,
                             physicsClientId=self._cid)
        p, quat = pb.multiplyTransforms(ls[4], ls[5], *self._tip_offset, physicsClientId=self._cid)
        return np.array(p), np.array(quat)

    def hole_frame(self) -> tuple[NDArray[np.float64], NDArray[np.float64]]:
        """Pose of the hole entry centre on the top surface, +z out of the hole: (position [m], quat xyzw)."""
        self._require_reset()
        return self._hole_pos.copy(), rotation_to_quat_xyzw(self._hole_rot)

    def hole_rotation(self) -> NDArray[np.float64]:
        """Rotation matrix of the hole frame in the world (column 2 = hole axis, out of the hole)."""
        self._require_reset()
        return self._hole_rot.copy()

    def insertion_depth(self) -> float:
        """Depth of the peg tip below the hole's top surface along the hole axis [m] (negative above)."""
        pos, _ = self.peg_pose()
        return float(np.dot(self._hole_pos - pos, self._hole_rot[:, 2]))

    def contact_points(self) -> list[tuple[Any, ...]]:
        """Raw PyBullet contact points with the robot (the peg) as body A."""
        self._require_reset()
        return list(pb.getContactPoints(bodyA=self._robot, physicsClientId=self._cid))

    def contact_wrench(self) -> NDArray[np.float64]:
        """Ground-truth contact wrench on the peg [fx, fy, fz, mx, my, mz] [N, Nm], world axes, moments
        about ``peg_tip``; sums normal and friction forces of every contact point of the last step."""
        tip, _ = self.peg_pose()
        w = np.zeros(6)
        # Unfiltered, PyBullet reports each point in its manifold's own body order: normal and friction
        # forces act on body A as given. With a bodyA filter it swaps A and B and negates the normal, but
        # not the friction directions, so the friction sign would depend on Bullet's pair order.
        for pt in pb.getContactPoints(physicsClientId=self._cid):
            if self._robot not in (pt[1], pt[2]):
                continue
            f = pt[9] * np.array(pt[7]) + pt[10] * np.array(pt[11]) + pt[12] * np.array(pt[13])
            if pt[1] != self._robot:
                f = -f
            r = np.array(pt[5] if pt[1] == self._robot else pt[6]) - tip
            w[:3] += f
            w[3:] += np.cross(r, f)
        return w

    def max_penetration(self) -> float:
        """Largest penetration depth [m] seen at any contact since ``reset`` (0 if none)."""
        return self._max_pen

    def contact_penetration(self) -> float:
        """Largest penetration depth [m] among the current contact points (0 if none)."""
        pts = self.contact_points()
        return max(0.0, -min(pt[8] for pt in pts)) if pts else 0.0

    # ------------------------------------------------------------------ rendering
    def snapshot(self, width: int = 640, height: int = 480,
                 target: ArrayLike | None = None) -> NDArray[np.uint8]:
        """RGB image (height, width, 3) uint8 from the TinyRenderer (headless), looking at ``target``
        [m] (default: the hole entry) from the configured camera distance/yaw/pitch [m, deg]."""
        self._require_reset()
        for name, v in (("width", width), ("height", height)):
            if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or not 8 <= v <= 4096:
                raise ValueError(f"{name}: expected an integer in [8, 4096], got {v!r}")
        tgt = self._hole_pos if target is None else finite_array("target", target, (3,))
        cfg = self.config
        view = pb.computeViewMatrixFromYawPitchRoll(tgt.tolist(), cfg.camera_distance, cfg.camera_yaw,
                                                    cfg.camera_pitch, 0.0, 2, physicsClientId=self._cid)
        proj = pb.computeProjectionMatrixFOV(50.0, width / height, 0.02, 5.0, physicsClientId=self._cid)
        img = pb.getCameraImage(int(width), int(height), view, proj, renderer=pb.ER_TINY_RENDERER,
                                physicsClientId=self._cid)
        rgba = np.reshape(np.asarray(img[2], dtype=np.uint8), (int(height), int(width), 4))
        return np.ascontiguousarray(rgba[:, :, :3])

    def save_png(self, path: str | Path, width: int = 640, height: int = 480) -> None:
        """Render a snapshot and write it as PNG to ``path``."""
        write_png(path, self.snapshot(width, height))

    # ------------------------------------------------------------------ internals for tests and tools
    @property
    def is_reset(self) -> bool:
        """True once ``reset`` has built a world."""
        return self._wp is not None

    @property
    def cache_dir(self) -> Path:
        """Directory of the generated URDF/OBJ files (also the default place for snapshots)."""
        return self._cache_dir

    @property
    def client_id(self) -> int:
        """PyBullet physics client id (for probes in tests and benchmarks)."""
        return self._cid

    @property
    def body_ids(self) -> dict[str, Any]:
        """PyBullet ids: robot, table, fixture bodies, and the link indices that carry the peg and its tip
        (the URDF's fixed links are merged: both are link 7)."""
        return {"robot": self._robot, "table": self._table, "fixtures": list(self._fixture_ids),
                "peg_link": self._peg_link, "tip_link": self._tip_link}

    def _require_reset(self) -> None:
        if self._wp is None:
            raise RuntimeError("SimWorld: call reset() first")
