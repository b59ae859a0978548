"""Runnable examples, each ``python -m skill_babbling.examples.NAME``:

- ``pusher_reach``, ``pusher_push``: skills of gymnasium's Pusher-v5 arm under MuJoCo's
  dynamics (extra ``mujoco``);
- ``mujoco_bin_check``: the bin-picking collision model against MuJoCo's contacts;
  ``mujoco_bin_run``: bin picking with MuJoCo as the plant (extra ``mujoco``);
- ``tune_plant``: σ_act and γ tuned for your plant with Ray Tune (extra ``ray``).

The Pusher examples write the CLI's run folder through :func:`skill_babbling.run_folder`
(settings.json, episodes.jsonl with the evaluations, checkpoint.json, skill.json,
summary.json) and their own measures to results.json.
"""

from __future__ import annotations

import json
import math
import os
from typing import Any, Dict

import numpy as np


def plain(x: Any) -> Any:
    """JSON-ready: NumPy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return plain(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


def results(out: str, summary: Dict[str, Any], **extra: Any) -> Dict[str, Any]:
    """The headline numbers of a run (the primary test set's error statistics in m, the time
    per episode in s and the plant's share of it, from ``summary``) with the example's own
    measures ``extra``, written whole to ``out/results.json`` and returned."""
    error = summary["final_evaluation"]["sets"][0]["error"]
    algorithm = summary["algorithm_seconds"]
    row = {
        "episodes": summary["episodes"],
        **{k: error[k] for k in ("median", "mean", "p25", "p75", "max")},
        "prototypes": summary["prototypes"],
        "time_per_episode": algorithm / max(summary["episodes"], 1),
        "plant_share": summary["plant_seconds"] / algorithm if algorithm > 0 else None,
        **extra,
    }
    path = os.path.join(out, "results.json")
    with open(path + ".tmp", "w") as f:
        json.dump(plain(row), f, indent=2)
        f.write("\n")
    os.replace(path + ".tmp", path)
    return row
