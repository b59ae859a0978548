"""Runnable examples, each ``python -m skill_babbling.examples.NAME``:

- ``pusher_reach``, ``pusher_push``: skills of gymnasium's Pusher-v5 arm under MuJoCo's
  dynamics (extra ``mujoco``);
- ``mujoco_bin_check``: the bin-picking collision model against MuJoCo's contacts;
  ``mujoco_bin_run``: bin picking with MuJoCo as the plant (extra ``mujoco``);
- ``tune_plant``: σ_act and γ tuned for your plant with Ray Tune (extra ``ray``).

The Pusher examples write a run folder through :class:`RunFolder`, the one place that knows its layout
(settings.json, episodes.jsonl, evaluations.jsonl, skill.json, summary.json), so that a
library-level run-folder API can replace it.
"""

from __future__ import annotations

import json
import math
import os
import sys
import tempfile
from typing import Any, Dict, Iterable, List, Optional

import numpy as np

SCHEDULE = (0, 10, 20, 50, 100, 200, 500, 1000, 2000, 3000, 5000, 10000)


def _plain(x: Any) -> Any:
    """JSON-ready: NumPy scalars and arrays to Python, non-finite floats to None."""
    if isinstance(x, dict):
        return {str(k): _plain(v) for k, v in x.items()}
    if isinstance(x, (list, tuple)):
        return [_plain(v) for v in x]
    if isinstance(x, np.ndarray):
        return _plain(x.tolist())
    if isinstance(x, (np.floating, float)):
        x = float(x)
        return x if math.isfinite(x) else None
    if isinstance(x, np.integer):
        return int(x)
    if isinstance(x, np.bool_):
        return bool(x)
    return x


class RunFolder:
    """The run folder ``out``: every file is written whole to a temporary file in the folder
    and moved into place with ``os.replace``, so a reader never sees half a file."""

    def __init__(self, out: str):
        self.out = os.fspath(out)
        os.makedirs(self.out, exist_ok=True)
        self._episodes: List[str] = []
        self._evaluations: List[str] = []

    def _write(self, name: str, text: str) -> str:
        path = os.path.join(self.out, name)
        fd, tmp = tempfile.mkstemp(dir=self.out, prefix=f".{name}.", suffix=".tmp")
        try:
            with os.fdopen(fd, "w") as f:
                f.write(text)
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    def settings(self, settings: Dict[str, Any]) -> str:
        return self._write("settings.json", json.dumps(_plain(settings), indent=2) + "\n")

    def episodes(self, rows: Iterable[Dict[str, Any]]) -> str:
        """Appends rows to episodes.jsonl (the whole file is rewritten atomically)."""
        self._episodes.extend(json.dumps(_plain(r)) for r in rows)
        return self._write("episodes.jsonl", "".join(s + "\n" for s in self._episodes))

    def evaluation(self, row: Dict[str, Any]) -> str:
        self._evaluations.append(json.dumps(_plain(row)))
        return self._write("evaluations.jsonl", "".join(s + "\n" for s in self._evaluations))

    def skill(self, babbler) -> str:
        fd, tmp = tempfile.mkstemp(dir=self.out, prefix=".skill.", suffix=".json")
        os.close(fd)
        try:
            babbler.save(tmp)
            path = os.path.join(self.out, "skill.json")
            os.replace(tmp, path)
        except BaseException:
            if os.path.exists(tmp):
                os.unlink(tmp)
            raise
        return path

    def summary(self, summary: Dict[str, Any]) -> str:
        return self._write("summary.json", json.dumps(_plain(summary), indent=2) + "\n")


def error_stats(errors: np.ndarray) -> Dict[str, float]:
    """median, mean, p25, p75, max of errors (m)."""
    e = np.asarray(errors, float)
    return {"median": float(np.median(e)), "mean": float(e.mean()),
            "p25": float(np.percentile(e, 25)), "p75": float(np.percentile(e, 75)),
            "max": float(e.max())}


class Progress:
    """A progress bar over ``total`` episodes: tqdm if installed, else a plain line on stderr
    (every 1 %). ``enabled=None``: when stderr is a terminal."""

    def __init__(self, total: int, enabled: Optional[bool] = None, desc: str = "babbling"):
        self.enabled = sys.stderr.isatty() if enabled is None else enabled
        self.total, self.n, self.desc = total, 0, desc
        self._bar = None
        if self.enabled:
            try:
                from tqdm import tqdm

                self._bar = tqdm(total=total, desc=desc, unit="ep", file=sys.stderr)
            except ImportError:
                self._bar = None

    def update(self, info: str = "") -> None:
        self.n += 1
        if not self.enabled:
            return
        if self._bar is not None:
            self._bar.update(1)
            if info:
                self._bar.set_postfix_str(info, refresh=False)
        elif self.n % max(1, self.total // 100) == 0 or self.n == self.total:
            sys.stderr.write(f"\r{self.desc}: {self.n}/{self.total} episodes {info}")
            if self.n == self.total:
                sys.stderr.write("\n")

    def write(self, text: str) -> None:
        if self._bar is not None:
            self._bar.write(text)
        else:
            print(text, file=sys.stderr)

    def close(self) -> None:
        if self._bar is not None:
            self._bar.close()


def run_babbling(babbler, plant, episodes: int, evaluate, folder: RunFolder,
                 schedule: Iterable[int] = SCHEDULE, progress: Optional[bool] = None,
                 log_every: int = 50) -> Dict[str, Any]:
    """Runs ``episodes`` episodes of ``babbler`` on ``plant`` (a callable with a
    ``plant_seconds`` counter), evaluating with ``evaluate(babbler) -> dict`` (it must hold
    ``errors``, an array, and may hold more) at episode 0, the ``schedule`` and the end.
    Writes episodes.jsonl (episode, wall seconds of the episode, the plant's share, the
    babbler's own time from the EpisodeReport, prototypes) and evaluations.jsonl. Returns
    the timing totals and the last evaluation."""
    import time

    points = sorted({0, episodes, *[s for s in schedule if 0 < s <= episodes]})
    bar = Progress(episodes, progress)
    rows: List[Dict[str, Any]] = []
    state = {"last": 0.0, "plant": plant.plant_seconds}
    totals = {"seconds": 0.0, "plant_seconds": 0.0, "algorithm_seconds": 0.0}
    last_eval: Dict[str, Any] = {}

    def on_episode(report) -> None:
        now = time.perf_counter()
        wall = now - state["last"]
        p = plant.plant_seconds - state["plant"]
        state["last"], state["plant"] = now, plant.plant_seconds
        rows.append({"episode": report.episode, "elapsed": wall, "plant": p,
                     "algorithm": report.elapsed, "prototypes": report.prototypes,
                     "invalid": report.invalid})
        totals["seconds"] += wall
        totals["plant_seconds"] += p
        totals["algorithm_seconds"] += report.elapsed
        bar.update(f"{report.prototypes} prototypes")
        if len(rows) >= log_every:
            folder.episodes(rows)
            rows.clear()

    def do_eval() -> Dict[str, Any]:
        t = time.perf_counter()
        ev = evaluate(babbler)
        errors = np.asarray(ev.pop("errors"), float)
        row = {"episode": babbler.episode, **error_stats(errors), **ev,
               "prototypes": len(babbler.prototypes), "seconds": time.perf_counter() - t}
        folder.evaluation(row)
        bar.write(f"episode {row['episode']}: median {row['median'] * 100:.2f} cm, "
                  f"mean {row['mean'] * 100:.2f} cm, {row['prototypes']} prototypes")
        return row

    try:
        for a, b in zip(points[:-1], points[1:]):
            if a == 0:
                last_eval = do_eval()
            state["last"], state["plant"] = time.perf_counter(), plant.plant_seconds
            babbler.run(plant, episodes=b - a, callback=on_episode, progress=False)
            last_eval = do_eval()
        if episodes == 0:
            last_eval = do_eval()
    finally:
        if rows:
            folder.episodes(rows)
        bar.close()
    n = max(babbler.episode, 1)
    totals.update({
        "episodes": babbler.episode,
        "time_per_episode": totals["seconds"] / n,
        "plant_per_episode": totals["plant_seconds"] / n,
        "plant_share": totals["plant_seconds"] / totals["seconds"] if totals["seconds"] else None,
    })
    return {"timing": totals, "final": last_eval}
