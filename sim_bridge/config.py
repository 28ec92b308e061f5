"""The parameters of the simulator (:class:`SimConfig`) and of its ROS node (:class:`SimNodeConfig`), and
``config/sim_bridge.yaml``, a ROS params file of the ``sim_bridge`` node holding overrides of both.

ROS-free: the in-process trial and the campaign read the same file as the node. SI units; positions in
the world frame (robot base at the origin, z up).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Any, Self

from eda_ros.config_paths import config_dir, config_file
from eda_ros.core.realtime import WAKE_SLICE
from eda_ros.core.robot_model import default_urdf_path
from eda_ros.params import Config, Schema, param

#: The node (and ROS params section) name of the simulator.
NODE_NAME = "sim_bridge"
#: Largest hole offset from the nominal position along x and y accepted by ``reset`` [m].
MAX_HOLE_OFFSET = 0.1


def default_config_path() -> Path:
    """``sim_bridge.yaml`` in the config directory (source tree or share dir, ``eda_ros.config_paths``)."""
    return config_file("sim_bridge.yaml")


@dataclass(frozen=True)
class SimConfig(Config):
    """Simulation settings of ``SimWorld``, validated on construction."""

    COMPONENT = NODE_NAME

    timestep: float = param(0.001, "fixed physics step (1 kHz, as the iiwa FRI loop)", "s", 1e-5, 0.01)
    solver_iterations: int = param(
        50, "PGS iterations per step: box-box contact stable, peak penetration < 0.1 mm", "", 1, 10000
    )
    # Bullet keeps persistent contact points until they drift this far (its default 0.02). With 0.02 stale
    # points (e.g. with the 45 deg chamfer normal) survive while the peg slides down and jam mesh pegs at
    # the chamfer; 0.001 and 0.0001 let all four pegs insert (test/test_sim_world.py). 0.0001 also keeps
    # the walls 0.07-0.1 mm away out of the manifold: circle 62 -> 4 contacts, 394 -> 115 us/step
    # (bench/sim_step.py).
    contact_breaking_threshold: float = param(
        0.0001, "distance at which Bullet drops a persistent contact point", "m", 1e-5, 0.02
    )
    gravity: float = param(9.81, "gravity along -z", "m/s^2", 0.0)
    urdf: str = param(
        "",
        "robot URDF, absolute or relative to the config directory; empty = the shipped iiwa 14 "
        "(the peg geometry is inserted per workpiece)",
    )
    workpieces_file: str = param(
        "workpieces.yaml", "the workpieces, absolute or relative to the config directory"
    )
    hole_position: tuple[float, ...] = param(
        [0.58, 0.0, 0.15], "nominal hole entry centre (top surface) in the world", "m", length=3
    )
    # Home: peg vertical (tip z = world -z, tip x = world -x), tip 40 mm above the nominal hole entry,
    # arm in the x-z plane, elbow up, cond(J_tip) = 8.3, joint 4 at -90 deg (0.53 rad from its limit).
    # Obtained offline with `python -m sim_bridge.home_pose` (Pinocchio Gauss-Newton IK on joints 2, 4, 6, 7).
    q_home: tuple[float, ...] = param(
        [0.0, 0.765942938, 0.0, -1.568784421, 0.0, 0.806865295, 0.0],
        "home joint positions: peg vertical, tip 40 mm above the nominal hole entry",
        "rad",
        length=7,
    )
    table_half_extents: tuple[float, ...] = param(
        [0.3, 0.4, 0.025], "table box; its top carries the fixture", "m", 1e-4, 10.0, 3
    )
    # PLA on PLA ~0.3; set on the peg, the fixture's is 1 (Bullet multiplies the pair's coefficients).
    # The campaign runs with a value fitted to the real robot (config/campaign.yaml, simulator:)
    lateral_friction: float = param(0.3, "Coulomb coefficient peg-fixture/table", "", 0.0, 10.0)
    # A real campaign's contact friction varies from trial to trial (where the peg touches, wear of the
    # printed parts over thousands of insertions); each reset draws the coefficient from this range.
    lateral_friction_spread: float = param(
        0.0,
        "per trial: the coefficient drawn uniformly from lateral_friction +- this (seeded by reset(seed)), "
        "0 = fixed",
        "",
        0.0,
        10.0,
    )
    # The printed parts' contact is not rigid: FDM layer ridges and the PLA under them give way. PLA's
    # modulus (about 3.5 GPa, manufacturers' datasheets) makes a solid line contact stiffer than 1e7 N/m;
    # the ridges' asperities are far softer, and nothing published measures them, so a value is an
    # assumption (docs/benchmarks.md measures what it does). PyBullet's soft contact on the peg
    # (changeDynamics contactStiffness, contactDamping): the contact force is this spring and damper
    # on the penetration. 0 = Bullet's rigid contact.
    contact_stiffness: float = param(
        0.0,
        "peg-fixture/table contact stiffness per contact point (a face on a flat rests on 4), 0 = rigid "
        "(Bullet's default)",
        "N/m",
        0.0,
        1e9,
    )
    contact_damping: float = param(
        0.0, "peg-fixture/table contact damping, with contact_stiffness (e.g. 2 sqrt(k m) with the "
        "peg's mass)", "N s/m", 0.0, 1e7
    )
    torque_noise_std: float = param(
        0.0, "std of Gaussian joint torque sensor noise (seeded by reset(seed)), 0 = none", "Nm", 0.0, 100.0
    )
    # Friction in each joint's drive, on the motor side of the joint torque sensors: the sensors
    # (tau_measured) read the torque after it. 0 = ideal drives.
    joint_coulomb_friction: tuple[float, ...] = param(
        [0.0] * 7, "per joint drive: a stiction brake of this size", "Nm", 0.0, 1e3, 7
    )
    joint_viscous_friction: tuple[float, ...] = param(
        [0.0] * 7, "per joint drive: viscous friction", "Nm s/rad", 0.0, 1e3, 7
    )
    # A drive's friction changes with its temperature and load over a campaign of hours; each reset
    # scales every joint's Coulomb and viscous friction by one factor drawn from 1 +- this.
    joint_friction_spread: float = param(
        0.0,
        "per trial: the drive friction times a factor drawn uniformly from 1 +- this (seeded by "
        "reset(seed)), 0 = fixed",
        "",
        0.0,
        1.0,
    )
    # A harmonic drive's Coulomb friction grows with the torque it transmits (the tooth and bearing
    # loads grow with it): tau_f = (F_c + mu_L |tau_L|) sign(dq) (M. Hamon, M. Gautier, P. Garrec, "New dry
    # friction model with load- and velocity-dependence and dynamic identification of multi-DOF robots",
    # ICRA 2011; A. C. Bittencourt, S. Gunnarsson, "Static friction in a robot joint - modeling and
    # identification of load and temperature effects", J. Dyn. Sys. Meas. Control 134(5), 2012). Here
    # tau_L is the torque the drive puts through its gear in the step: the command after clamping, less
    # the viscous loss and the sensor offset, its gravity compensation and the impedance's push against a
    # contact included. It is known before the step, so the brake of the step follows it without a loop;
    # the output-side torque differs from it by the friction itself. joint_coulomb_friction is F_c;
    # joint_friction_spread's factor and drive_friction_residual scale the sum. No figure for the iiwa's
    # drives is known: the values tried are assumptions (below 1, so a drive can always break free).
    # 0 = friction independent of the load.
    joint_friction_load_coefficient: tuple[float, ...] = param(
        [0.0] * 7,
        "per joint drive: the stiction brake grows by this times |the torque the drive applies| in each "
        "step, mu_L",
        "",
        0.0,
        0.5,
        7,
    )
    # An iiwa in joint-torque-controlled impedance mode closes a torque loop on its output-side sensors,
    # which compensates most of the motor-side friction: torque feedback of gain K_T scales the motor
    # friction felt at the link, like the motor inertia, by 1/(1 + K_T) (Albu-Schaeffer, Ott, Hirzinger,
    # "A unified passivity-based control framework for position, torque and impedance control of flexible
    # joint robots", IJRR 26(1), 2007, Sec. 3). KUKA publishes no K_T for the iiwa: a fitted value.
    drive_friction_residual: float = param(
        1.0,
        "share of the drive friction (Coulomb and viscous) the robot's joint torque loop leaves at the "
        "output, 1/(1 + K_T); 1 = the friction as given",
        "",
        0.0,
        1.0,
    )
    # The controller compensates the tool's gravity with its load data (here the URDF's peg: 0.2 kg, its
    # centre of mass 35 mm out along the flange axis). A real tool differs from its load data by what the
    # data left out or got wrong (cables, screws, an adapter; KUKA's load data determination has its own
    # error); the difference is an unmodelled gravity wrench on the flange, which a soft rotational spring
    # turns into a tilt of about (moment / K). 0 = the load data are the tool.
    tool_mass_error: float = param(
        0.0, "real tool mass minus the mass of the controller's load data", "kg", -0.2, 2.0
    )
    tool_com_error: tuple[float, ...] = param(
        [0.0] * 3,
        "real tool centre of mass minus the load data's, in the flange (peg link) frame, z along the peg",
        "m",
        -0.1,
        0.1,
        3,
    )
    # Each joint torque sensor reads the link-side torque plus its offset; the torque loop drives the
    # reading to the command, so the joint delivers the command minus the offset. No source for the
    # iiwa's offsets is checked here: the values tried (0.3 Nm, docs/benchmarks.md) are assumptions, to
    # be replaced by the datasheet's torque accuracy or a measurement with the robot at rest.
    joint_torque_offset: tuple[float, ...] = param(
        [0.0] * 7,
        "per joint: torque sensor offset; the joint delivers the command minus it, the sensor reads the "
        "command",
        "Nm",
        -10.0,
        10.0,
        7,
    )
    # A drive's motor inertia J_m reaches the link as N^2 J_m (gear ratio N), most of the wrist's inertia
    # about A; the URDF's link 7 carries 0.03 kg m^2 for drive 7 (PyBullet has no armature). KUKA
    # publishes neither N nor J_m: the simulated robot's value may differ from the controller's model by
    # this much (added about joint 7's axis in the simulator only).
    drive7_inertia_error: float = param(
        0.0,
        "drive 7's reflected rotor inertia in the simulated robot minus the controller's model's (the "
        "URDF's link 7: 0.03)",
        "kg m^2",
        -0.03,
        0.5,
    )
    # The hole's axis as built differs from the tool axis the final pose was taught with: the fixture
    # (and the hole in it) is turned about the hole entry centre, first about world x, then about world y,
    # while the taught pose stays where it was. 0 = the hole exactly as taught.
    hole_tilt: tuple[float, ...] = param(
        [0.0, 0.0],
        "teaching error of the hole axis: fixture turned about the entry centre's world x, then y",
        "rad",
        -0.05,
        0.05,
        2,
    )
    # The hole's orientation about its axis as built differs from the orientation the final pose was
    # taught with: the fixture (and the hole in it) turned about the hole axis by this much more than a
    # reset's hole_yaw, the taught pose unchanged. A square hole with the square peg's 0.07 mm gap per side
    # admits +-0.27 deg; a fixture placed on the table by hand (the +-3 mm grid of Algorithm 1's
    # experiment moves it to 49 points) easily carries a degree or two. No measurement of the authors'
    # setup is known: the values tried are assumptions. 0 = the hole turned as taught.
    hole_yaw_error: float = param(
        0.0,
        "teaching error of the hole's orientation: fixture turned about the hole axis by this beyond the "
        "reset's hole_yaw",
        "rad",
        -0.1,
        0.1,
    )
    track_penetration: bool = param(
        True, "record the max penetration at every step (one getContactPoints call per step)"
    )
    camera_distance: float = param(
        0.45, "TinyRenderer camera distance from the target (the hole entry)", "m", 1e-3, 100.0
    )
    camera_yaw: float = param(50.0, "TinyRenderer camera yaw", "deg", -360.0, 360.0)
    camera_pitch: float = param(-25.0, "TinyRenderer camera pitch", "deg", -90.0, 90.0)
    cache_dir: str = param("", "generated URDF/OBJ files; empty = <tmp>/eda_ros_sim_bridge")
    fixture_shapes: str = param(
        "prisms",
        "prisms: one convex hull per hole side, fastest for mesh pegs; boxes: wall, chamfer and top boxes "
        "per side (costs: bench/sim_step.py)",
        choices=("prisms", "boxes"),
    )

    @classmethod
    def from_yaml(cls, path: str | Path | None = None) -> Self:
        """The defaults with the overrides of ``config/sim_bridge.yaml`` (or ``path``); a key of neither
        this class nor :class:`SimNodeConfig` raises ``ValueError`` naming it."""
        overrides = file_overrides(path)
        return cls.from_values({k: v for k, v in overrides.items() if k in cls.schema().params})

    def replaced(self, overrides: Any) -> Self:
        """This configuration with ``overrides`` (keys of this class) in place, validated; an unknown key
        raises ``ValueError`` naming it."""
        unknown = set(overrides) - set(self.schema().params)
        if unknown:
            raise ValueError(f"simulator: unknown key(s) {sorted(unknown)} "
                             f"(known: {', '.join(self.schema().params)})")
        return super().replaced(overrides)

    def check(self) -> None:
        """The drawn contact friction cannot be negative; a contact damping needs a contact stiffness."""
        if self.contact_damping > 0.0 and self.contact_stiffness <= 0.0:
            raise ValueError(f"contact_damping: needs contact_stiffness > 0 (a soft contact), got "
                             f"{self.contact_damping:g} with a rigid contact")
        if self.lateral_friction_spread > self.lateral_friction:
            raise ValueError(f"lateral_friction_spread: at most lateral_friction "
                             f"({self.lateral_friction:g}), got {self.lateral_friction_spread:g}")

    def resolve(self, rel: str) -> Path:
        """``rel`` unless absolute, else relative to the config directory (``eda_ros.config_paths``)."""
        p = Path(rel)
        return p if p.is_absolute() else config_dir() / p

    def urdf_path(self) -> Path:
        """The robot URDF: ``urdf`` resolved like :meth:`resolve`, or the shipped iiwa 14 when empty."""
        return default_urdf_path() if not self.urdf else self.resolve(self.urdf)


@dataclass(frozen=True)
class SimNodeConfig(Config):
    """The ``sim_bridge`` node's own parameters (the simulator's are :class:`SimConfig`)."""

    COMPONENT = NODE_NAME

    robot_profile: str = param(
        "sim",
        "the robot stack whose interfaces the bridge speaks: sim, kuka_drivers, lbr_fri_ros2_stack "
        "(config/robot_profile_<name>.yaml) or a YAML path",
    )
    mode: str = param(
        "realtime",
        "realtime: wall-clock paced 1 kHz thread; lockstep: one physics step per torque command",
        choices=("realtime", "lockstep"),
    )
    command_timeout: float = param(
        0.05, "realtime: an older command => gravity compensation only (drop-out, logged)", "s", 0.001, 10.0
    )
    rt_priority: int = param(
        80,
        "realtime: SCHED_FIFO priority of the physics thread, 0 = normal scheduler (needs root, "
        "CAP_SYS_NICE or an rtprio limit, else a warning and normal)",
        "",
        0,
        99,
    )
    wake_slice: float = param(
        WAKE_SLICE,
        "realtime: longest sleep of the physics thread, 0 = one sleep per step (keeps a virtual CPU from "
        "being descheduled by its host)",
        "s",
        0.0,
        0.01,
    )
    idle_publish_rate: float = param(
        10.0, "lockstep: state rate before the first command (and after a reset)", "Hz", 0.1, 1000.0
    )
    aux_publish_rate: float = param(
        250.0,
        "rate of /eda/external_wrench, /sim/contact_wrench, /sim/peg_pose, the depth (<= 1/timestep)",
        "Hz",
        0.1,
        10000.0,
    )
    gui: bool = param(False, "PyBullet GUI window (needs a display)")
    workpiece: str = param("square", "initial workpiece (as /sim/reset)")
    hole_dx: float = param(0.0, "initial hole offset x", "m", -MAX_HOLE_OFFSET, MAX_HOLE_OFFSET)
    hole_dy: float = param(0.0, "initial hole offset y", "m", -MAX_HOLE_OFFSET, MAX_HOLE_OFFSET)
    hole_yaw: float = param(0.0, "initial hole yaw offset", "rad", -math.pi, math.pi)
    seed: int = param(0, "torque sensor noise seed", "", 0, 2**32 - 1)
    observer_gain: float = param(200.0, "momentum observer gain of the wrench estimate", "1/s", 1.0, 1e4)
    wrench_cutoff_hz: float = param(20.0, "low-pass of the wrench estimate, 0 = off", "Hz", 0.0, 1e4)


#: Every parameter of the node: its own, then the simulator's (flat names).
SIM_BRIDGE_SCHEMA = Schema(
    NODE_NAME, [*SimNodeConfig.schema().params.values(), *SimConfig.schema().params.values()]
)


def file_overrides(path: str | Path | None = None) -> dict[str, Any]:
    """The checked overrides of ``config/sim_bridge.yaml`` (or ``path``): keys of
    :data:`SIM_BRIDGE_SCHEMA`."""
    file = Path(path) if path is not None else default_config_path()
    return SIM_BRIDGE_SCHEMA.load_yaml(file, overrides_only=True)


def node_schema(path: str | Path | None = None) -> Schema:
    """:data:`SIM_BRIDGE_SCHEMA` with the defaults of ``config/sim_bridge.yaml`` (or ``path``)."""
    overrides = file_overrides(path)
    return Schema(
        NODE_NAME,
        [replace(p, default=overrides.get(p.name, p.default)) for p in SIM_BRIDGE_SCHEMA.params.values()],
    )
