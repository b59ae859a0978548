"""Tune the exploration of skill babbling (σ_act, γ) for your own plant with Ray Tune.

    python -m skill_babbling.examples.tune_plant --samples 16 --episodes 300 --out runs/tune

The objective is the median reaching error on a test set after ``--episodes`` episodes (the
mean over ``--seeds`` seeds, so that one lucky seed does not win). The plant here is a
5-joint planar arm written in NumPy; replace :func:`make_task` with your plant, its
demonstration, its action bounds and its test targets, and the rest stays as it is.
Needs ``pip install "skill-babbling[ray]"``.
"""

from __future__ import annotations

import argparse
import os
from typing import Any, Dict, Optional, Sequence

import numpy as np

import skill_babbling as sb


def make_task() -> Dict[str, Any]:
    """Your task: ``plant`` (actions (R, N) -> outcomes (R, M)), the demonstration
    ``initial_action`` (N,), ``bounds`` ((N,), (N,)) and ``targets`` (K, M)."""
    n = 5
    lower = np.r_[-0.3 * np.pi, np.zeros(n - 1)]  # rad
    upper = np.r_[0.3 * np.pi, np.full(n - 1, 2 * np.pi / (n - 1))]

    def arm(q: np.ndarray) -> np.ndarray:
        """Joint angles (R, n) rad -> hand positions (R, 2) m; links 1/n m."""
        phi = np.cumsum(np.atleast_2d(q), axis=1)
        return np.stack([np.cos(phi).sum(1), np.sin(phi).sum(1)], axis=1) / n

    # Test targets: hand positions of random postures (a set the arm surely reaches).
    rng = np.random.default_rng(0)
    targets = arm(rng.uniform(lower, upper, size=(100, n)))
    return {"plant": arm, "initial_action": 0.5 * (lower + upper), "bounds": (lower, upper),
            "targets": targets}


def objective(config: Dict[str, Any], task: Dict[str, Any], episodes: int,
              seeds: Sequence[int]) -> float:
    """Mean over ``seeds`` of the median reaching error (m) after ``episodes`` episodes."""
    plant, y0, targets = task["plant"], task["initial_action"], task["targets"]
    errors = []
    for seed in seeds:
        b = sb.Babbler(y0, plant(y0[None])[0], rollouts=10, gamma=config["gamma"],
                       sigma_act=config["sigma_act"], bounds=task["bounds"], seed=seed)
        b.run(plant, episodes=episodes, progress=False)
        errors.append(np.median(np.linalg.norm(plant(b.predict(targets)) - targets, axis=1)))
    return float(np.mean(errors))


def tune_exploration(samples: int = 16, episodes: int = 300, seeds: Sequence[int] = (1, 2),
                     out: Optional[str] = None, address: Optional[str] = None,
                     num_cpus: Optional[int] = None) -> Dict[str, Any]:
    """Searches σ_act (log-uniform in [0.02, 1] rad) and γ (uniform in [0.02, 0.3] m) with
    ``samples`` Tune trials; returns the best settings and their objective."""
    from ray import tune

    from skill_babbling.ray import init

    init(address, num_cpus)
    task = make_task()

    def trainable(config: Dict[str, Any]) -> None:
        tune.report({"median_error": objective(config, task, episodes, seeds)})

    tuner = tune.Tuner(
        trainable,
        param_space={"sigma_act": tune.loguniform(0.02, 1.0), "gamma": tune.uniform(0.02, 0.3)},
        tune_config=tune.TuneConfig(metric="median_error", mode="min", num_samples=samples),
        run_config=tune.RunConfig(
            name="skill-babbling-tune",
            storage_path=os.path.abspath(out or os.path.join("runs", "tune")),
            verbose=0,
        ),
    )
    best = tuner.fit().get_best_result()
    return {"sigma_act": best.config["sigma_act"], "gamma": best.config["gamma"],
            "median_error": best.metrics["median_error"]}


def main(argv: Optional[Sequence[str]] = None) -> Dict[str, Any]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--samples", type=int, default=16, help="Tune trials")
    p.add_argument("--episodes", type=int, default=300, help="episodes per babbling run")
    p.add_argument("--seeds", default="1,2", help="babbling seeds per trial")
    p.add_argument("--out", default=None, help="Tune's storage folder")
    p.add_argument("--address", default=None, help="Ray cluster (default: a local Ray)")
    p.add_argument("--num-cpus", type=int, default=None)
    a = p.parse_args(argv)
    best = tune_exploration(a.samples, a.episodes, [int(s) for s in a.seeds.split(",")],
                            a.out, a.address, a.num_cpus)
    print(f"best: sigma_act {best['sigma_act']:.3f} rad, gamma {best['gamma']:.3f} m: median "
          f"error {best['median_error'] * 100:.2f} cm after {a.episodes} episodes")
    return best


if __name__ == "__main__":
    main()
