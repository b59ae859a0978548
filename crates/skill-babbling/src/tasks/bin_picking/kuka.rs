//! Kinematics of the 7-DOF KUKA LWR 4 for the bin-picking task (Sect. 5.3, docs/design.md §5).
//!
//! The model is the standard (distal) Denavit-Hartenberg table of roboticstoolbox's `LWR4`
//! (see `tests/data/README.md`), with the tool `transl(0, 0, 0.103) · trotz(−π/4)` after
//! frame 7. Only positions are needed by the task (the outcome is the tool point, collisions
//! are checked with capsules between frame origins), so everything here works on positions and
//! a position-only Jacobian; the tool's rotation about z moves no point and is left out.
//!
//! The base frame is the shoulder. The real robot's shoulder stands 0.31 m above its mounting
//! flange, so a cell model places the shoulder at [`SHOULDER_HEIGHT`] ([`Lwr4::in_cell`]); the
//! default [`Lwr4::new`] keeps it at the origin, which is what the reference data assumes.
//! All arithmetic is on small fixed arrays: 4×4 transforms and a 3×3 solve need no matrix crate.

use super::geometry::{cross, norm, sub};
use super::trig::{LANES, sin_cos};
use crate::core::ActionBounds;
use crate::error::{Error, Result, check};

/// Number of joints.
pub const DOF: usize = 7;

/// Joint ranges of the KUKA LWR 4 in radians: ±170° for joints 1, 3, 5, 7, ±120° for 2, 4, 6.
///
/// These are the KUKA's own ranges, not the Franka Panda ranges stored in roboticstoolbox's
/// model (the reference data was sampled inside those, which does not matter for FK).
pub const JOINT_LIMITS: [(f64, f64); DOF] = {
    const A: f64 = 170.0 * std::f64::consts::PI / 180.0;
    const B: f64 = 120.0 * std::f64::consts::PI / 180.0;
    [
        (-A, A),
        (-B, B),
        (-A, A),
        (-B, B),
        (-A, A),
        (-B, B),
        (-A, A),
    ]
};

/// Height of the shoulder above the mounting flange on the real robot, in metres.
pub const SHOULDER_HEIGHT: f64 = 0.31;

/// Distance from frame 7 (the flange) to the tool point along the flange's z axis, in metres.
pub const TOOL_LENGTH: f64 = 0.103;

/// Standard DH parameters `(d, a, α)` of joints 1..7; every joint offset is 0.
pub(super) const DH: [(f64, f64, f64); DOF] = {
    use std::f64::consts::FRAC_PI_2 as H;
    [
        (0.0, 0.0, H),
        (0.0, 0.0, -H),
        (0.40, 0.0, -H),
        (0.0, 0.0, H),
        (0.39, 0.0, H),
        (0.0, 0.0, -H),
        (0.0, 0.0, 0.0),
    ]
};

/// Number of points returned by [`Lwr4::frames`]: the base, frames 1..7 and the tool point.
pub const FRAME_COUNT: usize = DOF + 2;

/// The joint ranges [`JOINT_LIMITS`] as action bounds (e.g. for a goal posture).
pub fn joint_bounds() -> ActionBounds {
    let lower = JOINT_LIMITS.iter().map(|l| l.0).collect();
    let upper = JOINT_LIMITS.iter().map(|l| l.1).collect();
    ActionBounds::new(lower, upper).expect("JOINT_LIMITS are finite with lower <= upper")
}

/// Whether every joint of `q` lies inside [`JOINT_LIMITS`] (false for a wrong length or NaN).
pub fn within_limits(q: &[f64]) -> bool {
    q.len() == DOF
        && q.iter()
            .zip(&JOINT_LIMITS)
            .all(|(v, (lo, hi))| (*lo..=*hi).contains(v))
}

/// Checks a joint vector given by a user: 7 finite angles inside the LWR 4's ranges.
pub fn check_posture(q: &[f64]) -> Result<()> {
    if q.len() != DOF {
        return Err(Error::dimension("joint vector", DOF, q.len()));
    }
    check::finite("joint vector", q)?;
    for (i, (v, (lo, hi))) in q.iter().zip(&JOINT_LIMITS).enumerate() {
        if !(lo..=hi).contains(&v) {
            return Err(Error::setting(
                format!("joint {}", i + 1),
                format!("{v} rad"),
                format!("[{lo:.4}, {hi:.4}] rad"),
            ));
        }
    }
    Ok(())
}

/// Lever arms of a point fixed to frame `m` (1..=7) at most `extra` metres from that frame's
/// origin: entry i bounds, in metres, the point's distance from the axis of joint i + 1 in every
/// posture, so that turning that joint by Δ moves the point by at most `|Δ| ·` entry i (joints
/// after frame m do not move it: 0).
///
/// From the DH table: `p − o_i = d_{i+1} z_i + a_{i+1} x_{i+1} + Σ_{k>i+1} (d_k z_{k−1} +
/// a_k x_k) + extra`, whose first term lies along the axis, so the distance from the axis is
/// at most `|a_{i+1}| + Σ_{k>i+1} (|d_k| + |a_k|) + extra`, whatever the angles.
pub(super) fn lever_arms(m: usize, extra: f64) -> [f64; DOF] {
    let mut arms = [0.0; DOF];
    for (i, arm) in arms.iter_mut().enumerate().take(m.min(DOF)) {
        let rest: f64 = DH[i + 1..m.min(DOF)]
            .iter()
            .map(|(d, a, _)| d.abs() + a.abs())
            .sum();
        *arm = DH[i].1.abs() + rest + extra;
    }
    arms
}

/// A homogeneous transform as a row-major 3×4 matrix (the last row is always `0 0 0 1`).
type Frame = [[f64; 4]; 3];

/// What an IK solve drives to zero: for the frames of a posture, the residual (target minus
/// current) of M task coordinates and its Jacobian.
type Residual<'a, const M: usize> = dyn Fn(&[Frame; DOF + 1]) -> ([f64; M], [[f64; DOF]; M]) + 'a;

/// The KUKA LWR 4, described by where its shoulder (the DH base frame) stands in the world.
///
/// The base is only translated, never rotated: the cell mounts the robot upright.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lwr4 {
    base: [f64; 3],
}

impl Default for Lwr4 {
    fn default() -> Self {
        Lwr4::new()
    }
}

/// Settings of the damped least-squares IK of [`Lwr4::ik`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkParams {
    /// λ, damping of `Δq = Jᵀ (J Jᵀ + λ² I)⁻¹ e` in metres (> 0); it is the starting value, the
    /// solver raises it when a step fails to reduce the error and lowers it again when steps succeed.
    pub damping: f64,
    /// Largest change of any joint in one step, in radians (> 0): keeps the linearisation valid.
    pub max_step: f64,
    /// Fresh starts tried after the first attempt stalls (≥ 0): joint limits leave local minima
    /// that no damping escapes, from about 1 in 10 random starts. The starts are uniform in the
    /// joint ranges from a fixed generator, so the solver stays deterministic; 0 = `q0` only.
    pub restarts: usize,
    /// Most iterations before giving up (≥ 1).
    pub max_iterations: usize,
    /// Distance of the tool point to the target at which the solver stops, in metres (> 0).
    pub tolerance: f64,
}

impl Default for IkParams {
    fn default() -> Self {
        IkParams {
            damping: 0.05,
            max_step: 0.2,
            restarts: 10,
            max_iterations: 500,
            tolerance: 1e-4,
        }
    }
}

impl IkParams {
    /// Checks every setting, naming the first one out of range.
    pub fn validate(&self) -> Result<()> {
        check::positive("ik damping", self.damping)?;
        check::positive("ik max_step", self.max_step)?;
        check::at_least("ik max_iterations", self.max_iterations, 1)?;
        check::positive("ik tolerance", self.tolerance)?;
        Ok(())
    }
}

/// A goal for [`Lwr4::ik_tool`]: where the tool point goes, which way the tool points, and
/// optionally which vertical plane `y = elbow_y` the elbow lies in.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ToolGoal {
    /// Target of the tool point, world coordinates (metres).
    pub point: [f64; 3],
    /// Direction from the tool tip to the flange (any length > 0).
    pub axis: [f64; 3],
    /// World y of the elbow, fixing the arm's swivel; `None` leaves it free.
    pub elbow_y: Option<f64>,
}

/// What [`Lwr4::ik`] found: the best posture reached, whether or not it met the tolerance.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct IkSolution {
    /// The joint angles, always inside [`JOINT_LIMITS`].
    pub q: [f64; DOF],
    /// The tool point at `q`, in world coordinates.
    pub position: [f64; 3],
    /// Distance from `position` to the target, in metres; for [`Lwr4::ik_tool`] the length of
    /// the stacked residual of the tool point, the flange and the elbow.
    pub error: f64,
    /// Iterations performed (0 when the start already met the tolerance).
    pub iterations: usize,
    /// Whether `error` is within the tolerance; false for unreachable targets.
    pub converged: bool,
}

impl Lwr4 {
    /// The robot with its shoulder at the world origin, as in the reference data.
    pub fn new() -> Self {
        Lwr4 { base: [0.0; 3] }
    }

    /// The robot mounted upright on a table top at z = 0, shoulder at `(0, 0, height)`;
    /// `height` is [`SHOULDER_HEIGHT`] for the bin-picking cell.
    pub fn in_cell(height: f64) -> Result<Self> {
        Lwr4::with_base([0.0, 0.0, height])
    }

    /// The robot with its shoulder frame at `base` (finite), axes parallel to the world's.
    pub fn with_base(base: [f64; 3]) -> Result<Self> {
        check::finite("lwr4 base", &base)?;
        Ok(Lwr4 { base })
    }

    /// Position of the shoulder frame in the world.
    pub fn base(&self) -> [f64; 3] {
        self.base
    }

    /// Positions of the base, of frames 1..7 and of the tool point, in world coordinates.
    ///
    /// Frames 1 and 2 coincide with the base, 3 and 4 with the elbow, 5..7 with the wrist,
    /// so capsules between consecutive distinct points give the links.
    pub fn frames(&self, q: &[f64]) -> Result<[[f64; 3]; FRAME_COUNT]> {
        let q = checked_posture("lwr4 joint angles", q)?;
        Ok(self.frames_unchecked(&q))
    }

    /// The tool point (frame 7 plus the tool) for posture `q`, in world coordinates.
    pub fn tool_point(&self, q: &[f64]) -> Result<[f64; 3]> {
        let chain = self.chain(q)?;
        Ok(tool_point_of(&chain[DOF]))
    }

    /// The origin of frame 7 (the flange, without the tool) for posture `q`.
    pub fn flange(&self, q: &[f64]) -> Result<[f64; 3]> {
        let chain = self.chain(q)?;
        Ok(origin(&chain[DOF]))
    }

    /// Positional geometric Jacobian `∂p/∂q` of the tool point: row = x, y, z; column = joint.
    ///
    /// Column i is `zᵢ₋₁ × (p − oᵢ₋₁)`: joint i turns about the z axis of frame i − 1.
    pub fn jacobian(&self, q: &[f64]) -> Result<[[f64; DOF]; 3]> {
        let chain = self.chain(q)?;
        Ok(point_jacobian(&chain, tool_point_of(&chain[DOF])))
    }

    /// Position-only damped least-squares IK: a posture inside [`JOINT_LIMITS`] whose tool point
    /// reaches `target`, started from `q0` (clamped into the limits first).
    ///
    /// Each step clamps the joints back into their ranges. A joint held at its limit by the
    /// clamp would stall the solver (the step keeps pushing it outward and is clipped away), so
    /// such joints are frozen for that step and the others take up the motion. An unreachable
    /// target is not an error: the result has `converged: false` and the closest posture found.
    /// Bad settings, a `q0` of the wrong length and non-finite inputs are errors.
    pub fn ik(&self, target: [f64; 3], q0: &[f64], params: &IkParams) -> Result<IkSolution> {
        params.validate()?;
        check::finite("ik target", &target)?;
        let mut q = checked_posture("ik initial posture", q0)?;
        clamp_to_limits(&mut q);

        let goal = |chain: &[Frame; DOF + 1]| {
            let p = tool_point_of(&chain[DOF]);
            (sub(target, p), point_jacobian(chain, p))
        };
        self.solve(&goal, q, params)
    }

    /// IK for a [`ToolGoal`]: the tool point at `goal.point` with the flange at
    /// `point + TOOL_LENGTH · axis/|axis|` (the axis points from the tool tip back along the
    /// tool: up, for a tool pointing down), and optionally the elbow in the plane
    /// `y = goal.elbow_y`. Without the elbow these are five constraints on seven joints, and the
    /// rest (mainly the elbow's swivel) stays close to `q0` because damped least-squares steps
    /// are of minimum norm; the elbow row fixes the swivel. Builds the bin-picking
    /// demonstration. Same conventions and errors as [`Lwr4::ik`]; the axis must be non-zero.
    pub fn ik_tool(&self, goal: &ToolGoal, q0: &[f64], params: &IkParams) -> Result<IkSolution> {
        params.validate()?;
        check::finite("ik target", &goal.point)?;
        check::finite("ik tool axis", &goal.axis)?;
        let len = norm(goal.axis);
        if len < 1e-9 {
            return Err(Error::setting(
                "ik tool axis",
                format!("{:?}", goal.axis),
                "a non-zero vector",
            ));
        }
        if let Some(y) = goal.elbow_y {
            check::finite("ik elbow y", &[y])?;
        }
        let target = goal.point;
        let flange_target: [f64; 3] =
            std::array::from_fn(|k| target[k] + TOOL_LENGTH * goal.axis[k] / len);
        let mut q = checked_posture("ik initial posture", q0)?;
        clamp_to_limits(&mut q);
        let residual = |chain: &[Frame; DOF + 1]| {
            let p = tool_point_of(&chain[DOF]);
            let f = origin(&chain[DOF]);
            let (jp, jf) = (point_jacobian(chain, p), point_jacobian(chain, f));
            let (ep, ef) = (sub(target, p), sub(flange_target, f));
            // The elbow (frame 3) moves with joints 1 and 2 only; without a goal its row is zero,
            // which the damping turns into a zero multiplier.
            let (e_elbow, j_elbow) = match goal.elbow_y {
                Some(y) => {
                    let elbow = origin(&chain[3]);
                    (y - elbow[1], point_jacobian_upto(chain, elbow, 3)[1])
                }
                None => (0.0, [0.0; DOF]),
            };
            (
                [ep[0], ep[1], ep[2], ef[0], ef[1], ef[2], e_elbow],
                [jp[0], jp[1], jp[2], jf[0], jf[1], jf[2], j_elbow],
            )
        };
        self.solve(&residual, q, params)
    }

    /// [`Lwr4::descend`] from `q`, then from up to `params.restarts` fresh starts while it has not
    /// converged; the best attempt wins.
    fn solve<const M: usize>(
        &self,
        goal: &Residual<'_, M>,
        q: [f64; DOF],
        params: &IkParams,
    ) -> Result<IkSolution> {
        let mut best = self.descend(goal, q, params);
        let mut iterations = best.iterations;
        let mut starts = SplitMix64(0x4b55_4b41_4c57_5234);
        for _ in 0..params.restarts {
            if best.converged {
                break;
            }
            let start = std::array::from_fn(|i| {
                let (lo, hi) = JOINT_LIMITS[i];
                lo + (hi - lo) * starts.unit()
            });
            let attempt = self.descend(goal, start, params);
            iterations += attempt.iterations;
            if attempt.error < best.error {
                best = attempt;
            }
        }
        best.iterations = iterations;
        Ok(best)
    }

    /// One damped least-squares descent from `q` (inside the limits), Levenberg-Marquardt style:
    /// steps that do not reduce the error are rejected and the damping raised. `goal` gives the
    /// residual (target minus current) and its Jacobian for a chain of frames.
    fn descend<const M: usize>(
        &self,
        goal: &Residual<'_, M>,
        mut q: [f64; DOF],
        params: &IkParams,
    ) -> IkSolution {
        let mut chain = self.chain_of(&q);
        let (mut error, mut jac) = goal(&chain);
        let mut distance = norm_n(&error);
        let mut damping = params.damping;
        let mut iterations = 0;
        // A damping this large means no step improves: a local minimum or an unreachable target.
        let max_damping = 1e6 * params.damping.max(1.0);
        // Progress check every `STALL_WINDOW` iterations: an attempt crawling along a joint
        // limit is better abandoned for a fresh start than run to `max_iterations`.
        const STALL_WINDOW: usize = 25;
        let mut checkpoint = distance;
        while distance > params.tolerance && iterations < params.max_iterations {
            iterations += 1;
            let candidate = dls_step(&q, &jac, error, damping, params.max_step);
            let next_chain = self.chain_of(&candidate);
            let (next_error, next_jac) = goal(&next_chain);
            let next_distance = norm_n(&next_error);
            if next_distance < distance {
                q = candidate;
                chain = next_chain;
                error = next_error;
                jac = next_jac;
                distance = next_distance;
                // Successful steps relax the damping back towards the user's value (faster
                // Gauss-Newton convergence near the solution).
                damping = (damping * 0.5).max(params.damping);
            } else {
                // A failed step means the linearisation overshot or a singularity is near:
                // damp harder.
                damping *= 4.0;
                if damping > max_damping {
                    break;
                }
            }
            if iterations % STALL_WINDOW == 0 {
                if distance > 0.9 * checkpoint {
                    break;
                }
                checkpoint = distance;
            }
        }
        IkSolution {
            q,
            position: tool_point_of(&chain[DOF]),
            error: distance,
            iterations,
            converged: distance <= params.tolerance,
        }
    }

    /// Frames 0 (base) to 7 for a checked posture.
    fn chain(&self, q: &[f64]) -> Result<[Frame; DOF + 1]> {
        let q = checked_posture("lwr4 joint angles", q)?;
        Ok(self.chain_of(&q))
    }

    /// Frames 0 (base) to 7 in world coordinates: `T_i = T_{i−1} · Rz(θᵢ) Tz(dᵢ) Tx(aᵢ) Rx(αᵢ)`.
    fn chain_of(&self, q: &[f64; DOF]) -> [Frame; DOF + 1] {
        let (s, c) = joint_sin_cos(q);
        let mut chain = [self.base_frame(); DOF + 1];
        for i in 0..DOF {
            chain[i + 1] = compose(&chain[i], &link(i, s[i], c[i]));
        }
        chain
    }

    /// Frame 0: the shoulder, translated from the world origin by `base`.
    fn base_frame(&self) -> Frame {
        [
            [1.0, 0.0, 0.0, self.base[0]],
            [0.0, 1.0, 0.0, self.base[1]],
            [0.0, 0.0, 1.0, self.base[2]],
        ]
    }

    /// [`Lwr4::frames`] for a posture known to be finite (e.g. one that passed
    /// [`within_limits`]): the collision checks' hot path, without the check.
    ///
    /// The same operations in the same order as [`Lwr4::frames`], so the same bits; it keeps only
    /// the running frame instead of the whole chain. With the twists' sines and cosines
    /// precomputed (`TWIST`), 130 postures take 16.0 µs instead of 22.1 µs through
    /// [`Lwr4::frames`] (bench `kinematics`, one thread); the seven sine-cosine pairs of the
    /// joint angles then took most of the rest, and are now one vector (see `trig`).
    pub fn frames_unchecked(&self, q: &[f64; DOF]) -> [[f64; 3]; FRAME_COUNT] {
        let (s, c) = joint_sin_cos(q);
        let mut points = [[0.0; 3]; FRAME_COUNT];
        let mut frame = self.base_frame();
        points[0] = origin(&frame);
        for i in 0..DOF {
            frame = compose(&frame, &link(i, s[i], c[i]));
            points[i + 1] = origin(&frame);
        }
        points[FRAME_COUNT - 1] = tool_point_of(&frame);
        points
    }
}

/// `(sin αᵢ, cos αᵢ)` of the twists of [`DH`], exactly as `f64::sin_cos` gives them (a test
/// checks the bits): evaluating them per posture was 7 of the 14 sine-cosine pairs of a
/// forward kinematics. cos(±π/2) is not 0 in f64; it is kept so that the frames are bitwise
/// those of the plain product.
const TWIST: [(f64, f64); DOF] = {
    const C: f64 = 6.123_233_995_736_766e-17;
    [
        (1.0, C),
        (-1.0, C),
        (-1.0, C),
        (1.0, C),
        (1.0, C),
        (-1.0, C),
        (0.0, 1.0),
    ]
};

/// `(sin qᵢ, cos qᵢ)` of the joint angles, as two arrays (lane 7 unused).
#[inline(always)]
fn joint_sin_cos(q: &[f64; DOF]) -> ([f64; LANES], [f64; LANES]) {
    let mut x = [0.0; LANES];
    x[..DOF].copy_from_slice(q);
    let (mut s, mut c) = ([0.0; LANES], [0.0; LANES]);
    sin_cos(&x, &mut s, &mut c);
    (s, c)
}

/// The DH link transform `Rz(θ) Tz(d) Tx(a) Rx(α)` of joint `i` (0-based) at the angle θ whose
/// sine and cosine are `st` and `ct`.
#[inline(always)]
fn link(i: usize, st: f64, ct: f64) -> Frame {
    let (d, a, _) = DH[i];
    let (sa, ca) = TWIST[i];
    [
        [ct, -st * ca, st * sa, a * ct],
        [st, ct * ca, -ct * sa, a * st],
        [0.0, sa, ca, d],
    ]
}

/// A tiny deterministic generator for IK restarts (SplitMix64): reproducible without a seed
/// parameter and without tying the kinematics to the run's random stream.
struct SplitMix64(u64);

impl SplitMix64 {
    /// A number uniform in [0, 1).
    fn unit(&mut self) -> f64 {
        self.0 = self.0.wrapping_add(0x9e37_79b9_7f4a_7c15);
        let mut z = self.0;
        z = (z ^ (z >> 30)).wrapping_mul(0xbf58_476d_1ce4_e5b9);
        z = (z ^ (z >> 27)).wrapping_mul(0x94d0_49bb_1331_11eb);
        z ^= z >> 31;
        (z >> 11) as f64 / (1u64 << 53) as f64
    }
}

/// `q` as a fixed array after checking its length and that every entry is finite.
fn checked_posture(what: &str, q: &[f64]) -> Result<[f64; DOF]> {
    let q: [f64; DOF] = q
        .try_into()
        .map_err(|_| Error::dimension(what, DOF, q.len()))?;
    check::finite(what, &q)?;
    Ok(q)
}

/// Clamps every joint into [`JOINT_LIMITS`].
fn clamp_to_limits(q: &mut [f64; DOF]) {
    for (v, (lo, hi)) in q.iter_mut().zip(&JOINT_LIMITS) {
        *v = v.clamp(*lo, *hi);
    }
}

/// One DLS step from `q` towards reducing `error`, scaled to `max_step` and clamped to the
/// limits. Joints sitting at a limit that the step would push further out are frozen (their
/// Jacobian column zeroed) and the step recomputed, so the free joints do the work.
fn dls_step<const M: usize>(
    q: &[f64; DOF],
    jac: &[[f64; DOF]; M],
    error: [f64; M],
    damping: f64,
    max_step: f64,
) -> [f64; DOF] {
    let mut frozen = [false; DOF];
    let mut dq = [0.0; DOF];
    // Each pass freezes at least one more joint or stops, so DOF + 1 passes suffice.
    for _ in 0..=DOF {
        let mut jac_free = *jac;
        for row in &mut jac_free {
            for (entry, &f) in row.iter_mut().zip(&frozen) {
                if f {
                    *entry = 0.0;
                }
            }
        }
        dq = dls_direction(&jac_free, error, damping);
        let mut changed = false;
        for i in 0..DOF {
            let (lo, hi) = JOINT_LIMITS[i];
            if !frozen[i] && ((q[i] <= lo && dq[i] < 0.0) || (q[i] >= hi && dq[i] > 0.0)) {
                frozen[i] = true;
                changed = true;
            }
        }
        if !changed {
            break;
        }
    }
    let largest = dq.iter().fold(0.0_f64, |m, v| m.max(v.abs()));
    let scale = if largest > max_step {
        max_step / largest
    } else {
        1.0
    };
    let mut next = *q;
    for (v, d) in next.iter_mut().zip(&dq) {
        *v += scale * d;
    }
    clamp_to_limits(&mut next);
    next
}

/// `Jᵀ (J Jᵀ + λ² I)⁻¹ e`: the damped least-squares joint step for task-space error `e`.
fn dls_direction<const M: usize>(
    jac: &[[f64; DOF]; M],
    error: [f64; M],
    damping: f64,
) -> [f64; DOF] {
    let mut jjt = [[0.0; M]; M];
    for r in 0..M {
        for c in 0..M {
            jjt[r][c] = (0..DOF).map(|k| jac[r][k] * jac[c][k]).sum();
        }
        jjt[r][r] += damping * damping;
    }
    let w = solve_spd(jjt, error);
    let mut dq = [0.0; DOF];
    for (k, v) in dq.iter_mut().enumerate() {
        *v = (0..M).map(|r| jac[r][k] * w[r]).sum();
    }
    dq
}

/// Solves `m x = b` for a symmetric positive definite `m` by Cholesky: J Jᵀ + λ² I is SPD for
/// λ > 0, so the factorisation cannot fail (at most 6 × 6 here, not worth a matrix crate).
fn solve_spd<const M: usize>(mut m: [[f64; M]; M], b: [f64; M]) -> [f64; M] {
    for j in 0..M {
        let d = (m[j][j] - (0..j).map(|k| m[j][k] * m[j][k]).sum::<f64>()).sqrt();
        m[j][j] = d;
        for i in j + 1..M {
            m[i][j] = (m[i][j] - (0..j).map(|k| m[i][k] * m[j][k]).sum::<f64>()) / d;
        }
    }
    let mut x = b;
    for i in 0..M {
        x[i] = (x[i] - (0..i).map(|k| m[i][k] * x[k]).sum::<f64>()) / m[i][i];
    }
    for i in (0..M).rev() {
        x[i] = (x[i] - (i + 1..M).map(|k| m[k][i] * x[k]).sum::<f64>()) / m[i][i];
    }
    x
}

/// Euclidean length of an M-vector.
fn norm_n<const M: usize>(a: &[f64; M]) -> f64 {
    a.iter().map(|v| v * v).sum::<f64>().sqrt()
}

/// Positional Jacobian of the point `p` fixed to frame 7 (the tool point, the flange):
/// column i is `zᵢ₋₁ × (p − oᵢ₋₁)` (revolute joints about DH z axes).
fn point_jacobian(chain: &[Frame; DOF + 1], p: [f64; 3]) -> [[f64; DOF]; 3] {
    point_jacobian_upto(chain, p, DOF)
}

/// [`point_jacobian`] of a point fixed to frame `frame`: joints after it do not move it.
fn point_jacobian_upto(chain: &[Frame; DOF + 1], p: [f64; 3], frame: usize) -> [[f64; DOF]; 3] {
    let mut jac = [[0.0; DOF]; 3];
    for (i, frame) in chain.iter().take(frame).enumerate() {
        let z = [frame[0][2], frame[1][2], frame[2][2]];
        let column = cross(z, sub(p, origin(frame)));
        for (row, v) in jac.iter_mut().zip(column) {
            row[i] = v;
        }
    }
    jac
}

/// The tool point: [`TOOL_LENGTH`] along the z axis of frame 7 (the tool's −π/4 turn about
/// that axis moves no point on it).
fn tool_point_of(flange: &Frame) -> [f64; 3] {
    let mut p = origin(flange);
    for (v, row) in p.iter_mut().zip(flange) {
        *v += TOOL_LENGTH * row[2];
    }
    p
}

/// The translation of a transform.
fn origin(frame: &Frame) -> [f64; 3] {
    [frame[0][3], frame[1][3], frame[2][3]]
}

/// `a · b` for transforms stored without their constant last row.
#[inline(always)]
fn compose(a: &Frame, b: &Frame) -> Frame {
    let mut out = [[0.0; 4]; 3];
    for r in 0..3 {
        for c in 0..4 {
            out[r][c] = (0..3).map(|k| a[r][k] * b[k][c]).sum::<f64>();
        }
        out[r][3] += a[r][3];
    }
    out
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::tasks::bin_picking::geometry::dot;
    use rand::{RngExt, SeedableRng};
    use rand_chacha::ChaCha8Rng;

    /// The reference data kept in the crate (see `tests/data/README.md`).
    const DATA_DIR: &str = concat!(env!("CARGO_MANIFEST_DIR"), "/tests/data/");

    /// Rows `(q, position)` of a reference CSV (comment line, header `q1..q7,x,y,z`).
    fn reference(name: &str) -> Vec<([f64; DOF], [f64; 3])> {
        let path = format!("{DATA_DIR}{name}");
        let text = std::fs::read_to_string(&path).unwrap_or_else(|e| {
            panic!("reference data {path} is missing ({e}): it belongs in the crate's tests/data")
        });
        let mut lines = text
            .lines()
            .filter(|l| !l.starts_with('#') && !l.is_empty());
        let header = lines.next().expect("CSV header");
        assert_eq!(
            header.trim(),
            "q1,q2,q3,q4,q5,q6,q7,x,y,z",
            "{path}: header"
        );
        lines
            .map(|line| {
                let v: Vec<f64> = line
                    .split(',')
                    .map(|s| s.trim().parse().expect("a number"))
                    .collect();
                assert_eq!(v.len(), 10, "{path}: row {line}");
                (v[..7].try_into().unwrap(), v[7..].try_into().unwrap())
            })
            .collect()
    }

    fn max_deviation(name: &str, fk: impl Fn(&[f64]) -> [f64; 3]) -> f64 {
        let rows = reference(name);
        assert_eq!(rows.len(), 20, "{name}: rows");
        rows.iter()
            .map(|(q, p)| {
                let d = sub(fk(q), *p);
                // The CSV rounds positions to 3 decimals: each coordinate is off by ≤ 0.5 mm.
                assert!(
                    d.iter().all(|v| v.abs() <= 0.5001e-3),
                    "{name}: {q:?} off by {d:?}"
                );
                norm(d)
            })
            .fold(0.0, f64::max)
    }

    fn random_posture(rng: &mut ChaCha8Rng) -> [f64; DOF] {
        std::array::from_fn(|i| rng.random_range(JOINT_LIMITS[i].0..JOINT_LIMITS[i].1))
    }

    #[test]
    fn kuka_fk_matches_reference_tool_point() {
        let robot = Lwr4::new();
        let dev = max_deviation("kuka_lwr4_fk.csv", |q| robot.tool_point(q).unwrap());
        eprintln!("max tool-point deviation: {:.3} mm", dev * 1e3);
        assert!(dev < 1e-3, "deviation {dev} m");
    }

    #[test]
    fn kuka_fk_matches_reference_flange() {
        let robot = Lwr4::new();
        let dev = max_deviation("kuka_lwr4_fk_flange.csv", |q| robot.flange(q).unwrap());
        eprintln!("max flange deviation: {:.3} mm", dev * 1e3);
        assert!(dev < 1e-3, "deviation {dev} m");
    }

    /// Turning one joint moves the elbow, the wrist and the tool point by at most the joint's
    /// change times their lever arms.
    #[test]
    fn kuka_lever_arms_bound_the_motion_of_points() {
        assert_eq!(lever_arms(3, 0.0), [0.4, 0.4, 0.0, 0.0, 0.0, 0.0, 0.0]);
        let robot = Lwr4::in_cell(SHOULDER_HEIGHT).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(23);
        let points = [(3, 0.0, 3), (5, 0.0, 5), (7, TOOL_LENGTH, FRAME_COUNT - 1)];
        for _ in 0..2000 {
            let q = random_posture(&mut rng);
            let j = rng.random_range(0..DOF);
            let mut q2 = q;
            q2[j] = rng.random_range(JOINT_LIMITS[j].0..JOINT_LIMITS[j].1);
            let (f, f2) = (robot.frames_unchecked(&q), robot.frames_unchecked(&q2));
            for (m, extra, index) in points {
                let moved = norm(sub(f2[index], f[index]));
                let bound = (q2[j] - q[j]).abs() * lever_arms(m, extra)[j];
                assert!(
                    moved <= bound + 1e-12,
                    "frame {m}, joint {j}: {moved} > {bound}"
                );
            }
        }
    }

    #[test]
    fn kuka_twist_table_is_bitwise_sin_cos() {
        for (i, &(_, _, alpha)) in DH.iter().enumerate() {
            let (s, c) = alpha.sin_cos();
            assert_eq!(TWIST[i].0.to_bits(), s.to_bits(), "sin α{}", i + 1);
            assert_eq!(TWIST[i].1.to_bits(), c.to_bits(), "cos α{}", i + 1);
        }
    }

    /// The fast path gives bitwise the frames of the whole chain (up to the sign of zeros).
    #[test]
    fn kuka_frames_unchecked_match_the_chain() {
        let robot = Lwr4::in_cell(SHOULDER_HEIGHT).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(17);
        for _ in 0..1000 {
            let q = random_posture(&mut rng);
            let chain = robot.chain_of(&q);
            let fast = robot.frames_unchecked(&q);
            for (p, frame) in fast.iter().zip(&chain) {
                assert_eq!(*p, origin(frame));
            }
            assert_eq!(fast[FRAME_COUNT - 1], tool_point_of(&chain[DOF]));
        }
    }

    #[test]
    fn kuka_zero_posture_and_frames() {
        let robot = Lwr4::new();
        let p = robot.tool_point(&[0.0; DOF]).unwrap();
        assert!(norm(sub(p, [0.0, 0.0, 0.893])) < 1e-12, "{p:?}");
        let f = robot.frames(&[0.0; DOF]).unwrap();
        let z: Vec<f64> = f.iter().map(|p| p[2]).collect();
        let expected = [0.0, 0.0, 0.0, 0.4, 0.4, 0.79, 0.79, 0.79, 0.893];
        for (a, b) in z.iter().zip(expected) {
            assert!((a - b).abs() < 1e-12, "{z:?}");
        }

        // The cell only shifts everything by the shoulder height.
        let cell = Lwr4::in_cell(SHOULDER_HEIGHT).unwrap();
        assert_eq!(cell.base(), [0.0, 0.0, 0.31]);
        let mut rng = ChaCha8Rng::seed_from_u64(3);
        let q = random_posture(&mut rng);
        let (a, b) = (robot.frames(&q).unwrap(), cell.frames(&q).unwrap());
        for (pa, pb) in a.iter().zip(&b) {
            assert!(norm(sub(*pb, [pa[0], pa[1], pa[2] + 0.31])) < 1e-12);
        }
        assert_eq!(b[FRAME_COUNT - 1], cell.tool_point(&q).unwrap());
        assert_eq!(b[DOF], cell.flange(&q).unwrap());
    }

    #[test]
    fn kuka_jacobian_matches_finite_differences() {
        let robot = Lwr4::in_cell(SHOULDER_HEIGHT).unwrap();
        let mut rng = ChaCha8Rng::seed_from_u64(11);
        let h = 1e-6;
        for _ in 0..20 {
            let q = random_posture(&mut rng);
            let jac = robot.jacobian(&q).unwrap();
            for j in 0..DOF {
                let (mut qp, mut qm) = (q, q);
                qp[j] += h;
                qm[j] -= h;
                let (pp, pm) = (
                    robot.tool_point(&qp).unwrap(),
                    robot.tool_point(&qm).unwrap(),
                );
                for r in 0..3 {
                    let fd = (pp[r] - pm[r]) / (2.0 * h);
                    assert!(
                        (fd - jac[r][j]).abs() < 1e-6,
                        "J[{r}][{j}] {} vs {fd}",
                        jac[r][j]
                    );
                }
            }
        }
    }

    #[test]
    fn kuka_ik_reaches_reachable_targets_within_limits() {
        let robot = Lwr4::in_cell(SHOULDER_HEIGHT).unwrap();
        let params = IkParams::default();
        let mut rng = ChaCha8Rng::seed_from_u64(2017);
        let cases = 50;
        let (mut hits, mut iterations) = (0, 0);
        for _ in 0..cases {
            let target = robot.tool_point(&random_posture(&mut rng)).unwrap();
            let q0 = random_posture(&mut rng);
            let sol = robot.ik(target, &q0, &params).unwrap();
            assert!(within_limits(&sol.q), "{:?}", sol.q);
            let reached = robot.tool_point(&sol.q).unwrap();
            assert!((norm(sub(reached, target)) - sol.error).abs() < 1e-12);
            assert_eq!(sol.converged, sol.error <= params.tolerance);
            if sol.error < 1e-3 {
                hits += 1;
            }
            iterations += sol.iterations;
        }
        eprintln!(
            "IK: {hits}/{cases} within 1 mm, mean iterations {:.1}",
            iterations as f64 / cases as f64
        );
        assert!(hits * 100 >= 95 * cases, "{hits}/{cases}");
    }

    #[test]
    fn kuka_ik_tool_meets_point_axis_and_elbow_plane() {
        let robot = Lwr4::in_cell(SHOULDER_HEIGHT).unwrap();
        let q0 = [0.1, 0.6, 0.0, -1.2, 0.0, 0.9, 0.0];
        let axis = [0.2, 0.1, 1.0];
        for elbow_y in [None, Some(0.05)] {
            let goal = ToolGoal {
                point: [0.5, 0.05, 0.2],
                axis,
                elbow_y,
            };
            let sol = robot.ik_tool(&goal, &q0, &IkParams::default()).unwrap();
            assert!(sol.converged, "{sol:?}");
            let f = robot.frames(&sol.q).unwrap();
            let tool = f[FRAME_COUNT - 1];
            assert!(norm(sub(tool, goal.point)) < 1e-4);
            // The flange lies along the requested axis, TOOL_LENGTH from the tip.
            let dir = sub(f[DOF], tool);
            let n = norm(axis);
            let along = dot(dir, axis) / n;
            assert!((along - TOOL_LENGTH).abs() < 1e-4, "{along}");
            if let Some(y) = elbow_y {
                assert!((f[3][1] - y).abs() < 1e-4, "elbow y {}", f[3][1]);
            }
        }
        let bad = ToolGoal {
            point: [0.5, 0.0, 0.2],
            axis: [0.0; 3],
            elbow_y: None,
        };
        assert!(robot.ik_tool(&bad, &q0, &IkParams::default()).is_err());
    }

    #[test]
    fn kuka_ik_fails_cleanly_for_unreachable_targets() {
        let robot = Lwr4::new();
        // The arm is 0.893 m long: 2 m away cannot be reached.
        let sol = robot
            .ik([2.0, 0.0, 0.0], &[0.1; DOF], &IkParams::default())
            .unwrap();
        assert!(!sol.converged);
        assert!(sol.error > 1.0);
        assert!(within_limits(&sol.q));
        // A start outside the limits is clamped into them.
        let start = [3.0, -3.0, 0.0, 0.0, 0.0, 0.0, 0.0];
        let sol = robot
            .ik([0.3, 0.2, 0.4], &start, &IkParams::default())
            .unwrap();
        assert!(within_limits(&sol.q));
        // Restarts come from a fixed generator: the same call gives the same answer.
        let again = robot
            .ik([0.3, 0.2, 0.4], &start, &IkParams::default())
            .unwrap();
        assert_eq!(sol, again);
    }

    #[test]
    fn kuka_rejects_bad_inputs() {
        let robot = Lwr4::new();
        assert!(matches!(
            robot.tool_point(&[0.0; 6]),
            Err(Error::Dimension {
                expected: 7,
                got: 6,
                ..
            })
        ));
        assert!(robot.frames(&[0.0; 8]).is_err());
        assert!(robot.jacobian(&[]).is_err());
        let mut q = [0.0; DOF];
        q[3] = f64::NAN;
        assert!(matches!(
            robot.flange(&q),
            Err(Error::InvalidSetting { .. })
        ));
        q[3] = f64::INFINITY;
        assert!(robot.tool_point(&q).is_err());
        let good = IkParams::default();
        assert!(robot.ik([0.3, 0.0, 0.5], &q, &good).is_err());
        assert!(robot.ik([f64::NAN, 0.0, 0.5], &[0.0; DOF], &good).is_err());
        assert!(robot.ik([0.3, 0.0, 0.5], &[0.0; 3], &good).is_err());
        for bad in [
            IkParams {
                damping: 0.0,
                ..good
            },
            IkParams {
                max_step: f64::NAN,
                ..good
            },
            IkParams {
                max_iterations: 0,
                ..good
            },
            IkParams {
                tolerance: -1.0,
                ..good
            },
        ] {
            assert!(robot.ik([0.3, 0.0, 0.5], &[0.0; DOF], &bad).is_err());
        }
        assert!(Lwr4::in_cell(f64::NAN).is_err());
        assert!(Lwr4::with_base([0.0, f64::INFINITY, 0.0]).is_err());
        assert!(!within_limits(&[0.0; 6]));
        assert!(!within_limits(&[f64::NAN; DOF]));
        let bounds = joint_bounds();
        assert_eq!(bounds.dim(), DOF);
        assert!(bounds.contains(&[0.0; DOF]));
        assert!(check_posture(&[0.0; DOF]).is_ok());
        let msg = |q: &[f64]| check_posture(q).unwrap_err().to_string();
        assert!(msg(&[0.0; 3]).contains("joint vector"));
        assert!(msg(&[0.0, 2.2, 0.0, 0.0, 0.0, 0.0, 0.0]).contains("joint 2"));
        assert!(msg(&[f64::NAN; DOF]).contains("joint vector"));
    }
}
