"""SimWorld (PyBullet): hole geometry probes, straight insertion, determinism, input checks, rendering."""

from __future__ import annotations

import dataclasses
import math
import struct
import zlib
from pathlib import Path

import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest
from numpy.typing import NDArray

from sim_bridge import SimConfig, SimWorld
from sim_bridge.push import StraightPush
from sim_bridge.workpieces import rotation_to_quat_xyzw

NAMES = ("square", "hexagon", "circle", "triangle")
STYLES = ("prisms", "boxes")
PROBE_HALF = np.array([1e-4, 1e-3, 1e-4])  # [m] thin probe box: x along the face normal
# [m] rounds the probe corners: the corner reaches (sqrt(2) - 1) * margin less far at 45 deg
PROBE_MARGIN = 1e-5


@pytest.fixture(scope="module")
def config() -> SimConfig:
    return SimConfig.from_yaml()


@pytest.fixture(scope="module")
def world(config: SimConfig) -> SimWorld:
    w = SimWorld(config)
    yield w
    w.close()


def _probe_distance(w: SimWorld, pos: np.ndarray, rot: np.ndarray) -> tuple[float, np.ndarray]:
    """Smallest signed distance [m] from a thin probe box at (pos, rot) to the fixture, and its normal."""
    cid = w.client_id
    shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=PROBE_HALF.tolist(), physicsClientId=cid)
    body = pb.createMultiBody(0.0, shape, basePosition=pos.tolist(),
                              baseOrientation=rotation_to_quat_xyzw(rot).tolist(), physicsClientId=cid)
    pb.changeDynamics(body, -1, collisionMargin=PROBE_MARGIN, physicsClientId=cid)
    best = (math.inf, np.zeros(3))
    for f in w.body_ids["fixtures"]:
        for c in pb.getClosestPoints(body, f, 0.01, physicsClientId=cid):
            if c[8] < best[0]:
                best = (c[8], -np.array(c[7]))
    pb.removeBody(body, physicsClientId=cid)
    return best


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("name", NAMES)
def test_hole_geometry_probed(config: SimConfig, name: str, style: str) -> None:
    """Every wall face at the hole apothem within 5 um at four depths, every chamfer face at 45 deg in
    place, the flat top and the floor where specified (hole turned by 0.3 rad to exercise the yaw)."""
    w = SimWorld(dataclasses.replace(config, fixture_shapes=style))
    yaw = 0.3
    w.reset(name, hole_dx=0.004, hole_dy=-0.003, hole_yaw=yaw)
    wp = w.workpiece
    hp, _ = w.hole_frame()
    Rh = w.hole_rotation()
    a, c = wp.hole_apothem, wp.chamfer
    ez = np.array([0.0, 0.0, 1.0])
    for k, th in enumerate(wp.face_normal_angles):
        n = Rh @ np.array([math.cos(th), math.sin(th), 0.0])
        t = np.cross(ez, n)
        rot = np.stack([n, t, ez], axis=1)
        for z in (-0.002, -0.010, -0.020, -0.033):
            dist, normal = _probe_distance(w, hp + (a - 5e-4) * n + z * ez, rot)
            face = a - 5e-4 + PROBE_HALF[0] + dist
            assert abs(face - a) < 5e-6, f"{name} side {k} z={z}: wall face at {face} m, spec {a} m"
            assert float(normal @ n) > 0.999
        # chamfer: probe centred on the hole edge line at mid-chamfer height
        dist, normal = _probe_distance(w, hp + a * n - 0.5 * c * ez, rot)
        expected = ((0.5 * c - PROBE_HALF[0] - PROBE_HALF[2]) / math.sqrt(2.0)
                    + (math.sqrt(2.0) - 1) * PROBE_MARGIN)
        # presence and placement only: Bullet's closest-point query between the probe corner and the 45 deg
        # face lands up to ~0.1 mm off on some faces (GJK on edge-face), so 0.15 mm / 15 deg here
        assert abs(dist - expected) < 1.5e-4, f"{name} side {k}: chamfer distance {dist}, expected {expected}"
        assert float(normal @ (n - ez)) / math.sqrt(2.0) > math.cos(math.radians(15.0))
        # flat top surface 1 mm above it, halfway across the top
        dist, normal = _probe_distance(w, hp + (a + c + 0.5 * wp.wall_thickness) * n + 1e-3 * ez, rot)
        assert abs(dist - (1e-3 - PROBE_HALF[2])) < 5e-6
        assert float(normal @ ez) < -0.999
    dist, _ = _probe_distance(w, hp - (wp.hole_depth - 1e-3) * ez, np.eye(3))
    assert abs(dist - (1e-3 - PROBE_HALF[2])) < 5e-6
    w.close()


@pytest.mark.parametrize("name", NAMES)
def test_peg_faces_and_clearance_at_home(world: SimWorld, name: str) -> None:
    """The peg, moved into the hole with its faces aligned, clears every wall by clearance/2 (+- 5 um)."""
    world.reset(name)
    wp = world.workpiece
    cid = world.client_id
    ids = world.body_ids
    hp, _ = world.hole_frame()
    q_tip = np.array([0.0, 1.0, 0.0, 0.0])  # rotation pi about y: the home orientation
    R = np.diag([-1.0, 1.0, -1.0])
    shape_data = pb.getCollisionShapeData(ids["robot"], ids["peg_link"], physicsClientId=cid)[0]
    assert shape_data[2] in (pb.GEOM_BOX, pb.GEOM_MESH)
    # a free copy of the peg collision geometry, placed with its tip 20 mm deep
    if shape_data[2] == pb.GEOM_BOX:
        shape = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=(np.array(shape_data[3]) / 2).tolist(),
                                        collisionFramePosition=[0, 0, 0.035], physicsClientId=cid)
    else:
        shape = pb.createCollisionShape(pb.GEOM_MESH, fileName=shape_data[4].decode(), physicsClientId=cid)
    flange = hp + np.array([0, 0, -0.020]) + R @ np.array([0, 0, -0.07])
    peg = pb.createMultiBody(0.0, shape, basePosition=flange.tolist(), baseOrientation=q_tip.tolist(),
                             physicsClientId=cid)
    gaps = []
    for f in ids["fixtures"]:
        gaps += [c[8] for c in pb.getClosestPoints(peg, f, 0.002, physicsClientId=cid)]
    pb.removeBody(peg, physicsClientId=cid)
    assert min(gaps) == pytest.approx(0.5 * wp.clearance, abs=5e-6)


@pytest.mark.parametrize("style", STYLES)
@pytest.mark.parametrize("name", NAMES)
def test_straight_push_inserts_to_full_depth(config: SimConfig, name: str, style: str) -> None:
    w = SimWorld(dataclasses.replace(config, fixture_shapes=style))
    w.reset(name)
    ctl = StraightPush(w)
    ctl.run(ctl.duration + 0.4)
    wp = w.workpiece
    depth = w.insertion_depth()
    assert depth == pytest.approx(wp.hole_depth, abs=1e-4), f"{name}/{style}: stuck at {depth * 1e3:.3f} mm"
    assert w.max_penetration() <= 1e-4
    _, dq, _ = w.joint_state()
    assert np.all(np.abs(dq) < 0.05)
    wrench = w.contact_wrench()
    # at rest on the floor the spring pushes K * overshoot = 2000 N/m * 5 mm = 10 N down
    assert wrench[2] == pytest.approx(10.0, abs=1.0)
    assert np.linalg.norm(wrench[:2]) < 2.0
    tip, _ = w.peg_pose()
    hp, _ = w.hole_frame()
    assert np.linalg.norm((tip - hp)[:2]) < 0.5 * wp.clearance + 1e-5
    w.close()


def _drag(world: SimWorld, top: float = 0.0) -> NDArray[np.float64]:
    """Press the peg onto the surface ``top`` [m] above the fixture's top (~9 N) and drag it along +x at
    20 mm/s: the mean contact wrench on the peg over the last 0.2 s."""
    ctl = StraightPush(world, overshoot=-0.0305)  # set point 4.5 mm below the top surface: ~9 N
    ctl.run(ctl.duration + 0.3)
    assert world.insertion_depth() == pytest.approx(-top, abs=1e-4)
    x0 = world.peg_pose()[0][0]
    wrenches = []
    for i in range(300):
        ctl.offset = np.array([i * 0.02e-3, 0.0, 0.0])  # 20 mm/s
        world.step(ctl.torque())
        if i >= 100:
            wrenches.append(world.contact_wrench())
    assert world.peg_pose()[0][0] - x0 > 2e-3
    return np.mean(wrenches, axis=0)


@pytest.mark.parametrize("surface", ["fixture", "plate"])
def test_friction_opposes_sliding(world: SimWorld, surface: str) -> None:
    """Peg pressed onto the flat top and dragged along +x: friction on the peg points along -x, ~mu * N.
    "plate": on a 0.5 mm plate laid on the top after the robot was loaded, so Bullet pairs the bodies in
    the other order (the contact wrench must not depend on it)."""
    world.reset("square", hole_dx=0.035)
    top = 0.0
    if surface == "plate":
        top = 5e-4
        cid = world.client_id
        hp, _ = world.hole_frame()
        half = [0.01, 0.03, 0.5 * top]
        col = pb.createCollisionShape(pb.GEOM_BOX, halfExtents=half, physicsClientId=cid)
        plate = pb.createMultiBody(0.0, col, basePosition=[hp[0] - 0.03, hp[1], hp[2] + 0.5 * top],
                                   physicsClientId=cid)
        pb.changeDynamics(plate, -1, lateralFriction=1.0, physicsClientId=cid)
    w = _drag(world, top)
    mu = world.config.lateral_friction
    assert world.lateral_friction == mu
    assert w[2] > 5.0
    assert w[0] < 0.0
    assert -w[0] == pytest.approx(mu * w[2], rel=0.1)


def test_contact_friction_drawn_per_trial(config: SimConfig) -> None:
    """lateral_friction_spread: each reset draws the coefficient from mu +- spread by its seed (the same
    seed, the same coefficient), and the peg slides with that coefficient; a spread above mu is refused."""
    world = SimWorld(config.replaced({"lateral_friction": 0.3, "lateral_friction_spread": 0.2}))
    try:
        drawn: dict[int, float] = {}
        for seed in (3, 4, 3):
            world.reset("square", hole_dx=0.035, seed=seed)
            drawn.setdefault(seed, world.lateral_friction)
            assert world.lateral_friction == drawn[seed]
            assert 0.1 <= world.lateral_friction <= 0.5
            w = _drag(world)
            assert -w[0] == pytest.approx(world.lateral_friction * w[2], rel=0.1)
        assert abs(drawn[3] - drawn[4]) > 0.02
    finally:
        world.close()
    with pytest.raises(ValueError, match="lateral_friction_spread: at most lateral_friction"):
        config.replaced({"lateral_friction": 0.1, "lateral_friction_spread": 0.2})


def test_home_pose_and_frames(world: SimWorld) -> None:
    world.reset("hexagon")
    tip, quat = world.peg_pose()
    hp, hq = world.hole_frame()
    assert np.allclose(hq, [0, 0, 0, 1])
    R = np.array(pb.getMatrixFromQuaternion(quat.tolist())).reshape(3, 3)
    assert R[:, 2] @ np.array([0, 0, -1.0]) > 1 - 1e-9
    assert np.allclose(tip[:2], hp[:2], atol=1e-6)
    assert 0.03 <= tip[2] - hp[2] <= 0.05
    assert world.insertion_depth() == pytest.approx(-(tip[2] - hp[2]))
    model = pin.buildModelFromUrdf(str(world.config.urdf_path()))
    data = model.createData()
    q, dq, tau = world.joint_state()
    assert np.allclose(q, world.config.q_home) and np.all(dq == 0) and np.all(tau == 0)
    pin.framesForwardKinematics(model, data, q)
    oMtip = data.oMf[model.getFrameId("peg_tip")]
    assert np.allclose(oMtip.translation, tip, atol=1e-6)
    assert np.allclose(oMtip.rotation, R, atol=1e-6)
    sv = np.linalg.svd(pin.computeFrameJacobian(model, data, q, model.getFrameId("peg_tip"),
                                                pin.LOCAL_WORLD_ALIGNED), compute_uv=False)
    assert sv[0] / sv[-1] < 15.0


def test_gravity_compensation_holds_still(world: SimWorld) -> None:
    world.reset("square")
    model = pin.buildModelFromUrdf(str(world.config.urdf_path()))
    data = model.createData()
    tip0, _ = world.peg_pose()
    for _ in range(500):
        q, _, _ = world.joint_state()
        world.step(pin.computeGeneralizedGravity(model, data, q))
    assert np.linalg.norm(world.peg_pose()[0] - tip0) < 1e-6
    assert world.time == pytest.approx(0.5)


def _trajectory(config: SimConfig, seed: int, n: int = 400) -> tuple[np.ndarray, np.ndarray]:
    w = SimWorld(config)
    w.reset("circle", hole_dx=0.001, seed=seed)
    rng = np.random.default_rng(11)
    ctl = StraightPush(w, speed=0.05)
    qs, taus = [], []
    for _ in range(n):
        w.step(ctl.torque() + rng.normal(0.0, 0.5, 7))
        q, dq, tau = w.joint_state()
        qs.append(np.concatenate([q, dq]))
        taus.append(tau)
    w.close()
    return np.array(qs), np.array(taus)


def test_lockstep_determinism(config: SimConfig) -> None:
    cfg = dataclasses.replace(config, torque_noise_std=0.05)
    a_q, a_t = _trajectory(cfg, seed=5, n=1400)
    b_q, b_t = _trajectory(cfg, seed=5, n=1400)
    assert np.array_equal(a_q, b_q) and np.array_equal(a_t, b_t)
    _, c_t = _trajectory(cfg, seed=6, n=10)
    assert not np.array_equal(a_t[:10], c_t)


@pytest.mark.parametrize("bad", [[0.0] * 6, [0.0] * 8, [np.nan] + [0.0] * 6, [np.inf] + [0.0] * 6,
                                 ["x"] * 7, np.zeros((7, 1)), np.array([0.0] * 6 + [np.nan]),
                                 np.array([-np.inf] + [0.0] * 6)])
def test_bad_torque_rejected(world: SimWorld, bad: object) -> None:
    world.reset("square")
    with pytest.raises(ValueError, match="tau"):
        world.step(bad)  # type: ignore[arg-type]
    assert world.time == 0.0


def test_torque_clamped_to_effort_limits(world: SimWorld) -> None:
    world.reset("square")
    lim = world.effort_limits
    assert np.allclose(lim, [320, 320, 176, 176, 110, 40, 40])
    world.step(np.zeros(7))
    assert not world.torque_clamped
    world.step(np.array([0, 0, 0, 0, 0, 0, 1000.0]))
    assert world.torque_clamped
    _, _, tau = world.joint_state()
    assert tau[6] == 40.0


def test_invalid_reset_arguments(world: SimWorld) -> None:
    with pytest.raises(ValueError, match="workpiece"):
        world.reset("octagon")
    with pytest.raises(ValueError, match="hole_dx"):
        world.reset("square", hole_dx=float("nan"))
    with pytest.raises(ValueError, match="q0"):
        world.reset("square", q0=[0.0] * 6)
    with pytest.raises(ValueError, match="timestep"):
        SimConfig(timestep=-1.0)
    with pytest.raises(ValueError, match="unknown"):
        SimConfig.from_values({"time_step": 0.001})


def test_snapshot_and_png(world: SimWorld, tmp_path: Path) -> None:
    world.reset("triangle")
    img = world.snapshot(96, 64)
    assert img.shape == (64, 96, 3) and img.dtype == np.uint8
    assert img.std() > 5.0
    path = tmp_path / "snap.png"
    world.save_png(path, 96, 64)
    raw = path.read_bytes()
    assert raw[:8] == b"\x89PNG\r\n\x1a\n"
    w, h = struct.unpack(">II", raw[16:24])
    assert (w, h) == (96, 64)
    idat = raw[raw.index(b"IDAT") + 4:raw.index(b"IEND") - 8]
    rows = np.frombuffer(zlib.decompress(idat), dtype=np.uint8).reshape(64, 1 + 96 * 3)
    assert np.array_equal(rows[:, 1:].reshape(64, 96, 3), world.snapshot(96, 64))
