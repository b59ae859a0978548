"""The registered tasks' experiments with their settings: the paper's four, ``lwr_reach`` and
any task registered in Rust (``experiment(name)``; ``tasks()`` lists them).

Each function returns an :class:`Experiment` with ``.plant`` (a callable actions (R, N) ->
outcomes (R, M)), ``.test_sets`` (``TestSet`` objects with ``name`` and ``targets`` (K, M)),
``.babbler(seed=...)`` and ``.evaluate(babbler)`` (a dict of reaching errors per test set).
Keyword ``settings`` are the keys of the CLI's settings.toml, over the paper's.
"""

from __future__ import annotations

from typing import Any, Dict, List, Optional, Tuple

from ._core import Experiment, Plant, TestSet
from ._core import tasks as _tasks


def planar_arm(dof: int = 10, **settings: Any) -> Experiment:
    """Sects. 4.2-4.3: a ``dof``-joint planar arm (links 1/dof m) reaching 2-D positions (m).
    Actions: joint angles (rad), shape (dof,); outcomes: end effector (x, y) in m."""
    return Experiment("planar-arm", {"dof": dof, **settings})


def arm_height(start: str = "elbow-up", **settings: Any) -> Experiment:
    """Sect. 4.1: a 2-joint arm controlling only the end-effector height (m).
    ``start``: "elbow-up" or "near-singular"."""
    return Experiment("arm-height", {"start": start, **settings})


def via_points(shape: str = "m", lasa_dir: Optional[str] = None, **settings: Any) -> Experiment:
    """Sect. 5.2: a DMP passing via points; ``shape`` the demonstration ("m" built in, or a
    LASA shape when ``lasa_dir`` holds the LASA data set). Actions: DMP weights; outcomes:
    the via points' positions."""
    via: Dict[str, Any] = dict(settings.pop("via", {}))
    if lasa_dir is not None:
        via["lasa_dir"] = str(lasa_dir)
        via.setdefault("lasa_shape", shape)
    else:
        via["shape"] = shape
    return Experiment("via-points", {"via": via, **settings})


def tasks() -> List[Tuple[str, str]]:
    """The registered tasks as ``(name, about)`` pairs, in registration order."""
    return list(_tasks())


def experiment(name: str, **settings: Any) -> Experiment:
    """The experiment of the registered task ``name`` with ``settings`` (the keys of the CLI's
    settings.toml) over its preset."""
    return Experiment(name, settings or None)


def lwr_reach(**settings: Any) -> Experiment:
    """Not in the paper: the 7-joint KUKA LWR 4 (shoulder at the origin) reaching 3-D flange
    positions (m) on a grid in front of it. Actions: joint angles (rad), shape (7,), within the
    joint ranges; outcomes: the flange's position (x, y, z) in m."""
    return Experiment("lwr-reach", settings or None)


def bin_picking(**settings: Any) -> Experiment:
    """Sect. 5.3: a KUKA LWR 4 reaching into a bin without collision. Actions: DMP weights
    and goal of 7 joints; outcomes: the tool point (m)."""
    return Experiment("bin-picking", settings or None)


__all__ = [
    "Experiment",
    "Plant",
    "TestSet",
    "tasks",
    "experiment",
    "planar_arm",
    "arm_height",
    "via_points",
    "bin_picking",
    "lwr_reach",
]
