"""Babble pushing the object on the table with gymnasium's Pusher-v5 arm (MuJoCo).

    python -m skill_babbling.examples.pusher_push --episodes 1500 --seed 1 --out runs/push-1

The action is the parameter vector of a joint-space DMP (7 joints × G weights and the goal
posture), started from one hand-designed push (:func:`skill_babbling.mujoco.push_demonstration`);
the outcome is the object's final (x, y) on the table. The test set is a 2 cm grid over the
object positions that random perturbations of the demonstration reach
(:func:`skill_babbling.mujoco.push_test_set`); every evaluation executes the predicted DMPs.
Writes the CLI's run folder to ``--out`` (settings.json, episodes.jsonl with the evaluations,
checkpoint.json, skill.json, summary.json; ``--resume`` continues it), the example's own
measures to results.json and, if matplotlib is installed, push.png.
"""

from __future__ import annotations

import argparse
import os
import time
from typing import Any, Dict, Optional, Sequence

import numpy as np

import skill_babbling as sb
from skill_babbling.examples import plain, results
from skill_babbling.mujoco import PusherPush, push_test_set

# Measured (1500 episodes, 166 test targets, errors of the executed predictions): the paper's
# ELM, seed 1: median 6.6 cm, mean 8.1 cm, 97 % of the targets inside the explored workspace;
# the reaching settings (H = 600, a = 8), seeds 1-3: median 6.9 / 6.3 / 7.5 cm, mean
# 8.4 / 8.6 / 8.9 cm, 96-98 % inside (from 12.5 cm with the demonstration alone). Coverage is
# not the limit, the learner's averaging is: frictionless contacts push the object along the
# cross bar's normal, so most actions move it along the line of the demonstration and the
# positions off that line come from glancing contacts whose actions differ a lot from their
# neighbours' (a multi-valued, discontinuous map that a smooth inverse model averages).
DEFAULTS = dict(episodes=1500, seed=1, rollouts=10, gamma=0.02, sigma_rel=0.3, sigma_goal=0.1,
                basis=6, learner="elm", hidden=None, input_range=None, spacing=0.02)


def figure(path: str, plant: PusherPush, targets, reached, errors, prototypes, demo_outcome) -> Optional[str]:
    """push.png: test targets, the object positions the final skill reaches for them (colour:
    error), the babbler's prototypes, the object's start and the demonstration's outcome.
    Returns None when matplotlib is missing."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        return None
    fig, ax = plt.subplots(figsize=(7, 6))
    ax.scatter(prototypes[:, 0], prototypes[:, 1], s=4, c="0.8", label="prototypes")
    ax.scatter(targets[:, 0], targets[:, 1], s=14, facecolors="none", edgecolors="k",
               linewidths=0.6, label="test targets")
    ok = np.isfinite(reached).all(axis=1)
    sc = ax.scatter(reached[ok, 0], reached[ok, 1], s=10, c=errors[ok] * 100, cmap="viridis",
                    label="reached")
    fig.colorbar(sc, ax=ax, label="error (cm)")
    s = plant.object_start()
    ax.plot(*s, "r+", ms=14, mew=2, label="object start")
    ax.plot(*demo_outcome, "rx", ms=10, mew=2, label="demonstration")
    ax.set_xlabel("x (m)")
    ax.set_ylabel("y (m)")
    ax.set_aspect("equal")
    ax.legend(loc="best", fontsize=8)
    ax.set_title("Pusher-v5: final object positions")
    fig.tight_layout()
    tmp = path + ".tmp.png"
    fig.savefig(tmp, dpi=120)
    plt.close(fig)
    os.replace(tmp, path)
    return path


def main(argv: Optional[Sequence[str]] = None) -> Dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--episodes", type=int, default=DEFAULTS["episodes"])
    p.add_argument("--seed", type=int, default=DEFAULTS["seed"])
    p.add_argument("--out", required=True, help="run folder")
    p.add_argument("--rollouts", type=int, default=DEFAULTS["rollouts"])
    p.add_argument("--gamma", type=float, default=DEFAULTS["gamma"], help="m")
    p.add_argument("--sigma-rel", type=float, default=DEFAULTS["sigma_rel"],
                   help="σ_act of the DMP weights, times each joint's RMS weight")
    p.add_argument("--sigma-goal", type=float, default=DEFAULTS["sigma_goal"],
                   help="σ_act of the DMP goal, rad")
    p.add_argument("--basis", type=int, default=DEFAULTS["basis"], help="DMP basis functions G")
    p.add_argument("--learner", default=DEFAULTS["learner"], choices=["elm", "llm"])
    p.add_argument("--hidden", type=int, default=DEFAULTS["hidden"])
    p.add_argument("--input-range", type=float, default=DEFAULTS["input_range"])
    p.add_argument("--spacing", type=float, default=DEFAULTS["spacing"], help="test grid, m")
    p.add_argument("--backend", default="rollout", choices=["rollout", "python"])
    p.add_argument("--eval-every", type=int, default=100, help="episodes between evaluations")
    p.add_argument("--resume", action="store_true", help="continue the run in --out")
    p.add_argument("--force", action="store_true", help="overwrite a finished run in --out")
    p.add_argument("--progress", action=argparse.BooleanOptionalAction, default=None)
    a = p.parse_args(argv)

    started = time.perf_counter()
    plant = PusherPush(basis=a.basis, backend=a.backend)
    y0 = plant.initial_action
    x0 = plant(y0[None])[0]
    test = push_test_set(plant, spacing=a.spacing)
    targets = test["targets"]
    sigma = plant.action_noise(rel=a.sigma_rel, goal=a.sigma_goal)
    task = {
        "task": "pusher-push", "model": "gymnasium Pusher-v5 (pusher_v5.xml)",
        "sigma_rel": a.sigma_rel, "sigma_goal": a.sigma_goal,
        "dmp": {"basis": a.basis, "samples": len(plant.demo), "hold_steps": plant.hold,
                "settle_steps": plant.settle_steps, "with_goal": True},
        "demonstration": plant.demo, "demonstration_outcome": x0,
        "object_start": plant.object_start(),
        "plant": {"kp": plant.sim.kp, "kd": plant.sim.kd, "backend": a.backend,
                  "contacts": True, "solimp": [0.99, 0.999, 0.001]},
        "test_set": {"rule": "push_test_set: 1000 DMP actions demo + 3 sigma noise (seed 0), "
                             "2-D grid over the final object positions that moved >= 1 cm, "
                             "keep points within 1 cm of one", "spacing": a.spacing,
                     "targets": len(targets)},
    }
    learner = sb.Elm(hidden=a.hidden, input_range=a.input_range) if a.learner == "elm" else "llm"
    babbler = sb.Babbler(y0, x0, rollouts=a.rollouts, gamma=a.gamma, sigma_act=sigma,
                         bounds=plant.action_bounds(), learner=learner, seed=a.seed)
    summary = sb.run_folder(babbler, plant, a.out, {"grid": targets}, episodes=a.episodes,
                            eval_every=a.eval_every, name="pusher-push", task=plain(task),
                            resume=a.resume, force=a.force, progress=a.progress)
    # The final skill once more, in chunks of 100 rollouts, for the figure and the shares.
    reached = np.concatenate([plant(babbler.predict(targets[i:i + 100]))
                              for i in range(0, len(targets), 100)])
    errors = np.linalg.norm(reached - targets, axis=1)
    errors[~np.isfinite(errors)] = np.inf
    fig = figure(os.path.join(a.out, "push.png"), plant, targets, reached, errors,
                 babbler.prototypes, x0)
    row = results(a.out, summary, inside=float(np.mean(babbler.inside(targets))),
                  within_2cm=float(np.mean(errors <= 0.02)),
                  within_1cm=float(np.mean(errors <= 0.01)), targets=len(targets),
                  demonstration_push_m=float(np.linalg.norm(x0 - plant.object_start())),
                  figure=fig, seconds=time.perf_counter() - started)
    print(f"{a.out}: median {row['median'] * 100:.2f} cm, mean {row['mean'] * 100:.2f} cm, "
          f"{row['within_2cm'] * 100:.0f} % within 2 cm, {row['inside'] * 100:.0f} % inside "
          f"after {row['episodes']} episodes, {row['time_per_episode'] * 1e3:.1f} ms/episode "
          f"({row['plant_share'] * 100:.0f} % plant)")
    return row


if __name__ == "__main__":
    main()
