"""Benchmark: one evaluation of the EDA law (model update + Jacobian + law), median and p99 in microseconds.

Run: python bench/controller_cycle.py [--cycles N]
The robot state follows a real closed loop (the law integrated on the Pinocchio model during a
submovement with an oscillation), so the figures include the same branches as in a trial. Each cycle
also times ``EdaController.step`` at the same state with the same primitives: x0, the law and the
safety checks in one compiled call, as the nodes and the trial runner run them; and the same step of a
controller whose submovement carries four break conditions (force magnitude, force along a tool axis,
torque magnitude, joint torque; never reached) against a twin without them, both given the external
wrench, built after the first controller (whose step runs about 0.7 us faster than any built after it,
whatever its primitives) and stepped in turns first and second: the cost of evaluating the conditions, as
the difference of the two medians measured in the same run.
"""

from __future__ import annotations

import argparse
import gc
import time
from dataclasses import replace

import numpy as np
import pinocchio as pin

from eda_ros.controller.eda_controller import EdaController
from eda_ros.core.control_law import ImpedanceLaw, LawConfig
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.realtime import single_threaded_blas
from eda_ros.core.robot_model import RobotModel
from eda_ros.primitives import BreakCondition, Oscillation, Submovement, VirtualTrajectory

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--cycles", type=int, default=20000)
    args = parser.parse_args()
    single_threaded_blas()
    robot = RobotModel.from_urdf()
    law = ImpedanceLaw(robot, LawConfig(nullspace=JointImpedance(5.0, 0.7)))
    q, dq = Q_HOME.copy(), np.zeros(7)
    law.reset(q)
    p, R = robot.tcp_pose(q)
    traj = VirtualTrajectory(p, R)
    sm = Submovement(0.0, 5.0, np.array([0.05, -0.03, -0.05]), np.array([0.0, 0.0, 0.3]))
    osc = Oscillation(
        0.0, np.array([0, 0, 0, 0, 0, 0.05]), 4.5, rise_time=0.2, hold_time=100.0, frame="tool"
    )
    traj.add_submovement(sm, 0.0)
    traj.add_oscillation(osc)
    Z = CartesianImpedance(np.array([400.0, 400, 400, 5, 100, 100]), np.full(6, 0.7))
    conditions = (
        BreakCondition("force", 1e6),
        BreakCondition("force", 1e6, np.array([0.0, 0.0, 1.0]), "tool"),
        BreakCondition("torque", 1e6),
        BreakCondition("joint_torque", 1e6, joint=3),
    )
    wrench = np.array([1.0, -2.0, 3.0, 0.1, 0.2, -0.3])  # [N, Nm]
    config = LawConfig(nullspace=JointImpedance(5.0, 0.7))
    ctrl, ctrl0, ctrl4 = (EdaController(robot, Z, config) for _ in range(3))
    for c, breaks in ((ctrl, ()), (ctrl0, ()), (ctrl4, conditions)):
        c.warm_up()
        c.activate(q, 0.0)
        c.add_submovement(replace(sm, break_conditions=breaks), 0.0)
        c.add_oscillation(osc, 0.0)
    step_ns = np.empty(args.cycles)
    step0_ns = np.empty(args.cycles)
    step4_ns = np.empty(args.cycles)
    data = robot.model.createData()
    law_ns = np.empty(args.cycles)
    traj_ns = np.empty(args.cycles)
    gc.collect()
    gc.freeze()
    for k in range(args.cycles):
        t0 = time.perf_counter_ns()
        x0 = traj.evaluate(k * 1e-3)
        t1 = time.perf_counter_ns()
        out, _ = law.compute(q, dq, x0.p, x0.R, x0.twist, Z)
        t2 = time.perf_counter_ns()
        ctrl.step(q, dq, k * 1e-3)
        step_ns[k] = time.perf_counter_ns() - t2
        # the twins in turns first and second: the second step of a cycle runs on warmer caches
        first, second = (ctrl0, ctrl4) if k % 2 == 0 else (ctrl4, ctrl0)
        t3 = time.perf_counter_ns()
        first.step(q, dq, k * 1e-3, wrench)
        t4 = time.perf_counter_ns()
        second.step(q, dq, k * 1e-3, wrench)
        t5 = time.perf_counter_ns()
        step0_ns[k], step4_ns[k] = (t4 - t3, t5 - t4) if k % 2 == 0 else (t5 - t4, t4 - t3)
        traj_ns[k] = t1 - t0
        law_ns[k] = t2 - t1
        dq = dq + 1e-3 * pin.aba(robot.model, data, q, dq, out.tau)
        q = q + 1e-3 * dq
    law_us, traj_us, step_us = law_ns / 1e3, traj_ns / 1e3, step_ns / 1e3
    step0_us, step4_us = step0_ns / 1e3, step4_ns / 1e3
    print(f"cycles: {args.cycles}")
    print(f"{'':30} {'median':>8} {'p99':>8} {'max':>8}  [us]")
    for name, v in (
        ("law (update + J + law)", law_us),
        ("x0(t) evaluation", traj_us),
        ("both", law_us + traj_us),
        ("EdaController.step", step_us),
        ("step, twin without conditions", step0_us),
        ("step, twin with 4 conditions", step4_us),
    ):
        print(f"{name:30} {np.median(v):8.1f} {np.percentile(v, 99):8.1f} {v.max():8.1f}")
    fused = np.median(step_us) / np.median(law_us + traj_us)
    print(f"ratio controller step / (x0 + law), medians: {fused:.2f}")
    print(f"ratio p99/median (law): {np.percentile(law_us, 99) / np.median(law_us):.2f}")
    extra = np.median(step4_us) - np.median(step0_us)
    ratio = np.median(step4_us) / np.median(step0_us)
    print(f"4 break conditions: {extra:+.2f} us per step (medians), ratio {ratio:.3f}")
    print("goal: law median <= 30 us, p99 <= 100 us; 4 break conditions <= 1 us more per step")


if __name__ == "__main__":
    main()
