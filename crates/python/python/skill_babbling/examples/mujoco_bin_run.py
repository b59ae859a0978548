"""Skill babbling of bin picking with MuJoCo as the plant (Sect. 5.3).

The babbler has the bin-picking experiment's settings (``sb.experiments.bin_picking()``);
its rollouts run on :class:`skill_babbling.mujoco_bin.MujocoBinPlant`, which takes the forward
kinematics and the collisions from MuJoCo (the DMP motions from the library). Every
``--every`` episodes and at the end, the learned motions for the 64 test targets are executed
on the MuJoCo plant (share collision-free, reaching error) and, for comparison, on the Rust
plant. With ``--rust`` the same run is repeated on the Rust plant for the time per episode.
Run as ``python -m skill_babbling.examples.mujoco_bin_run --episodes 5000``.
"""

from __future__ import annotations

import argparse
import sys
import time

import numpy as np

import skill_babbling as sb
from skill_babbling.mujoco_bin import MujocoBinPlant, evaluate_motions


def report(label: str, episode: int, exp, plant: MujocoBinPlant, babbler) -> dict:
    targets = exp.test_sets[0].targets
    r = evaluate_motions(plant, babbler, targets)
    _, rust_free = exp.plant.rollout(babbler.predict(targets))
    print(f"{label} episode {episode}: {len(babbler.prototypes)} prototypes; "
          f"test motions collision-free {r['collision_free']:.1%} on MuJoCo "
          f"({rust_free.mean():.1%} on the Rust plant, {int((r['feasible'] != rust_free).sum())} differ); "
          f"median error {1e3 * r['median_error']:.2f} mm, max {1e3 * r['max_error']:.2f} mm", flush=True)
    return r


def main(argv=None) -> int:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=5000, help="episode budget (default 5000)")
    p.add_argument("--seed", type=int, default=1, help="seed of the run (default 1)")
    p.add_argument("--every", type=int, default=1000, help="evaluate every this many episodes")
    p.add_argument("--out", help="save the learned skill to this folder")
    p.add_argument("--rust", action="store_true", help="also run the same babbler on the Rust plant")
    args = p.parse_args(argv)
    if args.episodes < 1 or args.every < 1:
        p.error("--episodes and --every must be >= 1")

    exp = sb.experiments.bin_picking()
    plant = MujocoBinPlant()
    babbler = exp.babbler(seed=args.seed)
    print(f"{exp}, {plant}, seed {args.seed}, {args.episodes} episodes", flush=True)
    report("MuJoCo plant", 0, exp, plant, babbler)

    elapsed = 0.0
    done = 0
    while done < args.episodes:
        n = min(args.every, args.episodes - done)
        t = time.perf_counter()
        babbler.run(plant, episodes=n, progress=False)
        elapsed += time.perf_counter() - t
        done += n
        print(f"  {elapsed:.1f} s so far, {1e3 * elapsed / done:.2f} ms per episode", flush=True)
        r = report("MuJoCo plant", done, exp, plant, babbler)
    mj_ms = 1e3 * elapsed / done
    if args.out:
        print(f"saved {babbler.save(args.out)}")

    line = (f"MuJoCo plant: {r['collision_free']:.1%} of the 64 test motions collision-free at "
            f"episode {done}, {mj_ms:.2f} ms per episode")
    if args.rust:
        rust = exp.babbler(seed=args.seed)
        t = time.perf_counter()
        rust.run(exp.plant, episodes=args.episodes, progress=False)
        rust_ms = 1e3 * (time.perf_counter() - t) / args.episodes
        rr = report("Rust plant", args.episodes, exp, plant, rust)
        line += (f"; Rust plant (same settings and seed): {rr['collision_free']:.1%} collision-free "
                 f"(checked on MuJoCo), {rust_ms:.2f} ms per episode")
    print(line)
    return 0


if __name__ == "__main__":
    sys.exit(main())
