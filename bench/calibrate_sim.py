"""Calibration: fit the simulator's drive and peg friction to the real square campaign's fingerprint.

Run: python bench/calibrate_sim.py --out DIR [--trials 150] [--workers 2] [--friction 1 2 3]
     [--wrist 1 2] [--drive-spread 0 0.3] [--mu 0.3 0.5] [--mu-spread 0 0.1] [--hole-offset=0.3,0.4 ...]
     [--residual 1 0.3] [--load 0 0.05] [--variant "KEY=VALUE;KEY=VALUE" ...] [--shape square]
     [--set key=value ...]
     [--reference config/fingerprint_square_real.yaml] [--real-log REAL.tsv]
     [--paper-facts [--paper-yaw 2] [--paper-set key=value ...]]

Each candidate is a Coulomb drive friction of ``friction`` Nm at joint 1, the other joints scaled by
their rated torque (iiwa 14: 320 320 176 176 110 40 40 Nm, the URDF's effort limits: a larger gear has
more friction), joints 5-7 times ``wrist``, all of it times a factor each trial draws from 1 +-
``drive-spread`` (``joint_friction_spread``); the peg's Coulomb coefficient ``mu`` against the fixture and
table (SimConfig ``lateral_friction``) and its spread from trial to trial (``lateral_friction_spread``:
each trial draws mu +- spread, seeded by the trial); and the teaching error of the hole pose, the hole
displaced by ``dx,dy`` mm from the pose the protocol was taught (the campaign's ``hole_offset_mm``);
the share of the drive friction the robot's torque loop leaves (``residual``, SimConfig
``drive_friction_residual``); the growth of every drive's Coulomb friction with the torque it applies
(``load``, SimConfig ``joint_friction_load_coefficient`` on all seven joints: F_c + load |tau|); and any
other simulator settings, one candidate per ``--variant`` (flat SimConfig keys with YAML values
separated by ``;``, e.g. ``tool_mass_error=0.1;tool_com_error=[0.02,0,0]`` or ``hole_tilt=[0.003,0]``).
What a candidate leaves out keeps the campaign's setting; ``--set`` overrides the sequence's
parameters in every candidate (as ``eda-ros campaign --set``). Per candidate, the first ``--trials`` keys of
the default campaign (config/campaign.yaml: the campaign protocol, the 3^8 grid in its seeded order)
run through the real campaign code into DIR/<candidate>/campaign.sqlite (re-running resumes), and the
store's fingerprint is compared with the reference (eda_ros.learn.fingerprint): the mean absolute
difference of the 24 bin rates, the overall rate, the low/high bins of k_z, k_B and k_C, and the
partial-only rate with its mean absolute difference over the 24 bins (where the failures end: short
of the partial depth, or past it; the real square's partial-only rate is 24.6 %). With
``--real-log`` (a real campaign, e.g. ../shared/data/real_square_campaign.tsv) also how the store's
classifier ranks the real trials (ROC AUC, the real success of its top 100) and the mean absolute
difference of the k_x x k_y pair table (``eda-ros fingerprint --pair``: on the robot both lateral
springs soft insert best). With ``--paper-facts`` also the paper's facts under the candidate's
simulator: Algorithm 1 with the paper's numbers (0.6 Nm at 4.5 Hz) on the +-3 mm grid of 1 mm (49
points) for the square, hexagon and circle, and section III-B on the square's +-1 mm grid (9 points):
TRANSL 900 instead of 400 (feasible on the robot) and K_A 20 instead of 5 (not); ``--paper-yaw DEG``
turns the hole of those experiments about its axis (SimConfig ``hole_yaw_error``) while the campaign keeps
the candidate's: a fixture placed by hand at each point of the grid carries its own orientation error,
the campaign's one workpiece at its taught pose none (its k_A bins are flat on the robot). The
candidates are printed best first, then every candidate's low / mid / high bins of all eight
parameters. The figures are reduced campaigns: with N trials a bin holds about
N/3 of them, so a bin rate carries a binomial error of about sqrt(p (1 - p) 3 / N). Every candidate
runs the same keys, so the same Z samples.
"""

from __future__ import annotations

import argparse
import dataclasses
import itertools
import math
import os
from pathlib import Path
from typing import Any

import numpy as np

from eda_ros.campaign.backends import make_backend
from eda_ros.campaign.driver import run_campaign
from eda_ros.campaign.strategy import make_strategy
from eda_ros.commands import add_overrides, parse_overrides
from eda_ros.commands.campaign import STORE_NAME, effective_config
from eda_ros.config_paths import config_file
from eda_ros.learn.fingerprint import fingerprint, load_reference, pair_rates
from eda_ros.learn.space import CampaignConfig, HoleDistribution
from eda_ros.learn.store import CampaignStore
from eda_ros.sequencer import Algorithm1Params
from sim_bridge.config import SimConfig

PARAMETERS = ("k_x", "k_y", "k_z", "k_A", "k_B", "k_C", "damp_t", "damp_r")  # the campaign's Z
RATED_TORQUE = np.array([320.0, 320.0, 176.0, 176.0, 110.0, 40.0, 40.0])  # [Nm] iiwa 14 datasheet / URDF


def friction_vector(friction: float, wrist: float) -> list[float]:
    """Coulomb friction per joint [Nm]: ``friction`` at joint 1, scaled by rated torque, joints 5-7
    times ``wrist``."""
    f = friction * RATED_TORQUE / RATED_TORQUE[0]
    f[4:] *= wrist
    return [round(float(v), 4) for v in f]


def parse_offset(text: str) -> HoleDistribution:
    """``dx,dy`` [mm] as the campaign's fixed ``hole_offset_mm`` (its checks; SystemExit naming the flag)."""
    try:
        dx, dy = (float(v) for v in text.split(","))
        return HoleDistribution.from_config([dx, dy], 0.0)
    except ValueError as e:
        raise SystemExit(f"--hole-offset {text!r}: need dx,dy in mm ({e})") from None


def parse_variant(text: str) -> dict[str, Any]:
    """``KEY=VALUE;KEY=VALUE`` as checked simulator settings (SimConfig's schema; SystemExit naming it)."""
    items = [item.strip() for item in text.split(";") if item.strip()]
    try:
        return dict(SimConfig.schema().parse_overrides(items))
    except ValueError as e:
        raise SystemExit(f"--variant {text!r}: {e}") from None


def variant_label(settings: dict[str, Any]) -> str:
    """A short file-name-safe label of a variant's settings (its keys and values)."""
    def fmt(v: Any) -> str:
        return ",".join(f"{x:g}" for x in v) if isinstance(v, (list, tuple)) else f"{v:g}" \
            if isinstance(v, float) else str(v)
    return "_".join(f"{k}{fmt(v)}" for k, v in settings.items())


#: the paper's facts (issue targets in brackets): Algorithm 1 with 0.6 Nm at 4.5 Hz over +-3 mm (>= 45 of
#: 49 per shape); section III-B over +-1 mm, square: TRANSL 900 (>= 8 of 9), K_A 20 (<= 2 of 9)
PAPER_AMPLITUDE = {"oscillation_amplitude": 0.6}
PAPER_FACTS = (
    ("Alg. 1 square", "square", 3.0, {}),
    ("hexagon", "hexagon", 3.0, {}),
    ("circle", "circle", 3.0, {}),
    ("TRANSL 900", "square", 1.0, {"align_stiffness": [900.0, 900.0, 900.0, 5.0, 100.0, 100.0]}),
    ("K_A 20", "square", 1.0, {"align_stiffness": [400.0, 400.0, 400.0, 20.0, 100.0, 100.0]}),
)


def paper_facts(simulator: SimConfig, workers: int, extra: dict[str, Any] | None = None
                ) -> list[tuple[str, int, int]]:
    """(fact, inserted, points) of each of ``PAPER_FACTS`` under ``simulator``: Algorithm 1 through the
    sweep's own trial (``eda-ros sweep``) on 1 mm grids, with Algorithm 1's parameters ``extra`` under
    each fact's own."""
    import multiprocessing as mp

    from eda_ros.commands.sweep import grid

    jobs, facts = [], []
    for label, shape, range_mm, overrides in PAPER_FACTS:
        points = grid(range_mm, 1.0)
        facts.append((label, len(points)))
        values = {**PAPER_AMPLITUDE, **(extra or {}), **overrides}
        jobs += [(label, (shape, dx, dy, values, "algorithm1", simulator))
                 for dx, dy in points]
    with mp.get_context("spawn").Pool(min(workers, len(jobs))) as pool:
        results = pool.map(_fact_point, jobs)
    return [(label, sum(ok for lab, ok in results if lab == label), n) for label, n in facts]


def _fact_point(job: tuple[str, tuple[Any, ...]]) -> tuple[str, int]:
    from eda_ros.commands.sweep import sweep_point

    label, point = job
    return label, int(sweep_point(point)["success"])  # type: ignore[arg-type]


def real_scores(store: Path, log: Path) -> str:
    """How the candidate's store ranks the real trials of ``log``, and its k_x x k_y table against the
    log's."""
    from eda_ros.commands.fingerprint import store_sim_to_real

    try:
        s2r = store_sim_to_real(store, log, 100)
    except ValueError as e:
        return f"real trials: not ranked ({e})"
    sim, real = pair_rates(store, "k_x", "k_y"), pair_rates(log, "k_x", "k_y")
    diffs = [abs(a - b) for ra, rb in zip(sim.success_pct, real.success_pct, strict=True)
             for a, b in zip(ra, rb, strict=True) if np.isfinite(a) and np.isfinite(b)]
    row = "/".join(f"{v:.1f}" for v in sim.success_pct[0])
    robot = "/".join(f"{v:.1f}" for v in real.success_pct[0])
    return (f"real trials: ROC AUC {s2r.roc_auc:.3f}, top 100 {100 * s2r.top_success:.0f} %; k_x x k_y "
            f"mean |diff| {np.mean(diffs):.1f} points (soft k_x row {row}, robot {robot})")


def run_candidate(campaign: CampaignConfig, out: Path, shape: str, simulator: dict[str, object], trials: int,
                  workers: int, hole: HoleDistribution | None = None,
                  overrides: dict[str, Any] | None = None) -> Path:
    """The reduced campaign of one candidate's simulator settings (over ``campaign``'s) and hole
    displacement (None: the campaign's); returns its store."""
    cfg = dataclasses.replace(campaign, simulator={**campaign.simulator, **simulator},
                              hole=hole or campaign.hole)
    cfg = effective_config(cfg, overrides or {}, "grid")
    out.mkdir(parents=True, exist_ok=True)
    store = CampaignStore(out / STORE_NAME, cfg, shape)
    try:
        strategy = make_strategy("grid", cfg, trials)
        if strategy.done(store) < strategy.total:
            backend = make_backend("local", min(workers, trials), None)
            try:
                run_campaign(cfg, shape, dict(cfg.overrides), store, strategy, backend)
            finally:
                backend.close()
    finally:
        store.close()
    return out / STORE_NAME


def main() -> int:
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    ap.add_argument("--out", type=Path, required=True, help="directory of the candidates' stores")
    ap.add_argument("--trials", type=int, default=150, help="trials per candidate (the grid's first keys)")
    ap.add_argument("--workers", type=int, default=os.cpu_count() or 1)
    ap.add_argument("--friction", type=float, nargs="+", default=[1.0, 2.0, 3.0],
                    help="Coulomb friction of joint 1 [Nm]")
    ap.add_argument("--wrist", type=float, nargs="+", default=[1.0], help="factor of joints 5-7")
    ap.add_argument("--drive-spread", type=float, nargs="+", default=[None],
                    help="per trial: the drive friction times 1 +- this (default: the campaign's)")
    ap.add_argument("--mu", type=float, nargs="+", default=[None],
                    help="peg Coulomb coefficient against fixture and table (default: the campaign's)")
    ap.add_argument("--mu-spread", type=float, nargs="+", default=[None],
                    help="per trial: mu drawn from mu +- this (default: the campaign's)")
    ap.add_argument("--hole-offset", action="append", metavar="DX,DY",
                    help="teaching error: hole displaced from the taught pose [mm], one candidate per use "
                    "(--hole-offset=-0.3,-0.4 for a negative dx; default: the campaign's)")
    ap.add_argument("--residual", type=float, nargs="+", default=[None],
                    help="share of the drive friction left by the robot's torque loop, 0-1 (SimConfig "
                    "drive_friction_residual; default: the campaign's)")
    ap.add_argument("--load", type=float, nargs="+", default=[None],
                    help="every drive's friction grows by this times |its torque| (SimConfig "
                    "joint_friction_load_coefficient on all joints; default: the campaign's)")
    ap.add_argument("--variant", action="append", metavar="KEY=VALUE;...",
                    help="further simulator settings of one candidate (flat SimConfig keys, YAML values, "
                    "';' between them), one candidate per use; default: none")
    ap.add_argument("--shape", default="square")
    add_overrides(ap)  # the campaign's sequence, in every candidate
    ap.add_argument("--real-log", type=Path, default=None, metavar="TSV",
                    help="a real campaign of the shape: ROC AUC, top-100 real success, k_x x k_y table")
    ap.add_argument("--paper-facts", action="store_true",
                    help="also Algorithm 1 with the paper's numbers and section III-B (165 trials each)")
    ap.add_argument("--paper-yaw", type=float, default=None, metavar="DEG",
                    help="with --paper-facts: the hole of Algorithm 1's and section III-B's experiments "
                    "turned about its axis by this [deg] (SimConfig hole_yaw_error; default: the "
                    "candidate's)")
    ap.add_argument("--paper-set", action="append", default=[], metavar="KEY=VALUE",
                    help="with --paper-facts: an Algorithm 1 parameter for those experiments (as `eda-ros "
                    "sweep --set`), e.g. insert_distance=0.07")
    ap.add_argument("--reference", type=Path, default=None,
                    help="reference fingerprint (default config/fingerprint_square_real.yaml)")
    args = ap.parse_args()
    if args.trials < 1:
        raise SystemExit("--trials: must be >= 1")
    if any(f < 0 for f in args.friction) or any(w < 0 for w in args.wrist):
        raise SystemExit("--friction, --wrist: must be >= 0")
    campaign = CampaignConfig.from_yaml()
    try:
        overrides = parse_overrides(args.overrides, campaign.sequence, args.params_file)
        effective_config(campaign, overrides, "grid")
    except ValueError as e:
        raise SystemExit(str(e) if str(e).startswith("--set") else f"--set: {e}") from None
    try:
        paper_set = Algorithm1Params.schema().parse_overrides(args.paper_set)
    except ValueError as e:
        raise SystemExit(f"--paper-set: {e}") from None
    sim_defaults = SimConfig.from_yaml().replaced(campaign.simulator)
    candidates = []
    variants = [parse_variant(v) for v in args.variant] if args.variant else [{}]
    grid = itertools.product(args.friction, args.wrist, args.drive_spread, args.mu, args.mu_spread,
                             args.hole_offset or [None], args.residual, args.load, variants)
    for f, w, drive_spread, mu, spread, offset, residual, load, variant in grid:
        vec = friction_vector(f, w)
        sim: dict[str, object] = {"joint_coulomb_friction": vec}
        name, w_label = f"friction{f:g}_wrist{w:g}", f"{w:g}"
        mu_label = "campaign"
        if drive_spread is not None:
            sim["joint_friction_spread"] = drive_spread
            name += f"_spread{drive_spread:g}"
            w_label += f"+-{drive_spread:g}"
        if mu is not None:
            sim["lateral_friction"] = mu
            name += f"_mu{mu:g}"
            mu_label = f"{mu:g}"
        if spread is not None:
            sim["lateral_friction_spread"] = spread
            name += f"_muspread{spread:g}"
            mu_label += f"+-{spread:g}"
        if residual is not None:
            sim["drive_friction_residual"] = residual
            name += f"_residual{residual:g}"
            w_label += f"x{residual:g}"
        if load is not None:
            sim["joint_friction_load_coefficient"] = [load] * 7
            name += f"_load{load:g}"
            w_label += f"+{load:g}|tau|"
        if variant:
            sim.update(variant)
            name += "_" + variant_label(variant)
        hole = None if offset is None else parse_offset(offset)
        hole_label = "campaign" if hole is None else f"{hole.dx_mm[0]:g},{hole.dy_mm[0]:g}"
        if hole is not None:
            name += f"_hole{hole_label}"
        try:  # the simulator's own schema: every candidate valid before the first one runs
            sim_defaults.replaced(sim)
        except ValueError as e:
            raise SystemExit(f"{name}: {e}") from None
        candidates.append((f, w_label, mu_label, hole_label, sim, hole, name, vec))
    ref = load_reference(args.reference or config_file("fingerprint_square_real.yaml"))
    rows = []
    bins: list[tuple[str, dict[str, Any]]] = []
    scores: list[tuple[str, list[str]]] = []
    for f, w_label, mu_label, hole_label, sim, hole, name, vec in candidates:
        store = run_candidate(campaign, args.out / name, args.shape, sim, args.trials, args.workers, hole,
                              overrides)
        fp = fingerprint(store)
        cmp = fp.distance(ref)
        key = {n: fp[n].success_pct for n in ("k_z", "k_B", "k_C")}
        rows.append((cmp.mean_abs_diff, f, w_label, mu_label, hole_label, fp.success_pct, fp.trials, key,
                     vec, fp.partial_pct, cmp.partial_mean_abs_diff))
        bins.append((name, {n: fp[n].success_pct for n in PARAMETERS},
                     {n: fp[n].partial_pct for n in PARAMETERS}))
        facts = []
        if args.real_log is not None:
            facts.append(real_scores(store, args.real_log))
        if args.paper_facts:
            facts_sim = sim if args.paper_yaw is None else {**sim,
                                                            "hole_yaw_error": math.radians(args.paper_yaw)}
            done = paper_facts(sim_defaults.replaced(facts_sim), args.workers, paper_set)
            facts.append("paper: " + ", ".join(f"{label} {ok}/{n}" for label, ok, n in done))
        scores.append((name, facts))
    print(f"reference: {ref.source} ({ref.success_pct:.1f} % of {ref.trials})")
    print("friction     wrist           mu  hole [mm]  trials  success   MAD  partial  MAD | k_z low/high  "
          "k_B low/high  k_C low/high | friction [Nm]")
    for mad, f, w, mu_label, hole_label, rate, n, key, vec, part, part_mad in sorted(rows,
                                                                                  key=lambda r: r[0]):
        lohi = "  ".join(f"{key[k][0]:5.1f}/{key[k][-1]:5.1f}" for k in ("k_z", "k_B", "k_C"))
        print(f"{f:8g} {w:>9} {mu_label:>12} {hole_label:>10} {n:7d} {rate:7.1f} % {mad:5.1f} {part:6.1f} % "
              f"{part_mad:4.1f} | {lohi} | {vec}")
    print("\nlow / mid / high bins [%] of every parameter, per candidate (reference first), success and "
          "partial only:")
    reference = ("reference", {n: ref[n].success_pct for n in PARAMETERS},
                 {n: ref[n].partial_pct for n in PARAMETERS})
    for name, per, partial in [reference, *bins]:
        print(f"{name}")
        for label, rates in (("success", per), ("partial", partial)):
            print(f"{label:>10}  " + "  ".join(
                f"{n} {'/'.join(f'{v:.1f}' for v in rates[n]) if rates[n] is not None else '-'}"
                for n in PARAMETERS))
    if any(facts for _, facts in scores):
        print("\nthe real trials and the paper's facts, per candidate:")
        for name, facts in scores:
            print(f"{name}\n" + "\n".join(f"{'':>10}  {line}" for line in facts))
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
