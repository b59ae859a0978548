"""MuJoCo as the bin-picking plant (Sect. 5.3): the robot and cell of
:meth:`skill_babbling.BinPicking.mjcf` loaded in MuJoCo, which decides the forward kinematics
(the tool point) and the collisions; the library only turns actions into joint motions (the
DMP rollout, :meth:`BinPicking.motion`).

Needs ``mujoco`` (``pip install mujoco``); importing this module without it raises ImportError.

Shapes: R actions, N = 77 action dimensions (70 DMP weights, the goal's 7 joints in rad),
K postures of 7 joint angles (rad), S postures per motion; lengths in metres.
"""

from __future__ import annotations

from typing import Any, Dict, Optional, Tuple

import mujoco
import numpy as np

from ._core import BinPicking

__all__ = ["MujocoBinPlant", "evaluate_motions"]


class MujocoBinPlant:
    """The bin-picking plant with MuJoCo's kinematics and contacts.

    ``plant(actions)`` (R, N) returns ``(outcomes (R, 3), feasible (R,), motions (R, S, 7))``
    like the experiment's own plant (the motions feed the path-length criterion): the outcome is MuJoCo's ``tool`` site at the goal posture; a rollout
    is feasible when the goal and every posture of its motion keep the joint ranges (MuJoCo's
    ``jnt_range``) and MuJoCo finds no contact. Only the contact pairs of the MJCF collide: the
    ones the library checks. Non-finite actions give a NaN outcome, infeasible, as in Rust.

    ``task``: a :class:`BinPicking` to reuse (default: a new one). ``margin``: a distance in
    metres added to every contact pair, so that postures closer than that count as colliding
    (default 0, the library's verdict).
    """

    def __init__(self, task: Optional[BinPicking] = None, margin: float = 0.0) -> None:
        if not np.isfinite(margin) or margin < 0:
            raise ValueError(f"`margin` must be a finite distance >= 0 m, got {margin}")
        self.task = task if task is not None else BinPicking()
        self.model = mujoco.MjModel.from_xml_string(self.task.mjcf())
        self.model.pair_margin[:] = margin
        self.data = mujoco.MjData(self.model)
        m = self.model
        if m.nq != 7 or m.njnt != 7:
            raise ValueError(f"the MJCF has {m.njnt} joints / nq = {m.nq}, expected 7")
        ids = [m.joint(f"joint{k}").id for k in range(1, 8)]
        # qpos addresses of joint1..joint7: q[k] goes to joint k + 1 whatever MuJoCo's order.
        self._qadr = np.array([m.jnt_qposadr[i] for i in ids])
        self.lower = m.jnt_range[ids, 0].copy()
        self.upper = m.jnt_range[ids, 1].copy()
        self._tool = m.site("tool").id
        self._frames = [m.site(f"frame{k}").id for k in range(8)] + [self._tool]
        bounds = self.task.bounds
        assert bounds is not None
        self._bounds = bounds
        self.action_dim = self.task.action_dim
        self.outcome_dim = 3

    # --- single postures -------------------------------------------------------------------

    def _set(self, q: np.ndarray) -> None:
        self.data.qpos[self._qadr] = q
        # Positions of bodies, geoms and sites: all that the contacts and sites need.
        mujoco.mj_kinematics(self.model, self.data)

    def _contact(self) -> bool:
        mujoco.mj_collision(self.model, self.data)
        return self.data.ncon > 0

    def posture_collides(self, q: Any) -> bool:
        """Whether MuJoCo finds a contact at posture ``q`` (7,) rad (joint ranges not checked)."""
        self._set(np.asarray(q, dtype=float))
        return self._contact()

    def collides(self, q: Any) -> np.ndarray:
        """MuJoCo's contact verdict for postures ``q`` (K, 7) rad: (K,) bools."""
        q = _postures(q)
        out = np.empty(len(q), dtype=bool)
        for i, row in enumerate(q):
            self._set(row)
            out[i] = self._contact()
        return out

    def frames(self, q: Any) -> np.ndarray:
        """MuJoCo's positions of sites ``frame0``..``frame7`` and ``tool`` for postures ``q``
        (K, 7) rad: (K, 9, 3) m, comparable to :meth:`BinPicking.frames`."""
        q = _postures(q)
        out = np.empty((len(q), len(self._frames), 3))
        for i, row in enumerate(q):
            self._set(row)
            out[i] = self.data.site_xpos[self._frames]
        return out

    def tool_point(self, q: Any) -> np.ndarray:
        """MuJoCo's tool point for postures ``q`` (K, 7) rad: (K, 3) m."""
        return self.frames(q)[:, -1]

    def distance(self, q: Any, distmax: float = 1.0) -> np.ndarray:
        """MuJoCo's smallest signed distance over the contact pairs (``mj_geomDistance``) for
        postures ``q`` (K, 7) rad: (K,) m, negative = penetration, capped at ``distmax``."""
        q = _postures(q)
        m = self.model
        pairs = list(zip(m.pair_geom1, m.pair_geom2))
        out = np.empty(len(q))
        for i, row in enumerate(q):
            self._set(row)
            out[i] = min(mujoco.mj_geomDistance(m, self.data, g1, g2, distmax, None) for g1, g2 in pairs)
        return out

    # --- rollouts ----------------------------------------------------------------------------

    def rollout(self, actions: Any) -> Tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``(outcomes (R, 3) m, feasible (R,) bools, motions (R, S, 7) rad)`` of actions
        (R, N), each clipped to the task's bounds first (as the experiment's plant does). The
        motions are what the experiment's path-length criterion weighs (NaN for a non-finite
        action)."""
        a = np.asarray(actions, dtype=float)
        if a.ndim != 2 or a.shape[1] != self.action_dim:
            raise ValueError(f"`actions` must have shape (R, {self.action_dim}), got shape {a.shape}")
        outcomes = np.full((len(a), 3), np.nan)
        feasible = np.zeros(len(a), dtype=bool)
        paths = np.full((len(a), self.task.steps, 7), np.nan)
        ok = np.isfinite(a).all(axis=1)
        if not ok.any():
            return outcomes, feasible, paths
        a = np.clip(a[ok], self._bounds[0], self._bounds[1])
        paths[ok] = self.task.motion(a, clip=False)
        rows = np.flatnonzero(ok)
        for r, y, motion in zip(rows, a, paths[ok]):
            goal = y[-7:]
            self._set(goal)
            outcomes[r] = self.data.site_xpos[self._tool]
            # The goal first, then every step until the first violation (as the Rust plant).
            free = self._inside(goal) and not self._contact()
            if free:
                inside = ((motion >= self.lower) & (motion <= self.upper)).all(axis=1)
                free = bool(inside.all())
            if free:
                for q in motion:
                    self._set(q)
                    if self._contact():
                        free = False
                        break
            feasible[r] = free
        return outcomes, feasible, paths

    __call__ = rollout

    def _inside(self, q: np.ndarray) -> bool:
        return bool(((q >= self.lower) & (q <= self.upper)).all())

    def __repr__(self) -> str:
        return f"MujocoBinPlant({self.model.ngeom} geoms, {self.model.npair} contact pairs)"


def _postures(q: Any) -> np.ndarray:
    q = np.asarray(q, dtype=float)
    if q.ndim == 1:
        q = q[None]
    if q.ndim != 2 or q.shape[1] != 7:
        raise ValueError(f"`q` must have shape (K, 7) (rad), got shape {q.shape}")
    if not np.isfinite(q).all():
        raise ValueError("`q` must be finite")
    return q


def evaluate_motions(plant: MujocoBinPlant, model: Any, targets: Any) -> Dict[str, Any]:
    """Executes the motions that ``model`` (a ``Babbler`` or a loaded ``Skill``) gives for
    ``targets`` (K, 3) m on ``plant``: a dict with ``collision_free`` (share of the K motions
    feasible), ``feasible`` (K,) bools, ``errors`` (K,) m (tool point at the goal to the target)
    and their ``median_error`` and ``max_error``."""
    targets = np.asarray(targets, dtype=float)
    actions = model.predict(targets)
    outcomes, feasible, _ = plant.rollout(actions)
    errors = np.linalg.norm(outcomes - targets, axis=1)
    return {
        "collision_free": float(feasible.mean()),
        "feasible": feasible,
        "errors": errors,
        "median_error": float(np.median(errors)),
        "max_error": float(np.max(errors)),
    }
