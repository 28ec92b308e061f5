"""The kernel package: shared codes, the joint-limit damping parameter, the warm-up's coverage, the cache."""

import json
import os
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from eda_ros.core import kernels
from eda_ros.core.control_law import ImpedanceLaw, LawConfig
from eda_ros.core.impedance import CartesianImpedance
from eda_ros.core.kernels import cache, codes
from eda_ros.core.robot_model import RobotModel
from eda_ros.primitives import PATTERNS

Q_HOME = np.array([0.0, 0.6, 0.0, -1.2, 0.0, 1.2, 0.0])


@pytest.fixture(scope="module")
def robot():
    return RobotModel.from_urdf()


def test_every_enum_member_is_the_kernels_int_of_the_same_name():
    enums = (codes.LawFlag, codes.StepStatus, codes.EstimateStatus, codes.ImpedanceMode, codes.Pattern)
    for enum in enums:
        for member in enum:
            assert getattr(codes, member.name) == member.value, f"{enum.__name__}.{member.name}"
    assert [codes.Pattern[f"PATTERN_{p.upper()}"].value for p in PATTERNS] == list(range(len(PATTERNS)))
    assert len({flag.value for flag in codes.LawFlag}) == len(codes.LawFlag)  # distinct bits


def test_joint_limit_damping_ratio_damps_the_avoidance_spring(robot):
    """Beyond the margin the avoidance torque is k (margin - q) - 2 xi sqrt(k M_ii) dq: the ratio is the
    configured one, not a constant."""
    q = Q_HOME.copy()
    q[3] = robot.lower[3] + 0.02  # inside the 0.1 rad margin of joint 4
    dq = np.zeros(7)
    dq[3] = 0.3
    wide = np.full(7, 1e4)
    taus = {}
    for xi in (0.0, 0.7, 1.5):
        cfg = LawConfig(torque_limit=wide, torque_rate_limit=np.full(7, 1e9), joint_limit_damping_ratio=xi)
        law = ImpedanceLaw(robot, cfg)
        law.reset(q)
        p, R = robot.tcp_pose(q)
        Z = CartesianImpedance(np.zeros(6), np.zeros(6))
        out, st = law.compute(q, dq, p, R, np.zeros(6), Z)
        assert out.joint_limit_active and not out.error
        taus[xi] = (out.tau, st.M[3, 3])
    k = LawConfig().joint_limit_stiffness
    for xi in (0.7, 1.5):
        tau, M33 = taus[xi]
        expected = -2.0 * xi * np.sqrt(k * M33) * dq[3]
        assert tau[3] - taus[0.0][0][3] == pytest.approx(expected, rel=1e-9)
        assert np.allclose(np.delete(tau, 3), np.delete(taus[0.0][0], 3), atol=1e-9)


def test_joint_limit_damping_ratio_is_validated():
    with pytest.raises(ValueError, match="joint_limit_damping_ratio"):
        LawConfig(joint_limit_damping_ratio=-0.1)
    with pytest.raises(ValueError, match="joint_limit_damping_ratio"):
        LawConfig(joint_limit_damping_ratio=float("nan"))


_LOOP = """
import importlib, json, pkgutil
from dataclasses import replace
import numpy as np
from numba.core.dispatcher import Dispatcher
from eda_ros.core import kernels
from eda_ros.core.control_law import LawConfig
from eda_ros.controller.eda_controller import EdaController, SafetyLimits
from eda_ros.core.impedance import CartesianImpedance, JointImpedance
from eda_ros.core.robot_model import RobotModel
from eda_ros.primitives import Oscillation, Submovement


def signatures():
    found = {}
    for info in pkgutil.iter_modules(kernels.__path__):
        module = importlib.import_module(f"{kernels.__name__}.{info.name}")
        for name, obj in vars(module).items():
            if isinstance(obj, Dispatcher) and obj.__module__ == module.__name__:
                found[f"{info.name}.{name}"] = len(obj.signatures)
    return found


robot = RobotModel.from_urdf()
Z = CartesianImpedance([800.0] * 3 + [80.0] * 3, [0.7] * 6)
limits = SafetyLimits(np.array([0.02, 0.02, 0.02, 0.0, 0.0, 0.0]), 0.5, 2.0)
ctrl = EdaController(robot, Z, LawConfig(nullspace=JointImpedance(5.0, 0.7)), limits)
ctrl.warm_up()
before = signatures()
q, dq = np.array(%r), np.zeros(7)
ctrl.activate(q, 0.0)
ctrl.add_submovement(Submovement(0.0, 0.5, np.array([0.02, 0.0, -0.01]), np.array([0.0, 0.0, 0.1])), 0.0)
ctrl.add_oscillation(Oscillation(0.0, np.array([0.0, 0.0, 0.0, 0.0, 0.0, 0.02]), 2.0, frame="tool"), 0.0)
ctrl.set_impedance(replace(Z, stiffness=np.array([400.0] * 3 + [40.0] * 3)), 0.2, 0.0)
errors = []
for k in range(300):
    out = ctrl.step(q.copy(), dq.copy(), k * 1e-3)
    errors.append(out.law.error)
far = q + np.array([0.0, 0.2, 0.0, 0.0, 0.0, 0.0, 0.0])  # the TCP far from x0: a path-deviation stop
stop = ctrl.step(far, dq.copy(), 0.301).path_deviation_stop
bad = ctrl.step(np.full(7, np.nan), dq.copy(), 0.302).law
print(json.dumps({"before": before, "after": signatures(), "errors": sorted(set(errors)), "stop": stop,
                  "safe": [bool(bad.error), bool(np.all(np.isfinite(bad.tau)))]}))
"""


def test_warm_up_covers_every_specialization_of_the_control_loop():
    """In a fresh process, after EdaController.warm_up, a control loop with primitives, an impedance blend,
    a path-deviation stop and a non-finite joint state compiles or loads no kernel specialization more (a
    first call would stall a 1 kHz loop for up to a second)."""
    run = subprocess.run(
        [sys.executable, "-c", _LOOP % (Q_HOME.tolist(),)], capture_output=True, text=True, timeout=300
    )
    assert run.returncode == 0, run.stderr[-3000:]
    found = json.loads(run.stdout.strip().splitlines()[-1])
    assert found["errors"] == [""] and found["stop"] and found["safe"] == [True, True]
    assert found["before"]["step.trajectory_law_step"] >= 1
    grown = {k: (found["before"][k], v) for k, v in found["after"].items() if v != found["before"][k]}
    assert not grown, f"kernels compiled after the warm-up (before, after): {grown}"


def test_the_kernel_cache_is_dropped_when_any_module_changed(tmp_path):
    """A kernel's cached machine code includes the kernels it calls from other modules, which Numba does
    not track: an edit of any module drops the cache of all (and only those of the package)."""
    pkg, cached = tmp_path / "pkg", tmp_path / "cache"
    pkg.mkdir()
    (pkg / "linalg.py").write_text("x = 1\n")
    (pkg / "law.py").write_text("y = 2\n")
    cached.mkdir()
    ours = ["law.law_step-12.py311.nbi", "law.law_step-12.py311.1.nbc", "linalg.finite-3.py311.nbi"]
    for name in [*ours, "other.f-1.py311.nbi"]:
        (cached / name).write_text("")
    assert cache.drop_if_stale(pkg, cached)
    assert sorted(p.name for p in cached.iterdir()) == [cache.STAMP, "other.f-1.py311.nbi"]
    for name in ours:
        (cached / name).write_text("")
    assert not cache.drop_if_stale(pkg, cached)  # unchanged sources: the cache stays
    assert all((cached / name).exists() for name in ours)
    (pkg / "linalg.py").write_text("x = 3\n")  # the callee's module only
    assert cache.drop_if_stale(pkg, cached)
    assert not any((cached / name).exists() for name in ours)


def test_the_package_cache_carries_the_digest_of_its_sources():
    pkg = Path(kernels.__file__).parent
    cache_dir = Path(kernels.step.trajectory_law_step.stats.cache_path)
    if not os.access(cache_dir, os.W_OK):
        pytest.skip(f"{cache_dir} is not writable")
    assert (cache_dir / cache.STAMP).read_text() == cache.source_digest(pkg)
