"""Cost of one SimWorld physics step with the peg pressed into the hole, per workpiece and fixture style.

Each (style, workpiece) world is first driven to the hole floor by the straight-push impedance law. Then
``EdaController`` (the real law) holds the peg pressed 10 N on the hole floor, and only ``step()`` is
timed, in interleaved rounds (so machine load hits all alike): the median us per step, the contact count
at the end and ratios measured in this run. Also sweeps the circle's polygon side count, and times the
step under a constant torque (the torque the push ended with, no feedback): the arm then drifts and the
polygon pegs turn about their axis until their corners touch the walls, the jammed worst case. Then the
in-process closed loop: one 1 ms cycle = ``joint_state()`` + ``EdaController.step`` + ``step()``, per
workpiece, and its real-time factor (1 ms / cycle time).
Run: python bench/sim_step.py [--closed-loop]   (``--closed-loop``: only that part)
"""

from __future__ import annotations

import argparse
import dataclasses
import math
import time

import numpy as np

from eda_ros.controller.eda_controller import EdaController
from eda_ros.core.control_law import LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.realtime import single_threaded_blas
from eda_ros.core.robot_model import RobotModel
from sim_bridge import SimConfig, SimWorld
from sim_bridge.push import StraightPush

ROUNDS = 15
STEPS = 200


def settled(cfg: SimConfig, name: str, sides: int | None = None) -> tuple[SimWorld, np.ndarray]:
    """A world with the peg resting on the hole floor, and the torque that holds it there."""
    w = SimWorld(cfg)
    if sides is not None:
        w.workpieces[name] = dataclasses.replace(w.workpieces[name], sides=sides)
    w.reset(name)
    ctl = StraightPush(w)
    ctl.run(ctl.duration + 0.3)
    if w.insertion_depth() < w.workpiece.hole_depth - 1e-4:
        raise RuntimeError(f"{name}: peg stuck at {w.insertion_depth():.4f} m")
    return w, ctl.torque()


def holding(robot: RobotModel, w: SimWorld) -> EdaController:
    """The real controller, pressing the settled peg 10 N on the hole floor (x0 5 mm below, 2 kN/m)."""
    q, _, _ = w.joint_state()
    z = CartesianImpedance([2000.0] * 3 + [100.0] * 3, [0.7] * 6)
    ctrl = EdaController(robot, z, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    ctrl.activate(q, w.time)
    p, R = robot.tcp_pose(q)
    ctrl.set_virtual_pose(p - np.array([0.0, 0.0, 0.005]), R)
    return ctrl


def held_cycles(w: SimWorld, ctrl: EdaController) -> tuple[float, float]:
    """STEPS closed-loop cycles; returns (us per cycle, us per ``step()`` alone)."""
    t0 = time.perf_counter()
    spent = 0.0
    for _ in range(STEPS):
        q, dq, _ = w.joint_state()
        tau = ctrl.step(q, dq, w.time).law.tau
        t1 = time.perf_counter()
        w.step(tau)
        spent += time.perf_counter() - t1
    return (time.perf_counter() - t0) / STEPS * 1e6, spent / STEPS * 1e6


def timed(worlds: dict[str, tuple[SimWorld, np.ndarray]], robot: RobotModel) -> dict[str, float]:
    """Median us per step over interleaved rounds, the controller holding the peg (it is not timed)."""
    held = {k: (w, holding(robot, w)) for k, (w, _) in worlds.items()}
    samples: dict[str, list[float]] = {k: [] for k in worlds}
    for _ in range(ROUNDS):
        for key, (w, ctrl) in held.items():
            samples[key].append(held_cycles(w, ctrl)[1])
    return {k: float(np.median(v)) for k, v in samples.items()}


def timed_open_loop(worlds: dict[str, tuple[SimWorld, np.ndarray]]) -> dict[str, float]:
    """Median us per step over interleaved rounds under the constant torque each world settled with."""
    samples: dict[str, list[float]] = {k: [] for k in worlds}
    for _ in range(ROUNDS):
        for key, (w, tau) in worlds.items():
            t0 = time.perf_counter()
            for _ in range(STEPS):
                w.step(tau)
            samples[key].append((time.perf_counter() - t0) / STEPS * 1e6)
    return {k: float(np.median(v)) for k, v in samples.items()}


def closed_loop(base: SimConfig, names: tuple[str, ...]) -> None:
    """Median us per closed-loop 1 ms cycle (controller + physics) per workpiece, interleaved rounds."""
    robot = RobotModel.from_urdf(base.urdf_path())
    loops = {}
    for name in names:
        w, _ = settled(base, name)
        loops[name] = (w, holding(robot, w))
    samples: dict[str, list[float]] = {k: [] for k in loops}
    phys: dict[str, list[float]] = {k: [] for k in loops}
    for _ in range(ROUNDS):
        for name, (w, ctrl) in loops.items():
            cycle, physics = held_cycles(w, ctrl)
            samples[name].append(cycle)
            phys[name].append(physics)
    dt_us = base.timestep * 1e6
    print(f"\nclosed loop in process (joint_state + EdaController.step + SimWorld.step), peg pressed on the "
          f"hole floor, median of {ROUNDS} x {STEPS} cycles of {dt_us:.0f} us")
    print(f"{'workpiece':10s} {'us/cycle':>9s} {'physics us':>10s} {'real-time x':>11s} {'depth [mm]':>10s}")
    us = {k: float(np.median(v)) for k, v in samples.items()}
    for name, (w, _) in loops.items():
        print(f"{name:10s} {us[name]:9.1f} {float(np.median(phys[name])):10.1f} {dt_us / us[name]:11.1f} "
              f"{w.insertion_depth() * 1e3:10.2f}")
    print("ratios (same run): " + ", ".join(f"{n}/square = {us[n] / us['square']:.2f}" for n in names[1:]))
    for name in ("square", "hexagon"):
        print(f"goal {name} <= 100 us/cycle (>= 10x real time): {us[name]:.1f} us, "
              f"{dt_us / us[name]:.1f}x {'met' if us[name] <= 100.0 else 'MISSED'}")
    for w, _ in loops.values():
        w.close()


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    parser.add_argument("--closed-loop", action="store_true", help="only the closed-loop benchmark")
    args = parser.parse_args()
    single_threaded_blas()
    base = SimConfig.from_yaml()
    if args.closed_loop:
        closed_loop(base, ("square", "hexagon", "circle", "triangle"))
        return
    names = ("square", "hexagon", "circle", "triangle")
    worlds = {}
    for style in ("prisms", "boxes"):
        cfg = dataclasses.replace(base, fixture_shapes=style)
        for name in names:
            worlds[f"{style}/{name}"] = settled(cfg, name)
    sweep = (8, 12, 16, 24, 32)
    circle_r = 0.5 * 0.030
    for n in sweep:
        worlds[f"prisms/circle N={n}"] = settled(base, "circle", sides=n)
    robot = RobotModel.from_urdf(base.urdf_path())
    us = timed(worlds, robot)
    default = base.fixture_shapes
    print(f"SimWorld.step() with the peg held on the hole floor by EdaController (10 N), median of "
          f"{ROUNDS} x {STEPS} steps, dt = {base.timestep} s, {base.solver_iterations} solver iterations "
          f"(default fixture: {default})")
    print(f"{'world':28s} {'us/step':>8s} {'contacts':>8s} {'max pen [mm]':>12s}")
    for key, (w, _) in worlds.items():
        print(f"{key:28s} {us[key]:8.1f} {len(w.contact_points()):8d} {w.max_penetration() * 1e3:12.4f}")
    sq = us[f"{default}/square"]
    print("ratios (same run):")
    for name in names[1:]:
        print(f"  {default}: {name}/square = {us[f'{default}/{name}'] / sq:.2f}")
    for name in names:
        print(f"  {name}: boxes/prisms = {us[f'boxes/{name}'] / us[f'prisms/{name}']:.2f}")
    for n in sweep:
        dev = circle_r * (1.0 / math.cos(math.pi / n) - 1.0)
        print(f"  circle N={n:2d}: /square = {us[f'prisms/circle N={n}'] / sq:.2f}, "
              f"polygon corner beyond the circle = {dev * 1e3:.3f} mm")
    goals = {"square": 60.0, "hexagon": 60.0, "circle": 150.0}
    for name, goal in goals.items():
        val = us[f"{default}/{name}"]
        print(f"goal {name} <= {goal:.0f} us: {val:.1f} us {'met' if val <= goal else 'MISSED'}")
    for w, _ in worlds.values():
        w.close()
    jammed = {name: settled(base, name) for name in names}
    open_us = timed_open_loop(jammed)
    print(f"\nconstant torque, no feedback ({default}): the arm drifts, polygon pegs turn against the walls")
    print(f"{'workpiece':10s} {'us/step':>8s} {'contacts':>8s} {'max pen [mm]':>12s}")
    for name, (w, _) in jammed.items():
        pen = w.max_penetration() * 1e3
        print(f"{name:10s} {open_us[name]:8.1f} {len(w.contact_points()):8d} {pen:12.4f}")
        w.close()
    closed_loop(base, names)


if __name__ == "__main__":
    main()
