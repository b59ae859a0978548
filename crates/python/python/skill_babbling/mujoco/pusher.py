"""Plants on the MuJoCo model of gymnasium's Pusher-v5: a 7-joint arm over a table with an
object to push.

The model is read from the installed gymnasium package (:func:`model_path`), never copied:
7 hinge joints ``r_shoulder_pan_joint`` … ``r_wrist_roll_joint``, all limited, torque motors
with ctrl range ±2 N·m, timestep 0.01 s, zero gravity, Euler integration; bodies
``tips_arm`` (the origin of the wrist's fork: the fingertip of this arm), ``object`` (a cylinder
of radius 5 cm sliding on the table on two slide joints) and ``goal``.

Two plants, each a callable ``actions (R, N) -> outcomes (R, M)`` for :class:`skill_babbling.Babbler`:

- :class:`PusherReach`: action = the goal posture (7 joint angles, rad), executed by a PD
  controller until the arm settles; outcome = the 3-D position of ``tips_arm`` (m).
- :class:`PusherPush`: action = the parameters of a joint-space DMP; outcome = the final
  (x, y) of ``object`` on the table (m).

How the PD controller runs (measured, see :func:`benchmark_backends`): the R rollouts of an
episode can be simulated either

- ``backend="rollout"`` (default): the PD law is put into the actuators themselves
  (``force = kp (ctrl − q) − kd q̇``, clamped to ±2 N·m: MuJoCo's affine-bias actuator with a
  force range, the same law and the same torque limit as the model's motors driven by a PD
  loop), so a whole chunk of R rollouts is one ``mujoco.rollout.rollout`` call with the goal
  posture (or the DMP's setpoints) as the open-loop "control"; or
- ``backend="python"``: R ``MjData``, the PD torque computed in NumPy and written to the
  model's own motors, ``mujoco.mj_step(model, data, nstep=k)`` between PD updates.

With ``substeps=1`` both give the same trajectories to round-off (the test suite checks it);
``mujoco.rollout`` is about 4× faster on this model (25 ms against 103 ms for 10 rollouts) because it crosses from Python to C once per
chunk instead of once per rollout and step.
"""

from __future__ import annotations

import os
import time
from typing import Dict, Optional, Tuple

import numpy as np

import mujoco
from mujoco import rollout as _rollout

ARM_JOINTS = (
    "r_shoulder_pan_joint",
    "r_shoulder_lift_joint",
    "r_upper_arm_roll_joint",
    "r_elbow_flex_joint",
    "r_forearm_roll_joint",
    "r_wrist_flex_joint",
    "r_wrist_roll_joint",
)
TORQUE_LIMIT = 2.0  # N·m, the motors' ctrl range in pusher_v5.xml
TABLE_Z = -0.325  # m, height of the table plane
_STATE = mujoco.mjtState.mjSTATE_FULLPHYSICS


def model_path() -> str:
    """The path of ``pusher_v5.xml`` inside the installed gymnasium package."""
    import gymnasium

    return os.path.join(os.path.dirname(gymnasium.__file__), "envs/mujoco/assets/pusher_v5.xml")


def load_model(contacts: bool = True) -> mujoco.MjModel:
    """Pusher-v5's model with two sensors added (not in the XML): ``framepos`` of the frame (not
    the centre of mass: ``mjOBJ_XBODY``) of body
    ``tips_arm`` (sensordata[0:3]) and of body ``object`` (sensordata[3:6]).
    ``contacts=False`` disables contacts (``mjDSBL_CONTACT``); joint limits stay active."""
    spec = mujoco.MjSpec.from_file(model_path())
    for body in ("tips_arm", "object"):
        spec.add_sensor(name=f"{body}_pos", type=mujoco.mjtSensor.mjSENS_FRAMEPOS,
                        objtype=mujoco.mjtObj.mjOBJ_XBODY, objname=body)
    model = spec.compile()
    if not contacts:
        model.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_CONTACT)
    return model


def arm_bounds(model: mujoco.MjModel) -> Tuple[np.ndarray, np.ndarray]:
    """Joint ranges (rad) of the 7 arm joints: ``jnt_range`` where limited (all 7 are in
    Pusher-v5), otherwise ±π."""
    ids = [model.joint(n).id for n in ARM_JOINTS]
    lo = np.where(model.jnt_limited[ids] > 0, model.jnt_range[ids, 0], -np.pi)
    hi = np.where(model.jnt_limited[ids] > 0, model.jnt_range[ids, 1], np.pi)
    return lo.astype(float), hi.astype(float)


def servo_model(model: mujoco.MjModel, kp, kd) -> mujoco.MjModel:
    """A copy of ``model`` whose 7 motors are PD position servos: ctrl = the set point (rad,
    clamped to the joint range), force = kp (ctrl − q) − kd q̇ clamped to ±2 N·m."""
    m = _copy_model(model)
    kp = np.broadcast_to(np.asarray(kp, float), (m.nu,))
    kd = np.broadcast_to(np.asarray(kd, float), (m.nu,))
    lo, hi = arm_bounds(m)
    m.actuator_gaintype[:] = int(mujoco.mjtGain.mjGAIN_FIXED)
    m.actuator_biastype[:] = int(mujoco.mjtBias.mjBIAS_AFFINE)
    m.actuator_gainprm[:] = 0.0
    m.actuator_biasprm[:] = 0.0
    m.actuator_gainprm[:, 0] = kp
    m.actuator_biasprm[:, 1] = -kp
    m.actuator_biasprm[:, 2] = -kd
    m.actuator_ctrllimited[:] = 1
    m.actuator_ctrlrange[:, 0] = lo
    m.actuator_ctrlrange[:, 1] = hi
    m.actuator_forcelimited[:] = 1
    m.actuator_forcerange[:] = [-TORQUE_LIMIT, TORQUE_LIMIT]
    return m


def _copy_model(model: mujoco.MjModel) -> mujoco.MjModel:
    import copy

    return copy.deepcopy(model)


class _Sim:
    """What both plants share: the model, its PD servo twin, the state layout."""

    def __init__(self, contacts: bool, kp, kd, backend: str, substeps: int):
        if backend not in ("rollout", "python"):
            raise ValueError(f"backend = {backend!r}: 'rollout' or 'python'")
        if substeps < 1:
            raise ValueError("substeps must be >= 1")
        self.backend = backend
        self.substeps = int(substeps)
        self.kp = np.broadcast_to(np.asarray(kp, float), (7,)).copy()
        self.kd = np.broadcast_to(np.asarray(kd, float), (7,)).copy()
        self.model = load_model(contacts=contacts)
        self.servo = servo_model(self.model, self.kp, self.kd)
        self.dt = float(self.model.opt.timestep)
        self.bounds = arm_bounds(self.model)
        self.qadr = np.array([self.model.jnt_qposadr[self.model.joint(n).id] for n in ARM_JOINTS])
        self.vadr = np.array([self.model.jnt_dofadr[self.model.joint(n).id] for n in ARM_JOINTS])
        self.nstate = mujoco.mj_stateSize(self.model, _STATE)
        # FULLPHYSICS state = [time, qpos, qvel, act, ...]
        self.s_qpos = 1 + self.qadr
        self.s_qvel = 1 + self.model.nq + self.vadr
        self._rdata = mujoco.MjData(self.servo)  # one thread: the machine is shared
        self._pdata: list = []
        self._kin = mujoco.MjData(self.model)
        self.plant_seconds = 0.0  # wall time spent simulating, all calls
        self.steps = 0  # simulated steps, all rollouts and calls

    def initial_states(self, qpos: np.ndarray) -> np.ndarray:
        """(R, nstate) states at rest with the arm at ``qpos`` (R, 7), the object and goal
        where the model puts them."""
        d = self._kin
        out = np.empty((len(qpos), self.nstate))
        for i, q in enumerate(qpos):
            mujoco.mj_resetData(self.model, d)
            d.qpos[self.qadr] = np.clip(q, *self.bounds)
            mujoco.mj_getState(self.model, d, out[i], _STATE)
        return out

    def simulate(self, states: np.ndarray, setpoints: np.ndarray) -> Tuple[np.ndarray, np.ndarray]:
        """Advances rollouts ``states`` (R, nstate) under PD set points (R, T, 7) for T steps;
        returns states (R, T, nstate) after each step and sensordata (R, T, 6) computed at
        the start of each step (MuJoCo's order: sensors, then integration)."""
        R, T, _ = setpoints.shape
        self.steps += R * T
        if self.backend == "rollout":
            return _rollout.rollout(self.servo, self._rdata, states, setpoints)
        return self._simulate_python(states, setpoints)

    def _simulate_python(self, states, setpoints):
        R, T, _ = setpoints.shape
        m, k = self.model, self.substeps
        while len(self._pdata) < R:
            self._pdata.append(mujoco.MjData(m))
        lo, hi = self.bounds
        out_s = np.empty((R, T, self.nstate))
        out_d = np.empty((R, T, m.nsensordata))
        for r in range(R):
            d = self._pdata[r]
            mujoco.mj_setState(m, d, states[r], _STATE)
            for t0 in range(0, T, k):
                n = min(k, T - t0)
                goal = np.clip(setpoints[r, t0], lo, hi)
                e = goal - d.qpos[self.qadr]
                d.ctrl[:] = np.clip(self.kp * e - self.kd * d.qvel[self.vadr], -TORQUE_LIMIT, TORQUE_LIMIT)
                if n == 1:
                    mujoco.mj_step(m, d)
                    out_d[r, t0] = d.sensordata
                    mujoco.mj_getState(m, d, out_s[r, t0], _STATE)
                else:
                    # only the chunk's last state is recorded; earlier rows repeat it
                    mujoco.mj_step(m, d, nstep=n)
                    out_d[r, t0:t0 + n] = d.sensordata
                    mujoco.mj_getState(m, d, out_s[r, t0 + n - 1], _STATE)
                    out_s[r, t0:t0 + n - 1] = out_s[r, t0 + n - 1]
        return out_s, out_d

    def tips(self, qpos: np.ndarray) -> np.ndarray:
        """MuJoCo's forward kinematics: ``tips_arm`` positions (K, 3) of postures (K, 7)."""
        d = self._kin
        bid = self.model.body("tips_arm").id
        out = np.empty((len(qpos), 3))
        mujoco.mj_resetData(self.model, d)
        for i, q in enumerate(np.atleast_2d(qpos)):
            d.qpos[self.qadr] = q
            mujoco.mj_kinematics(self.model, d)
            out[i] = d.xpos[bid]
        return out


class PusherReach:
    """Point reaching with Pusher-v5's arm: goal posture (R, 7) rad -> settled ``tips_arm``
    position (R, 3) m.

    Why the action is a goal posture and not a joint-space DMP: for reaching a point, only
    where the arm comes to rest matters, and a posture is the minimal parameterization of that
    skill (7 numbers instead of 7 × G DMP weights that all shape the path but not, beyond the
    goal, the end point). The path to it is deterministic: every rollout starts at rest at
    ``start`` (default: the model's home posture, all joints 0) and a PD controller
    ``τ = clip(kp (q* − q) − kd q̇, ±2 N·m)`` drives the motors under the simulator's dynamics
    (inertia, joint damping, armature, joint limits) until the arm settles: every joint speed
    below ``tol`` rad/s (checked each step), or ``max_time`` s. Without gravity a PD settles on
    its goal, so the outcome is close to the forward kinematics of the (clipped) goal; what
    the dynamics add is the joint limits and the residual of settling.

    Contacts are disabled (``contacts=False``, default). Only the wrist's three capsules
    collide in Pusher-v5, with the table plane and the object: with contacts the wrist would
    be stopped by the object (and push it away, so rollouts would no longer be independent
    of each other's history) or by the table, so the settled position would depend on the
    path and not only on the goal. The reaching skill is about the arm; the test targets are
    kept above the table (see :func:`reach_test_set`).

    ``last_qpos`` (R, 7), ``last_settled`` (R,) and ``last_time`` (R,) s describe the last
    call; ``plant_seconds`` accumulates the wall time spent inside calls.
    """

    outcome_dim = 3
    action_dim = 7

    def __init__(self, kp=10.0, kd=2.0, tol: float = 1e-3, max_time: float = 6.0,
                 chunk_time: float = 0.5, backend: str = "rollout", substeps: int = 1,
                 contacts: bool = False, start: Optional[np.ndarray] = None):
        self.sim = _Sim(contacts, kp, kd, backend, substeps)
        self.tol = float(tol)
        self.max_time = float(max_time)
        self.chunk = max(1, int(round(chunk_time / self.sim.dt)))
        self.start = np.zeros(7) if start is None else np.asarray(start, float)
        self.bounds = self.sim.bounds
        self.last_qpos = None
        self.last_settled = None
        self.last_time = None

    @property
    def plant_seconds(self) -> float:
        return self.sim.plant_seconds

    @property
    def model(self) -> mujoco.MjModel:
        return self.sim.model

    def __call__(self, actions) -> np.ndarray:
        t0 = time.perf_counter()
        sim = self.sim
        goals = np.clip(np.atleast_2d(np.asarray(actions, float)), *self.bounds)
        R = len(goals)
        states = sim.initial_states(np.tile(self.start, (R, 1)))
        outcome = np.full((R, 3), np.nan)
        qpos = np.full((R, 7), np.nan)
        settled = np.zeros(R, bool)
        t_settle = np.full(R, self.max_time)
        active = np.arange(R)
        max_steps = int(round(self.max_time / sim.dt))
        done = 0
        while len(active) and done < max_steps:
            n = min(self.chunk, max_steps - done)
            ctrl = np.repeat(goals[active, None, :], n, axis=1)
            st, sd = sim.simulate(states[active], ctrl)
            speed = np.abs(st[:, :, sim.s_qvel]).max(axis=2)  # (A, n)
            ok = speed < self.tol
            hit = ok.any(axis=1)
            first = np.argmax(ok, axis=1)
            last = done + n >= max_steps
            for j, r in enumerate(active):
                if hit[j] or last:
                    t = first[j] if hit[j] else n - 1
                    # sensordata[t] is of the state before step t; at rest both agree to
                    # within tol·dt·(arm length) ≈ 1e-5 m; the state after step t is the posture
                    outcome[r] = sd[j, t, 0:3]
                    qpos[r] = st[j, t, sim.s_qpos]
                    settled[r] = bool(hit[j])
                    t_settle[r] = (done + t + 1) * sim.dt
            states[active] = st[:, -1]
            active = active[~hit]
            done += n
        self.last_qpos, self.last_settled, self.last_time = qpos, settled, t_settle
        sim.plant_seconds += time.perf_counter() - t0
        return outcome


class PusherPush:
    """Pushing the object on the table: DMP parameters -> final (x, y) of body ``object`` (m).

    The action is the parameter vector of a joint-space DMP of all 7 joints, ``vec(W)`` plus
    the goal posture (``Dmp.parameters(with_goal=True)``: 7 G + 7 numbers), with the
    package's own :class:`skill_babbling.Dmp` fitted to a hand-designed demonstration
    (:func:`push_demonstration`). Every rollout starts at rest at the demonstration's first
    posture with the object at its model position; the DMP's K samples are the set points of
    the PD servo (each held for ``hold`` simulator steps), then the last set point is held for
    ``settle_time`` s so the object comes to rest (it is damped on its slide joints). The
    outcome is the object's position at the end. Contacts stay on (they are the point); the
    model's contacts are frictionless (condim 1), so the wrist pushes along contact normals.

    Contacts are made harder than in the XML (:func:`harden_contacts`, ``solimp``): with the
    model's default impedance (0.9 → 0.95) the wrist's cross bar sinks 5 cm into the object
    under the PD's torques, passes through it and leaves it 1.4 cm *behind* its start
    (measured on the demonstration); with (0.99, 0.999, 1 mm) the penetration stays below
    2 mm and the demonstration pushes the object about 12 cm.
    """

    outcome_dim = 2

    def __init__(self, demo: Optional[np.ndarray] = None, basis: int = 6, hold: int = 3,
                 settle_time: float = 1.0, kp=10.0, kd=2.0, backend: str = "rollout",
                 substeps: int = 1, solimp=(0.99, 0.999, 0.001)):
        from .. import Dmp

        self.sim = _Sim(True, kp, kd, backend, substeps)
        for m in (self.sim.model, self.sim.servo):
            harden_contacts(m, solimp)
        self.demo = push_demonstration() if demo is None else np.asarray(demo, float)
        self.dmp = Dmp.fit(self.demo, basis=basis)
        self.basis = int(basis)
        self.hold = int(hold)
        self.settle_steps = int(round(settle_time / self.sim.dt))
        self.initial_action = self.dmp.parameters(with_goal=True)
        self.action_dim = len(self.initial_action)
        self.last_tips = None
        self.last_moved = None

    @property
    def plant_seconds(self) -> float:
        return self.sim.plant_seconds

    @property
    def model(self) -> mujoco.MjModel:
        return self.sim.model

    def object_start(self) -> np.ndarray:
        return self.sim.model.body("object").pos[:2].copy()

    def setpoints(self, actions) -> np.ndarray:
        """The PD set points (R, K·hold + settle, 7) of DMP actions (R, 7G+7)."""
        a = np.atleast_2d(np.asarray(actions, float))
        paths = np.stack([self.dmp.rollout(weights=x, with_goal=True) for x in a])
        paths = np.clip(paths, *self.sim.bounds)
        sp = np.repeat(paths, self.hold, axis=1)
        tail = np.repeat(sp[:, -1:], self.settle_steps, axis=1)
        return np.concatenate([sp, tail], axis=1)

    def action_noise(self, rel: float = 0.3, goal: float = 0.1) -> np.ndarray:
        """A per-dimension σ_act: ``rel`` times each joint's RMS DMP weight for the weights
        (at least 1e-3), ``goal`` rad for the goal posture."""
        w = self.dmp.weights  # (7, G)
        rms = np.sqrt((w ** 2).mean(axis=1, keepdims=True))
        sw = np.maximum(rel * np.broadcast_to(rms, w.shape), 1e-3).ravel()
        return np.concatenate([sw, np.full(7, goal)])

    def action_bounds(self, scale: float = 5.0) -> Tuple[np.ndarray, np.ndarray]:
        """Finite bounds (the Babbler needs finite ones): weights within ±``scale``× the
        largest demonstrated weight magnitude of their joint (at least ±1), goal within the
        joint ranges."""
        w = self.dmp.weights
        mag = np.maximum(scale * np.abs(w).max(axis=1, keepdims=True), 1.0)
        mag = np.broadcast_to(mag, w.shape).ravel()
        lo, hi = self.sim.bounds
        return np.concatenate([-mag, lo]), np.concatenate([mag, hi])

    def __call__(self, actions) -> np.ndarray:
        t0 = time.perf_counter()
        sim = self.sim
        sp = self.setpoints(actions)
        R = len(sp)
        states = sim.initial_states(np.tile(self.demo[0], (R, 1)))
        st, sd = sim.simulate(states, sp)
        obj = sd[:, -1, 3:5]  # the object's x, y (sensor computed at the start of the last step)
        self.last_tips = sd[:, :, 0:3]
        self.last_moved = np.linalg.norm(obj - self.object_start(), axis=1)
        sim.plant_seconds += time.perf_counter() - t0
        return obj.copy()


def harden_contacts(model: mujoco.MjModel, solimp=(0.99, 0.999, 0.001)) -> None:
    """Sets ``geom_solimp`` (dmin, dmax, width) of every colliding geom of ``model`` (the
    table, the wrist's three capsules, the object): harder contacts, see :class:`PusherPush`."""
    ids = np.flatnonzero((model.geom_contype != 0) | (model.geom_conaffinity != 0))
    model.geom_solimp[ids, :3] = np.asarray(solimp, float)


def arm_ik_plane(pan: float, r: float, z: float) -> np.ndarray:
    """A posture (7,) putting ``tips_arm`` at horizontal distance ``r`` from the pan axis in
    direction ``pan`` and at height ``z``, the upper-arm and forearm rolls 0, elbow bent up, the
    wrist's fork horizontal (wrist flex = −(lift + elbow)) where the wrist's range allows, else
    tilted up (its prongs clear of the table). Closed-form two-link IK in the
    arm's vertical plane (shoulder lift 0.1 m from the pan axis, links 0.4 m and 0.321 m)."""
    a, b = 0.4, 0.321
    x = r - 0.1
    c2 = (x * x + z * z - a * a - b * b) / (2 * a * b)
    c2 = np.clip(c2, -1.0, 1.0)
    t2 = -np.arccos(c2)  # elbow flex <= 0
    # lift θ1 rotates x towards −z: tip = (a cos θ1 + b cos(θ1+θ2), −a sin θ1 − b sin(θ1+θ2))
    t1 = np.arctan2(-z, x) - np.arctan2(b * np.sin(t2), a + b * np.cos(t2))
    flex = float(np.clip(-(t1 + t2), -1.094, 0.0))  # the wrist flex range of Pusher-v5
    return np.array([pan, t1, 0.0, t2, 0.0, flex, 0.0])


def push_demonstration(samples: int = 100) -> np.ndarray:
    """The hand-designed push (K, 7) rad: the wrist (``tips_arm``) 5 cm above the table, its
    fork level or tilted up, starts 21 cm behind the object's centre (r = 0.50 m from the pan
    axis; nearer, the shoulder lift leaves its range) on the line from the arm's base through
    the object, and moves out along that line (minimum-jerk timing, straight in the arm's
    vertical plane via closed-form IK) to 1 cm short of the arm's reach at that height: the
    fork's cross bar meets the object and pushes it about 12 cm away from the base."""
    base = np.array([0.0, -0.6])
    obj = np.array([0.45, -0.05])
    v = obj - base
    pan = float(np.arctan2(v[1], v[0]))
    r_obj = float(np.linalg.norm(v))
    z = -0.275
    r0, r1 = r_obj - 0.21, 0.1 + np.sqrt(0.721 ** 2 - z * z) - 0.01
    s = np.linspace(0.0, 1.0, samples)
    s = 10 * s ** 3 - 15 * s ** 4 + 6 * s ** 5
    return np.stack([arm_ik_plane(pan, r0 + (r1 - r0) * u, z) for u in s])


def reach_demonstration() -> np.ndarray:
    """The hand-written demonstration posture (7,) rad: arm turned towards the table's
    centre, upper arm lowered, elbow bent up, wrist level: ``tips_arm`` ≈ 0.57 m in front of
    the base, 0.2 m above the table."""
    return np.array([0.7, 0.5, 0.0, -1.0, 0.0, -0.4, 0.0])


def reach_test_set(plant: PusherReach, center: Optional[np.ndarray] = None, width: float = 0.5,
                   samples: int = 20000, spacing: float = 0.05, radius: float = 0.02,
                   above_table: float = 0.05, seed: int = 0) -> Dict[str, np.ndarray]:
    """The reaching test grid, deterministic for a seed.

    Rule: sample ``samples`` postures uniformly in ``center ± width`` rad on every joint
    (``center`` = the demonstration posture), clipped to the joint ranges; take their
    ``tips_arm`` positions by MuJoCo's forward kinematics; lay a 3-D grid of ``spacing`` m over
    their bounding box; keep the grid points that have a sampled position within ``radius``
    m and lie at least ``above_table`` m above the table plane. Returns targets (K, 3) and the
    sampled positions (samples, 3)."""
    center = reach_demonstration() if center is None else np.asarray(center, float)
    rng = np.random.default_rng(seed)
    lo, hi = plant.bounds
    q = np.clip(center + rng.uniform(-width, width, (samples, 7)), lo, hi)
    pts = plant.sim.tips(q)
    grid = _grid_near(pts, spacing, radius)
    grid = grid[grid[:, 2] >= TABLE_Z + above_table]
    return {"targets": grid, "samples": pts}


def _grid_near(pts: np.ndarray, spacing: float, radius: float) -> np.ndarray:
    lo, hi = pts.min(axis=0), pts.max(axis=0)
    axes = [lo[i] + spacing * np.arange(int(np.floor((hi[i] - lo[i]) / spacing)) + 1)
            for i in range(pts.shape[1])]
    grid = np.stack(np.meshgrid(*axes, indexing="ij"), axis=-1).reshape(-1, pts.shape[1])
    keep = np.zeros(len(grid), bool)
    for i in range(0, len(grid), 256):
        g = grid[i:i + 256]
        d2 = ((g[:, None, :] - pts[None, :, :]) ** 2).sum(axis=2)
        keep[i:i + 256] = d2.min(axis=1) <= radius * radius
    return grid[keep]


def push_test_set(plant: PusherPush, samples: int = 1000, noise: float = 3.0,
                  spacing: float = 0.02, radius: float = 0.01, seed: int = 0) -> Dict[str, np.ndarray]:
    """The pushing test grid, deterministic for a seed. Rule: run ``samples`` random DMP
    actions, the demonstration plus Gaussian noise of ``noise`` × :meth:`PusherPush.action_noise`
    (clipped to the action bounds); lay a 2-D grid of ``spacing`` m over the bounding box of
    the final object positions that moved at least 1 cm; keep the grid points with such a
    position within ``radius`` m. Returns targets (K, 2) and the sampled positions."""
    rng = np.random.default_rng(seed)
    lo, hi = plant.action_bounds()
    a = np.clip(plant.initial_action + noise * plant.action_noise() * rng.standard_normal(
        (samples, plant.action_dim)), lo, hi)
    out = np.concatenate([plant(a[i:i + 50]) for i in range(0, samples, 50)])
    moved = np.linalg.norm(out - plant.object_start(), axis=1) >= 0.01
    pts = out[moved & np.isfinite(out).all(axis=1)]
    return {"targets": _grid_near(pts, spacing, radius), "samples": pts}


def benchmark_backends(rollouts: int = 10, repeats: int = 3, seed: int = 0) -> Dict[str, float]:
    """Seconds per reaching call of ``rollouts`` random goal postures: the ``mujoco.rollout``
    backend, the Python loop with a PD update every step (same trajectories), and every 2 and
    5 steps (a coarser, different controller)."""
    rng = np.random.default_rng(seed)
    probe = PusherReach()
    lo, hi = probe.bounds
    goals = np.clip(reach_demonstration() + rng.uniform(-0.5, 0.5, (rollouts, 7)), lo, hi)
    out: Dict[str, float] = {}
    ref = None
    for name, kw in (("rollout", dict(backend="rollout")),
                     ("python_k1", dict(backend="python", substeps=1)),
                     ("python_k2", dict(backend="python", substeps=2)),
                     ("python_k5", dict(backend="python", substeps=5))):
        p = PusherReach(**kw)
        x = p(goals)
        t = time.perf_counter()
        for _ in range(repeats):
            x = p(goals)
        out[name] = (time.perf_counter() - t) / repeats
        if ref is None:
            ref = x
        out[name + "_max_diff_m"] = float(np.abs(x - ref).max())
    return out
