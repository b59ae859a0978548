"""MuJoCo as an independent check of the library's bin-picking collision model.

Loads the MJCF the library writes (``BinPicking().mjcf()``, the same as ``skill-babbling
export-mjcf bin-picking``) in MuJoCo and compares MuJoCo's contact verdict with the library's
``collides`` for random postures inside the joint ranges, optionally for every posture of the
learned motions of a run (``--run DIR``, a folder of ``skill-babbling run bin-picking --out
DIR``: the motions for the 64 test targets and for every prototype), and optionally for
postures near contact (``--boundary N``: library clearances uniform in [-1, 1] mm, by
bisection between a free and a colliding posture). For each disagreement it reports the library's clearance (how far the
posture is from contact). The last line is::

    agreement 0.99xx, max distance at disagreement d mm

over the random postures and the run's. Run as
``python -m skill_babbling.examples.mujoco_bin_check --postures 10000 [--run DIR]``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import skill_babbling as sb
from skill_babbling.mujoco_bin import MujocoBinPlant


def random_postures(task: sb.BinPicking, n: int, seed: int) -> np.ndarray:
    """``n`` postures uniform in the joint ranges, (n, 7) rad."""
    lim = task.joint_limits
    rng = np.random.default_rng(seed)
    return rng.uniform(lim[:, 0], lim[:, 1], size=(n, 7))


def run_postures(task: sb.BinPicking, run_dir: str) -> np.ndarray:
    """Every posture (goal and motion) of the run's learned motions for the test targets and
    the prototypes, (K, 7) rad."""
    skill = sb.load(run_dir)
    if skill.experiment != "bin-picking":
        raise SystemExit(f"{run_dir} holds a {skill.experiment} skill, not bin-picking")
    targets = sb.experiments.bin_picking().test_sets[0].targets
    targets = np.vstack([targets, skill.prototypes])
    actions = skill.predict(targets)
    motions = task.motion(actions)
    goals = np.clip(actions[:, -7:], task.joint_limits[:, 0], task.joint_limits[:, 1])
    return np.vstack([goals, motions.reshape(-1, 7)])


def boundary_postures(task: sb.BinPicking, q: np.ndarray, n: int, seed: int) -> np.ndarray:
    """``n`` postures near contact: library clearances spread uniformly over [-1, 1] mm, found
    by bisection on segments between free and colliding postures of ``q``, (n, 7) rad."""
    c = task.clearance(q)
    free, hit = q[c > 1e-3], q[c < -1e-3]
    if len(free) == 0 or len(hit) == 0:
        return np.empty((0, 7))
    rng = np.random.default_rng(seed)
    a = free[rng.integers(len(free), size=n)]
    b = hit[rng.integers(len(hit), size=n)]
    goal = rng.uniform(-1e-3, 1e-3, size=n)
    # The clearance is continuous along each segment, above the goal at a, below it at b.
    lo, hi = np.zeros(n), np.ones(n)
    for _ in range(40):
        mid = 0.5 * (lo + hi)
        above = task.clearance(a + mid[:, None] * (b - a)) > goal
        lo = np.where(above, mid, lo)
        hi = np.where(above, hi, mid)
    return a + lo[:, None] * (b - a)


def compare(task: sb.BinPicking, plant: MujocoBinPlant, q: np.ndarray, label: str) -> tuple:
    """Prints the agreement on ``q``; returns (agreeing count, total, |clearance| at disagreements)."""
    t0 = time.perf_counter()
    lib = task.collides(q)
    t1 = time.perf_counter()
    muj = plant.collides(q)
    t2 = time.perf_counter()
    off = np.flatnonzero(lib != muj)
    clearance = task.clearance(q[off]) if len(off) else np.empty(0)
    print(f"{label}: {len(q)} postures, {lib.mean():.1%} colliding (library), "
          f"{muj.mean():.1%} (MuJoCo); {len(q) - len(off)} agree, {len(off)} disagree "
          f"[library {1e6 * (t1 - t0) / len(q):.1f} us, MuJoCo {1e6 * (t2 - t1) / len(q):.1f} us per posture]")
    if not len(off):
        print("  no disagreement")
    else:
        d = np.abs(clearance)
        mj = plant.distance(q[off])
        print(f"  library clearance at disagreements: max {1e3 * d.max():.4f} mm, "
              f"median {1e3 * np.median(d):.4f} mm")
        for i, c, m in list(zip(off, clearance, mj))[:10]:
            print(f"    posture {i}: library {'collides' if lib[i] else 'free'}, clearance "
                  f"{1e3 * c:+.5f} mm; MuJoCo distance {1e3 * m:+.5f} mm")
    return len(q) - len(off), len(q), np.abs(clearance)


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--postures", type=int, default=10000, help="random postures (default 10000)")
    p.add_argument("--seed", type=int, default=1, help="seed of the random postures (default 1)")
    p.add_argument("--run", help="a bin-picking run folder: also check its learned motions")
    p.add_argument("--boundary", type=int, default=0,
                   help="also check this many postures within 1 mm of contact (default 0)")
    args = p.parse_args(argv)
    if args.postures < 0 or args.boundary < 0:
        p.error("--postures and --boundary must be >= 0")

    task = sb.BinPicking()
    plant = MujocoBinPlant(task)
    print(f"{plant}; MuJoCo {__import__('mujoco').__version__}")

    # The kinematics first: MuJoCo's sites against the library's frames.
    q = random_postures(task, args.postures, args.seed)
    k = min(len(q), 1000)
    if k:
        fk = np.abs(plant.frames(q[:k]) - task.frames(q[:k])).max()
        print(f"forward kinematics: max |MuJoCo - library| over {k} postures, 9 points: {fk:.2e} m")

    agree, total, dist = compare(task, plant, q, "random postures") if len(q) else (0, 0, np.empty(0))
    if args.run:
        r = compare(task, plant, run_postures(task, args.run), f"learned motions of {args.run}")
        agree, total, dist = agree + r[0], total + r[1], np.concatenate([dist, r[2]])
    if args.boundary:
        b = boundary_postures(task, random_postures(task, 2000, args.seed + 1), args.boundary, args.seed)
        compare(task, plant, b, "postures within 1 mm of contact")
    if total == 0:
        p.error("nothing to compare: give --postures > 0 or --run")
    worst = 1e3 * dist.max() if len(dist) else 0.0
    print(f"agreement {agree / total:.4f}, max distance at disagreement {worst:.3f} mm")
    return 0


if __name__ == "__main__":
    sys.exit(main())
