"""What the real robot has that an ideal model leaves out, in SimWorld: the tool's load-data error, torque
sensor offsets, the share of drive friction a joint torque loop leaves, the teaching errors of the hole's
axis and of its orientation about it, drive 7's rotor inertia, drive friction that grows with the load and
the printed parts' contact compliance.

Each is off by default; each test checks its physical effect in PyBullet under the in-process controller.
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pinocchio as pin
import pybullet as pb
import pytest

from eda_ros.controller.eda_controller import EdaController
from eda_ros.core import so3
from eda_ros.core.control_law import LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.realtime import single_threaded_blas
from eda_ros.core.robot_model import RobotModel
from eda_ros.primitives import Submovement
from sim_bridge import SimConfig, SimWorld
from sim_bridge.load_error import LoadError, ToolLoad, urdf_tool_load

DT = 0.001
K_TRANSLATION = 2000.0  # [N/m] stiff: the TCP stays put, the tool turns about it
PEG_MASS = 0.2  # [kg] the URDF's peg (its load data)
G = 9.81  # [m/s^2], SimConfig's default gravity


def _control(world: SimWorld, k_rot: float, seconds: float, drop: float = 0.0) -> np.ndarray:
    """Run the controller on ``world`` for ``seconds``: translational stiffness K_TRANSLATION, rotational
    ``k_rot`` [Nm/rad] about every world axis, x0 from the peg's pose, moved ``drop`` [m] down in 1 s;
    returns the last commanded joint torques [Nm]."""
    robot = RobotModel.from_urdf(world.config.urdf_path())
    z = CartesianImpedance(np.array([K_TRANSLATION] * 3 + [k_rot] * 3), np.full(6, 0.7), frame="world")
    ctrl = EdaController(robot, z, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    q, dq, _ = world.joint_state()
    ctrl.activate(q, 0.0)
    if drop:
        ctrl.add_submovement(Submovement(0.0, 1.0, np.array([0.0, 0.0, -drop])), 0.0)
    tau = np.zeros(7)
    for k in range(int(round(seconds / DT))):
        q, dq, _ = world.joint_state()
        tau = ctrl.step(q, dq, k * DT).law.tau
        world.step(tau)
    return tau


def _hold(config: SimConfig, k_rot: float, seconds: float = 3.0) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """The peg held at home, in free space, by the controller with rotational stiffness ``k_rot``
    [Nm/rad] about every world axis; returns (rotation of the peg from its start, the last measured
    joint torques [Nm], the last commanded ones [Nm])."""
    single_threaded_blas()
    with SimWorld(config) as world:
        world.reset("square", hole_dy=0.05)  # the hole out of the way: no contact
        R0 = so3.quat_to_matrix(np.asarray(world.peg_pose()[1]))
        tau = _control(world, k_rot, seconds)
        R = so3.quat_to_matrix(np.asarray(world.peg_pose()[1]))
        return R @ R0.T, world.joint_state()[2], tau


def test_urdf_load_data_are_the_peg_link() -> None:
    load = urdf_tool_load(SimConfig.from_yaml().urdf_path().read_text(encoding="utf-8"))
    assert load.mass == pytest.approx(0.2)
    assert np.allclose(load.com, [0.0, 0.0, 0.035])
    with pytest.raises(ValueError, match="no link 'tool'"):
        urdf_tool_load("<robot name='r'><link name='peg'/></robot>", "tool")


def test_load_error_forces_sum_to_the_missing_weight_and_its_moment() -> None:
    """Net force -dm g z; moment about the flange ((m + dm)(c + dc) - m c) x (-g z)."""
    err = LoadError(ToolLoad(0.2, np.array([0.0, 0.0, 0.035])), 0.1, np.array([0.02, 0.0, 0.0]), G)
    R = np.eye(3)
    forces = err.forces(np.zeros(3), R)
    assert np.allclose(sum(f for _, f in forces), [0.0, 0.0, -0.1 * G])
    lever = 0.3 * np.array([0.02, 0.0, 0.035]) - 0.2 * np.array([0.0, 0.0, 0.035])
    assert np.allclose(err.moment(R), np.cross(lever, [0.0, 0.0, -G]))
    assert not LoadError(err.model, 0.0, np.zeros(3), G).active
    with pytest.raises(ValueError, match="tool_mass_error"):
        LoadError(err.model, -0.3, np.zeros(3), G)


@pytest.mark.parametrize("mass_error, com_error", [(0.0, (0.01, 0.0, 0.0)), (0.1, (0.0, 0.02, 0.0))])
def test_load_error_tilts_a_soft_rotational_spring_by_moment_over_k(
        mass_error: float, com_error: tuple[float, ...]) -> None:
    """The peg hangs straight down, so its load data's moment about the TCP is zero; the error's moment M
    [Nm] turns it by M / K against K = 5 Nm/rad and by 20 times less against 100 Nm/rad."""
    cfg = dataclasses.replace(SimConfig.from_yaml(), tool_mass_error=mass_error, tool_com_error=com_error)
    R_home = np.diag([-1.0, 1.0, -1.0])  # the peg at home: its z along world -z (test_sim_world.py)
    moment = LoadError(ToolLoad(0.2, np.array([0.0, 0.0, 0.035])), mass_error, np.array(com_error),
                       G).moment(R_home)
    for k in (5.0, 100.0):
        turn, _, _ = _hold(cfg, k)
        rotvec = pin.log3(turn)
        assert np.allclose(rotvec, moment / k, rtol=0.05, atol=2e-5), (k, rotvec, moment / k)
    assert np.linalg.norm(moment) / 5.0 > math.radians(0.2)  # well above the square's 0.27 deg scale


def test_no_load_error_no_tilt() -> None:
    turn, _, _ = _hold(SimConfig.from_yaml(), 5.0, seconds=1.0)
    assert np.linalg.norm(pin.log3(turn)) < 1e-5


def test_torque_sensor_offset_turns_the_joint_and_the_sensor_reads_the_command() -> None:
    """An offset of 0.05 Nm at joint 7 (on the peg's axis): the joint delivers the command minus the
    offset, so a rotational spring K about the peg axis gives way by 0.05 / K rad; the sensor reads the
    command."""
    offset = (0.0,) * 6 + (0.05,)
    cfg = dataclasses.replace(SimConfig.from_yaml(), joint_torque_offset=offset)
    for k in (5.0, 20.0):
        turn, measured, commanded = _hold(cfg, k)
        yaw = pin.log3(turn)[2]
        assert abs(yaw) == pytest.approx(0.05 / k, rel=0.05)
        assert measured[6] == pytest.approx(commanded[6], abs=1e-6)


def test_friction_residual_scales_the_brakes() -> None:
    """drive_friction_residual r: a joint driven above its friction is braked by r times it."""
    friction = (2.0, 2.0, 1.1, 1.1, 0.7, 0.25, 0.25)
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), joint_coulomb_friction=friction,
                                     drive_friction_residual=0.25))
    try:
        w.reset("square")
        q0, _, _ = w.joint_state()
        model = pin.buildModelFromUrdf(str(w.config.urdf_path()))
        g = np.asarray(pin.computeGeneralizedGravity(model, model.createData(), q0))
        extra = np.zeros(7)
        extra[3] = 0.5  # above 0.25 x 1.1 Nm, below 1.1 Nm
        for _ in range(200):
            w.step(g + extra)
        q, _, _ = w.joint_state()
        assert q[3] - q0[3] > 1e-3
        assert w.drive_friction[3] == pytest.approx(-0.25 * friction[3], abs=1e-6)
    finally:
        w.close()


def test_hole_tilt_turns_the_fixture_and_the_depth_axis() -> None:
    tilt = (0.01, -0.02)
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), hole_tilt=tilt))
    try:
        w.reset("square", hole_yaw=0.3)
        cx, sx, cy, sy = math.cos(0.01), math.sin(0.01), math.cos(-0.02), math.sin(-0.02)
        Rx = np.array([[1, 0, 0], [0, cx, -sx], [0, sx, cx]])
        Ry = np.array([[cy, 0, sy], [0, 1, 0], [-sy, 0, cy]])
        Rz = np.array([[math.cos(0.3), -math.sin(0.3), 0], [math.sin(0.3), math.cos(0.3), 0], [0, 0, 1]])
        R = w.hole_rotation()
        assert np.allclose(R, Ry @ Rx @ Rz, atol=1e-12)
        for body in w.body_ids["fixtures"]:
            _, quat = pb.getBasePositionAndOrientation(body, physicsClientId=w.client_id)
            assert np.allclose(np.reshape(pb.getMatrixFromQuaternion(quat), (3, 3)), R, atol=1e-6)
        hole, _ = w.hole_frame()
        tip, _ = w.peg_pose()
        assert w.insertion_depth() == pytest.approx(float(np.dot(hole - tip, R[:, 2])))
    finally:
        w.close()
    with pytest.raises(ValueError, match="hole_tilt"):
        dataclasses.replace(SimConfig.from_yaml(), hole_tilt=(0.1, 0.0))


def test_hole_yaw_error_turns_the_fixture_about_its_axis_beyond_the_reset_yaw() -> None:
    """The fixture's bodies turn about the hole axis by the reset's yaw plus ``hole_yaw_error``; the entry
    centre and the depth axis stay where they were."""
    error = 0.035
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), hole_yaw_error=error))
    try:
        w.reset("square", hole_dx=0.001, hole_yaw=0.1)
        c, s = math.cos(0.1 + error), math.sin(0.1 + error)
        R = np.array([[c, -s, 0.0], [s, c, 0.0], [0.0, 0.0, 1.0]])
        assert np.allclose(w.hole_rotation(), R, atol=1e-12)
        for body in w.body_ids["fixtures"]:
            _, quat = pb.getBasePositionAndOrientation(body, physicsClientId=w.client_id)
            assert np.allclose(np.reshape(pb.getMatrixFromQuaternion(quat), (3, 3)), R, atol=1e-6)
        hole, _ = w.hole_frame()
        assert np.allclose(hole, np.array(w.config.hole_position) + [0.001, 0.0, 0.0], atol=1e-12)
    finally:
        w.close()
    with pytest.raises(ValueError, match="hole_yaw_error"):
        dataclasses.replace(SimConfig.from_yaml(), hole_yaw_error=0.2)


def _with_drive7_inertia(model: pin.Model, extra: float) -> pin.Model:
    """``model`` with ``extra`` [kg m^2] about joint 7's axis at link 7's centre of mass and the other two
    raised to half of it if smaller, as SimWorld does."""
    out = model.copy()
    Y = out.inertias[7]
    inertia = Y.inertia.copy()
    inertia[2, 2] += extra
    inertia[0, 0] = inertia[1, 1] = max(inertia[0, 0], inertia[1, 1], 0.5 * inertia[2, 2])
    out.inertias[7] = pin.Inertia(Y.mass, Y.lever, inertia)
    return out


@pytest.mark.parametrize("extra", [0.0, 0.06])
def test_drive7_inertia_error_slows_joint_7_by_the_added_inertia(extra: float) -> None:
    """A torque step of 0.1 Nm at joint 7 from rest (gravity compensated): after 10 ms the joints move
    as M^-1 tau t of the model with ``extra`` kg m^2 more about joint 7's axis (the URDF's link 7 carries
    0.031, 0.03 of it drive 7's rotor): joint 7 about 1 / (1 + extra / 0.031) as fast as without it."""
    w = SimWorld(dataclasses.replace(SimConfig.from_yaml(), drive7_inertia_error=extra))
    try:
        w.reset("square")
        model = pin.buildModelFromUrdf(str(w.config.urdf_path()))
        data = model.createData()
        step = np.zeros(7)
        step[6] = 0.1
        for _ in range(10):
            q, _, _ = w.joint_state()
            w.step(np.asarray(pin.computeGeneralizedGravity(model, data, q)) + step)
        q, dq, _ = w.joint_state()
        heavier = _with_drive7_inertia(model, extra)
        expected = np.linalg.solve(pin.crba(heavier, heavier.createData(), q), step) * 0.01
        assert np.allclose(dq, expected, rtol=0.02, atol=1e-5), (dq, expected)
        if extra:
            unchanged = np.linalg.solve(pin.crba(model, data, q), step) * 0.01
            assert dq[6] < 0.6 * unchanged[6]
    finally:
        w.close()


LOAD_FRICTION = (2.0, 2.0, 1.1, 1.1, 0.7, 0.25, 0.25)  # [Nm] F_c per joint


def _joint4_after(config: SimConfig, q0: np.ndarray, extra: float, steps: int = 200) -> tuple[float, float]:
    """Joint 4 from rest at ``q0`` under its gravity torque (Pinocchio's, the other joints' too) plus
    ``extra`` [Nm] for ``steps`` steps: (how far it turned [rad], its brake's torque in the last step
    [Nm])."""
    with SimWorld(config) as w:
        w.reset("square", hole_dy=0.05, q0=q0)
        model = pin.buildModelFromUrdf(str(w.config.urdf_path()))
        tau = np.asarray(pin.computeGeneralizedGravity(model, model.createData(), q0)).copy()
        tau[3] += extra
        for _ in range(steps):
            w.step(tau)
        q, _, _ = w.joint_state()
        return float(q[3] - q0[3]), float(w.drive_friction[3])


def test_load_dependent_friction_grows_with_the_torque_the_drive_applies() -> None:
    """mu_L 0.2 at joint 4 (Hamon et al. 2011: F_c + mu_L |tau|). A torque e beyond gravity g in its
    direction moves the joint once e > F_c + mu_L |g + e|, at e* = (F_c + mu_L |g|) / (1 - mu_L): the
    brake holds at 0.9 e* and slides at 1.1 e*, braking by F_c + mu_L |g + e|. Joint 4 turned to -0.8 rad
    carries 15.6 Nm of gravity instead of 10.9 at home: the 1.1 e* that moves it at home is held there."""
    coefficient = (0.0, 0.0, 0.0, 0.2, 0.0, 0.0, 0.0)
    base = dataclasses.replace(SimConfig.from_yaml(), joint_coulomb_friction=LOAD_FRICTION)
    cfg = dataclasses.replace(base, joint_friction_load_coefficient=coefficient)
    model = pin.buildModelFromUrdf(str(cfg.urdf_path()))
    home = np.array(cfg.q_home)
    stretched = home.copy()
    stretched[3] = -0.8
    thresholds = []
    for q0 in (home, stretched):
        g = float(pin.computeGeneralizedGravity(model, model.createData(), q0)[3])
        threshold = (LOAD_FRICTION[3] + 0.2 * abs(g)) / 0.8
        thresholds.append(threshold)
        held, _ = _joint4_after(cfg, q0, 0.9 * threshold)
        assert abs(held) < 1e-4, (q0[3], held)
        moved, brake = _joint4_after(cfg, q0, 1.1 * threshold)
        assert moved > 1e-3, (q0[3], moved)
        assert brake == pytest.approx(-(LOAD_FRICTION[3] + 0.2 * abs(g + 1.1 * threshold)), abs=1e-6)
        moved_without, brake_without = _joint4_after(base, q0, 0.9 * threshold)
        assert moved_without > 1e-3 and brake_without == pytest.approx(-LOAD_FRICTION[3], abs=1e-6)
    assert 0.9 * thresholds[1] > 1.1 * thresholds[0]
    held, _ = _joint4_after(cfg, stretched, 1.1 * thresholds[0])
    assert abs(held) < 1e-4


@pytest.mark.parametrize("coefficient, calls", [(0.0, 1), (0.05, 2)])
def test_load_dependent_friction_costs_one_motor_call_per_step_only_when_on(
        monkeypatch: pytest.MonkeyPatch, coefficient: float, calls: int) -> None:
    cfg = dataclasses.replace(SimConfig.from_yaml(), joint_coulomb_friction=LOAD_FRICTION,
                              joint_friction_load_coefficient=(coefficient,) * 7)
    with SimWorld(cfg) as w:
        w.reset("square")
        counted = []
        original = pb.setJointMotorControlArray

        def counting(*args: object, **kwargs: object) -> object:
            counted.append(args[2])
            return original(*args, **kwargs)

        monkeypatch.setattr(pb, "setJointMotorControlArray", counting)
        for _ in range(10):
            w.step(np.zeros(7))
        assert len(counted) == 10 * calls
    with pytest.raises(ValueError, match="joint_friction_load_coefficient"):
        dataclasses.replace(SimConfig.from_yaml(), joint_friction_load_coefficient=(0.6,) * 7)


def _press_on_top(config: SimConfig, force: float) -> tuple[float, int, float]:
    """The square peg's tip pressed on the fixture's flat top by a vertical spring of K_TRANSLATION
    stretched to about ``force`` [N]; after 3 s: (largest penetration [m], contact points, their normal
    force [N])."""
    single_threaded_blas()
    with SimWorld(config) as world:
        world.reset("square", hole_dy=0.05)  # the tip over the flat top beside the hole
        drop = float(world.peg_pose()[0][2] - world.hole_frame()[0][2]) + force / K_TRANSLATION
        _control(world, 100.0, 3.0, drop)
        points = world.contact_points()
        return world.contact_penetration(), len(points), sum(pt[9] for pt in points)


@pytest.mark.parametrize("k", [1e5, 3e5])
def test_contact_stiffness_lets_the_peg_sink_by_force_over_the_points_stiffness(k: float) -> None:
    """A soft contact of k per point: the peg's face pressed on a flat with F sinks F / (n k) deeper than
    with the rigid contact, n the contact points sharing F."""
    rigid = SimConfig.from_yaml()
    soft = dataclasses.replace(rigid, contact_stiffness=k, contact_damping=2.0 * math.sqrt(k * PEG_MASS))
    pen_rigid, _, _ = _press_on_top(rigid, 10.0)
    pen, n, force = _press_on_top(soft, 10.0)
    assert n == 4 and force == pytest.approx(10.0, rel=0.05)
    assert pen - pen_rigid == pytest.approx(force / (n * k), rel=0.1)


def test_a_contact_damping_needs_a_contact_stiffness() -> None:
    with pytest.raises(ValueError, match="contact_damping"):
        SimConfig.from_yaml().replaced({"contact_damping": 100.0})
