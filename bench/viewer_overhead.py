"""Benchmark: wall time of the in-process trial with and without the live browser view, paired runs.

Run: python bench/viewer_overhead.py [--pairs 5] [--sim-time 3] [--no-browser]
Each pair runs ``run_trial`` once plainly and once with ``eda-ros trial --view``'s set-up (a
``TrialSampler`` step hook at 10 Hz of sim time, a ``TrialView`` drawing at most at 10 Hz from its own
thread) and, unless ``--no-browser``, a headless Chromium showing the page (software WebGL: it renders
on the same cores). The order alternates between pairs; one SimWorld serves all runs after a warm-up.
Prints each pair, the medians, their ratio and the load average (the machine may be shared).
"""

from __future__ import annotations

import argparse
import os
import shutil
import signal
import statistics
import subprocess
import sys
import tempfile
import time

from eda_ros.trial.runner import TrialSpec, run_trial
from eda_ros.visual.sampler import TrialSampler
from eda_ros.visual.viewer import open_view
from sim_bridge.world import SimConfig, SimWorld

CHROMIUM_FLAGS = ["--headless", "--no-sandbox", "--disable-gpu", "--disable-quic", "--no-first-run",
                  "--disable-background-networking", "--disable-component-update", "--disable-sync",
                  "--enable-unsafe-swiftshader", "--window-size=1280,800"]


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--pairs", type=int, default=5)
    ap.add_argument("--sim-time", type=float, default=3.0, help="sim time of each trial [s]")
    ap.add_argument("--shape", default="square")
    ap.add_argument("--port", type=int, default=8765)
    ap.add_argument("--no-browser", action="store_true")
    args = ap.parse_args()
    signal.signal(signal.SIGTERM, lambda *_: sys.exit(143))  # the finally below closes chromium
    spec = TrialSpec(args.shape, 0.002, -0.001, max_sim_time=args.sim_time)
    world = SimWorld(SimConfig.from_yaml())
    run_trial(TrialSpec(args.shape, max_sim_time=0.01), world=world)
    view = open_view(args.shape, spec.hole_dx, spec.hole_dy, port=args.port)
    browser = None
    profile = tempfile.TemporaryDirectory(prefix="eda_ros_bench_chromium_")
    if not args.no_browser:
        exe = shutil.which("chromium")
        if exe is None:
            raise SystemExit("chromium not found (apt-get install chromium), or pass --no-browser")
        browser = subprocess.Popen([exe, *CHROMIUM_FLAGS, f"--user-data-dir={profile.name}", view.url],
                                   stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
        while view.client_count() == 0:
            time.sleep(0.2)
        time.sleep(5.0)  # the page loads the scene (meshes, ~1.5 MB) once: not part of a trial's cost
    plain: list[float] = []
    viewed: list[float] = []
    cpu: dict[bool, list[float]] = {False: [], True: []}
    main_cpu: dict[bool, list[float]] = {False: [], True: []}  # the trial's thread alone
    try:
        for i in range(args.pairs):
            for with_view in ((False, True) if i % 2 == 0 else (True, False)):
                hook = None
                if with_view:
                    hook = TrialSampler()
                    view.follow(hook.samples, hook.timeline)
                t0, c0, m0 = time.perf_counter(), time.process_time(), time.thread_time()
                run_trial(spec, world=world, on_step=hook)
                wall = time.perf_counter() - t0
                cpu[with_view].append(time.process_time() - c0)
                main_cpu[with_view].append(time.thread_time() - m0)
                (viewed if with_view else plain).append(wall)
                if with_view:
                    view.stop_following()
            print(f"pair {i}: plain {plain[-1]:.2f} s ({cpu[False][-1]:.2f} s CPU), "
                  f"viewed {viewed[-1]:.2f} s ({cpu[True][-1]:.2f} s CPU, trial thread "
                  f"{main_cpu[True][-1]:.2f} s) "
                  f"(clients {view.client_count()}, load {os.getloadavg()[0]:.2f})", flush=True)
    finally:
        if browser is not None:
            browser.terminate()
            browser.wait()
        view.close()
        world.close()
        profile.cleanup()
    mp, mv = statistics.median(plain), statistics.median(viewed)
    cp, cv = statistics.median(cpu[False]), statistics.median(cpu[True])
    ratios = sorted(v / p for p, v in zip(plain, viewed, strict=True))
    browser_used = "no" if args.no_browser else "yes"
    print(f"{args.shape}, {args.sim_time:g} s sim, {args.pairs} pairs, browser {browser_used}: "
          f"median wall plain {mp:.2f} s, viewed {mv:.2f} s, ratio {mv / mp:.3f} (per-pair ratios "
          f"{' '.join(f'{r:.2f}' for r in ratios)}); median process CPU plain {cp:.2f} s, "
          f"viewed {cv:.2f} s, "
          f"ratio {cv / cp:.3f}; load average {' '.join(f'{v:.2f}' for v in os.getloadavg())}")


if __name__ == "__main__":
    main()
