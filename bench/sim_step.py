"""Cost of one SimWorld physics step with the peg pressed into the hole, per workpiece and fixture style.

Each (style, workpiece) world is first driven to the hole floor by the straight-push impedance law, then
timed in interleaved rounds (so machine load hits all alike); prints the median us per ``step()`` and
ratios measured in this run. Also sweeps the circle's polygon side count. Run: python bench/sim_step.py
"""

from __future__ import annotations

import dataclasses
import math
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from sim_bridge import SimConfig, SimWorld  # noqa: E402
from sim_bridge.push import StraightPush  # noqa: E402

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


def timed(worlds: dict[str, tuple[SimWorld, np.ndarray]]) -> dict[str, float]:
    """Median us per step over interleaved rounds."""
    samples: dict[str, list[float]] = {k: [] for k in worlds}
    for _ in range(ROUNDS):
        for key, (w, tau) in worlds.items():
            t0 = time.perf_counter()
            for _ in range(STEPS):
                w.step(tau)
            samples[key].append((time.perf_counter() - t0) / STEPS * 1e6)
    return {k: float(np.median(v)) for k, v in samples.items()}


def main() -> None:
    base = SimConfig.from_yaml()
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
    us = timed(worlds)
    default = base.fixture_shapes
    print(f"SimWorld.step() with the peg pressed on the hole floor, median of {ROUNDS} x {STEPS} steps, "
          f"dt = {base.timestep} s, {base.solver_iterations} solver iterations (default fixture: {default})")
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


if __name__ == "__main__":
    main()
