"""Babble point reaching with gymnasium's Pusher-v5 arm (MuJoCo) from one posture.

    python -m skill_babbling.examples.pusher_reach --episodes 3000 --seed 1 --out runs/reach-1

The action is a goal posture (7 joint angles) executed by a PD controller until the arm
settles; the outcome is the 3-D position of body ``tips_arm``. The test set is a 5 cm grid
inside the region the arm reaches around the demonstration (see
:func:`skill_babbling.mujoco.reach_test_set`); every evaluation executes the predicted
postures in the simulator. Writes the CLI's run folder to ``--out`` (settings.json,
episodes.jsonl with the evaluations, checkpoint.json, skill.json, summary.json; ``--resume``
continues it) and the example's own measures to results.json.
"""

from __future__ import annotations

import argparse
import time
from typing import Any, Dict, Optional, Sequence

import numpy as np

import skill_babbling as sb
from skill_babbling.examples import plain, results
from skill_babbling.mujoco import PusherReach, reach_demonstration, reach_test_set

# Chosen on 1000-episode runs of seed 1 (median / mean test error at episode 1000): the
# paper's ELM (H = 250, input weights U[-2, 2]) 2.4 / 3.5 cm at 500 episodes (2.2 / 3.3
# at 100; not run longer); the targets are in metres and the region spans only ~0.7 m, so with a = 2 the hidden
# features are almost linear over it: a = 6 gave 1.9 / 2.4 cm, a = 6 with H = 600 0.9 / 1.1 cm
# (0.6 / 1.3 cm already at episode 100); the LLM 0.8 / 1.4 cm at 1000 but 7.5 cm at 100.
# γ = 5 cm, R = 10, σ_act = 0.1 rad.
DEFAULTS = dict(episodes=3000, seed=1, rollouts=10, gamma=0.05, sigma_act=0.1,
                learner="elm", hidden=600, input_range=6.0, spacing=0.05, backend="rollout")


def learner_of(name: str, hidden: Optional[int], input_range: Optional[float] = None):
    if name == "elm":
        return sb.Elm(hidden=hidden, input_range=input_range)
    if name == "llm":
        return "llm"
    raise ValueError(f"--learner {name!r}: elm or llm")


def main(argv: Optional[Sequence[str]] = None) -> Dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=DEFAULTS["episodes"])
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"])
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--rollouts", type=int, default=DEFAULTS["rollouts"])
    p.add_argument("--gamma", type=float, default=DEFAULTS["gamma"], help="m")
    p.add_argument("--sigma-act", type=float, default=DEFAULTS["sigma_act"], help="rad")
    p.add_argument("--sigma-task", type=float, default=None, help="m (default 0.75 gamma)")
    p.add_argument("--learner", default=DEFAULTS["learner"], choices=["elm", "llm"])
    p.add_argument("--hidden", type=int, default=DEFAULTS["hidden"], help="ELM hidden neurons")
    p.add_argument("--input-range", type=float, default=DEFAULTS["input_range"],
                   help="ELM input weights from U[-a, a] (targets in m)")
    p.add_argument("--spacing", type=float, default=DEFAULTS["spacing"], help="test grid, m")
    p.add_argument("--backend", default=DEFAULTS["backend"], choices=["rollout", "python"])
    p.add_argument("--eval-every", type=int, default=100, help="episodes between evaluations")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--force", action="store_true", help="overwrite a finished run in --out")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    a = p.parse_args(argv)

    started = time.perf_counter()
    plant = PusherReach(backend=a.backend)
    y0 = reach_demonstration()
    x0 = plant(y0[None])[0]
    test = reach_test_set(plant, spacing=a.spacing)
    targets = test["targets"]
    task = {
        "task": "pusher-reach", "model": "gymnasium Pusher-v5 (pusher_v5.xml)",
        "hidden": a.hidden, "input_range": a.input_range, "demonstration_outcome": x0,
        "plant": {"kp": plant.sim.kp, "kd": plant.sim.kd, "tol_rad_s": plant.tol,
                  "max_time_s": plant.max_time, "contacts": False, "backend": a.backend,
                  "start": plant.start},
        "test_set": {"rule": "reach_test_set: 20000 postures demo±0.5 rad (seed 0), grid over "
                             "their tips_arm bounding box, keep points within 2 cm of a sample "
                             "and >= 5 cm above the table", "spacing": a.spacing,
                     "targets": len(targets)},
    }
    babbler = sb.Babbler(y0, x0, rollouts=a.rollouts, gamma=a.gamma, sigma_act=a.sigma_act,
                         sigma_task=a.sigma_task, bounds=plant.bounds,
                         learner=learner_of(a.learner, a.hidden, a.input_range), seed=a.seed)
    summary = sb.run_folder(babbler, plant, a.out, {"grid": targets}, episodes=a.episodes,
                            eval_every=a.eval_every, name="pusher-reach", task=plain(task),
                            resume=a.resume, force=a.force, progress=a.progress)
    row = results(a.out, summary, inside=float(np.mean(babbler.inside(targets))),
                  targets=len(targets), seconds=time.perf_counter() - started)
    print(f"{a.out}: median {row['median'] * 100:.2f} cm, mean {row['mean'] * 100:.2f} cm "
          f"after {row['episodes']} episodes, {row['time_per_episode'] * 1e3:.1f} ms/episode "
          f"({row['plant_share'] * 100:.0f} % plant)")
    return row


if __name__ == "__main__":
    main()
