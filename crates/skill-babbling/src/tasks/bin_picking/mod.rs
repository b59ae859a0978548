//! Collision-free bin picking with the KUKA LWR 4 (Sect. 5.3, docs/design.md §5): a
//! joint-space DMP with its goal as the action (`y ∈ R^77`), the tool point of the goal posture
//! as the outcome, and feasibility (no collision with the [`Cell`], joint ranges kept) checked at
//! every step of the rollout.
//!
//! The demonstration ([`Demonstration::paper`]) is built, not recorded: Cartesian way points from
//! the start posture over the bin's left wall (+y) into the bin, minimum-jerk timing per segment,
//! and inverse kinematics that holds the tool [`TOOL_TILT_DEG`] from vertical.

pub mod cell;
mod geometry;
pub mod kuka;
pub mod mjcf;
mod task;
pub(crate) mod trig;

pub use task::{
    BinPickingSettings, BinPickingTask, BinSettings, PostureAnswer, bin_task, posture_answer,
};

use crate::core::{ActionBounds, InRegion, InverseModel, Plant, Rollout, Softmax, SoftmaxNorm};
use crate::core::{Criterion, Trajectory};
use crate::dmp::{Dmp, DmpParams};
use crate::error::{Error, Result};
use crate::evaluation::TestSet;
use crate::tasks::via_points::EXTRA_STEPS;
use cell::Cell;
use geometry::{norm, sub, unit};
use kuka::{DOF, IkParams, Lwr4, SHOULDER_HEIGHT, ToolGoal, joint_bounds, within_limits};

/// Start posture of every motion, in degrees (docs/design.md §5): the arm turned to the left of the
/// bin (+y), elbow bent, tool pointing down.
pub const START_DEG: [f64; DOF] = [90.0, -40.0, 0.0, 40.0, 0.0, -50.0, 0.0];
/// Samples K of the demonstration.
pub const DEMO_SAMPLES: usize = 100;
/// Where the demonstration grasps in the paper's cell: the centre of the bin's inner cuboid, in
/// metres (a demonstration in another cell grasps at its bin's centre, at this height).
pub const GRASP: [f64; 3] = [0.48, 0.0, 0.16];
/// Height of the demonstration's tool point above the left wall's rim, metres (docs/design.md §5).
pub const RIM_CLEARANCE: f64 = 0.03;
/// World y of the approach way point, outside the bin to the left (metres).
pub const APPROACH_Y: f64 = 0.40;
/// Height of the approach way point above the way point over the wall (metres).
pub const APPROACH_RISE: f64 = 0.03;
/// Angle between the tool and the vertical during the demonstration, in degrees. The flange
/// leans away from the robot (+x): with the wrist over the tool or further out, position-only
/// IK keeps the forearm clear of the bin's near wall for every test target.
pub const TOOL_TILT_DEG: f64 = 10.0;
/// Exploration noise of the goal joints (Sect. 5.3.2), radians.
pub const GOAL_NOISE: f64 = 0.05;
/// Exploration noise of the shape weights relative to their spread: `0.1 · std(ω)`.
pub const WEIGHT_NOISE: f64 = 0.1;
/// Margin of the 4 × 4 × 4 test grid from the bin's side walls (larger than the forearm's and
/// the hand's capsule radii, so that a reaching posture can be collision-free), metres.
pub const TEST_WALL_MARGIN: f64 = 0.07;
/// Margin of the test grid from the bin's floor and rim, metres.
pub const TEST_FLOOR_MARGIN: f64 = 0.05;
/// Points per axis of the test grid.
pub const TEST_GRID: usize = 4;

/// The demonstration: a collision-free joint trajectory from [`START_DEG`] to a grasp at
/// [`GRASP`], with the Cartesian way points it was made from.
#[derive(Clone, Debug, PartialEq)]
pub struct Demonstration {
    /// `K` joint vectors (radians), the first the start posture.
    pub joints: Vec<Vec<f64>>,
    /// The tool point of every sample (world coordinates, metres).
    pub tool_path: Vec<[f64; 3]>,
    /// The Cartesian way points: start, over the left wall, pre-grasp above the bin centre, grasp.
    pub way_points: Vec<[f64; 3]>,
}

impl Demonstration {
    /// The demonstration of docs/design.md §5 in `cell`, by `robot`. Way points: the start's tool
    /// point; an approach point left of the bin ([`APPROACH_Y`]); [`RIM_CLEARANCE`] above the
    /// middle of the left wall; a pre-grasp at that height above the bin centre; straight down
    /// to the bin centre at [`GRASP`]'s height. One minimum-jerk time law over the length of the
    /// whole path (at rest only at its ends); [`Lwr4::ik_tool`] at every sample from
    /// the previous posture, the tool turning from its start direction to [`TOOL_TILT_DEG`]
    /// from vertical on the first segment.
    pub fn paper(robot: &Lwr4, cell: &Cell) -> Result<Demonstration> {
        let start: Vec<f64> = START_DEG.iter().map(|d| d.to_radians()).collect();
        let frames = robot.frames(&start)?;
        let p0 = frames[frames.len() - 1];
        let axis0 = unit(sub(frames[DOF], p0));
        let (lo, hi) = cell.bin_inner();
        // The wall at large y (the robot's left); its rim is its top. The hand's rounded end is
        // the tool point, so the tool's height above the rim is the hand's clearance.
        let left = cell.boxes()[4];
        let over = left.max[2] + RIM_CLEARANCE;
        let centre = [0.5 * (lo[0] + hi[0]), 0.0, GRASP[2]];
        let wall = [centre[0], 0.5 * (left.min[1] + left.max[1]), over];
        // A straight line from the start to the wall folds the arm so far that the elbow
        // nearly touches the ceiling (1.2 cm); approaching from outside the bin first keeps
        // the wrist away from the shoulder.
        let approach = [centre[0], APPROACH_Y, over + APPROACH_RISE];
        let pre = [centre[0], centre[1], over];
        let way_points = vec![p0, approach, wall, pre, centre];
        let tilt = TOOL_TILT_DEG.to_radians();
        let axis1 = [tilt.sin(), 0.0, tilt.cos()];

        let lengths: Vec<f64> = way_points
            .windows(2)
            .map(|w| norm(sub(w[1], w[0])))
            .collect();
        let total: f64 = lengths.iter().sum();
        let params = IkParams {
            restarts: 0,
            tolerance: 1e-6,
            ..IkParams::default()
        };
        let (wall_segment, descent) = (2, 3);
        let mut joints = vec![start.clone()];
        let mut tool_path = vec![p0];
        let mut q = start;
        let mut elbow_at_wall = None;
        for j in 1..DEMO_SAMPLES {
            // One minimum-jerk time law for the whole path, so the tool starts and ends at rest
            // but does not stop at the way points.
            let t = min_jerk(j as f64 / (DEMO_SAMPLES - 1) as f64) * total;
            let (segment, phase) = locate(&lengths, t);
            let (a, b) = (way_points[segment], way_points[segment + 1]);
            let point = std::array::from_fn(|k| a[k] + phase * (b[k] - a[k]));
            let axis = if segment == 0 {
                unit(std::array::from_fn(|k| {
                    axis0[k] + phase * (axis1[k] - axis0[k])
                }))
            } else {
                axis1
            };
            // The swivel is free until the wall; from there to the pre-grasp the elbow moves
            // into the vertical plane y = 0 and stays there on the descent. With the swivel
            // left as the approach from the left made it, position-only IK for targets at the
            // left of the bin lays the forearm on the left wall (0.1 cm clearance).
            let elbow_y = if segment == wall_segment {
                let e0 = match elbow_at_wall {
                    Some(e) => e,
                    None => *elbow_at_wall.insert(robot.frames(&q)?[3][1]),
                };
                Some(e0 * (1.0 - phase))
            } else if segment == descent {
                Some(0.0)
            } else {
                None
            };
            let goal = ToolGoal {
                point,
                axis,
                elbow_y,
            };
            let sol = robot.ik_tool(&goal, &q, &params)?;
            if !sol.converged {
                return Err(Error::setting(
                    "bin-picking demonstration",
                    format!("way point {point:?}"),
                    format!("reachable with the tool {TOOL_TILT_DEG}° from vertical"),
                ));
            }
            q = sol.q.to_vec();
            tool_path.push(sol.position);
            joints.push(q.clone());
        }
        Ok(Demonstration {
            joints,
            tool_path,
            way_points,
        })
    }
}

/// The bin-picking plant: action = 70 DMP shape weights (row-major, one block of G per joint)
/// then the 7 goal joints; outcome = tool point of the goal posture; rollout = the joint
/// trajectory of `K + 30` steps, feasible when every step and the goal keep the joint ranges and
/// are free of collisions.
#[derive(Clone, Debug)]
pub struct BinPicking {
    robot: Lwr4,
    cell: Cell,
    demo: Demonstration,
    dmp: Dmp,
    steps: usize,
    bounds: ActionBounds,
    /// [`kuka::lever_arms`] of the elbow (frame 3), the wrist (frame 5) and the hand's end (on
    /// the tool axis, at most [`kuka::TOOL_LENGTH`] from frame 7).
    lever_arms: [[f64; DOF]; 3],
}

impl BinPicking {
    /// The paper's task: [`Cell::paper`], the robot's shoulder at [`SHOULDER_HEIGHT`], the
    /// demonstration [`Demonstration::paper`] fitted with `dmp` (the paper: G = 10 per joint).
    pub fn paper(dmp: &DmpParams) -> Result<Self> {
        let robot = Lwr4::in_cell(SHOULDER_HEIGHT)?;
        let cell = Cell::paper();
        let demo = Demonstration::paper(&robot, &cell)?;
        BinPicking::new(robot, cell, demo, dmp)
    }

    /// The task for any robot placement, cell and demonstration.
    pub fn new(robot: Lwr4, cell: Cell, demo: Demonstration, dmp: &DmpParams) -> Result<Self> {
        for (i, q) in demo.joints.iter().enumerate() {
            if !within_limits(q) {
                return Err(Error::setting(
                    format!("demonstration sample {i}"),
                    format!("{q:?}"),
                    "7 joint angles inside the LWR 4's ranges",
                ));
            }
        }
        let dmp = Dmp::fit(dmp, &demo.joints)?;
        let n = dmp.n_parameters(false);
        // The shape weights are unbounded; f64::MAX keeps the bounds finite and serialisable.
        let mut lower = vec![-f64::MAX; n];
        let mut upper = vec![f64::MAX; n];
        let joints = joint_bounds();
        lower.extend(joints.lower());
        upper.extend(joints.upper());
        Ok(BinPicking {
            robot,
            cell,
            steps: demo.joints.len() + EXTRA_STEPS,
            demo,
            dmp,
            bounds: ActionBounds::new(lower, upper)?,
            lever_arms: [
                kuka::lever_arms(3, 0.0),
                kuka::lever_arms(5, 0.0),
                kuka::lever_arms(DOF, kuka::TOOL_LENGTH),
            ],
        })
    }

    /// The robot.
    pub fn robot(&self) -> &Lwr4 {
        &self.robot
    }

    /// The cell.
    pub fn cell(&self) -> &Cell {
        &self.cell
    }

    /// The demonstration.
    pub fn demo(&self) -> &Demonstration {
        &self.demo
    }

    /// The DMP fitted to the demonstration.
    pub fn dmp(&self) -> &Dmp {
        &self.dmp
    }

    /// Steps of a rollout (`K + 30`).
    pub fn steps(&self) -> usize {
        self.steps
    }

    /// `y_ini`: the fitted DMP's weights followed by its goal (the demonstration's last posture).
    pub fn initial_action(&self) -> Vec<f64> {
        self.dmp.parameters(true)
    }

    /// The paper's diagonal exploration noise (Sect. 5.3.2): `0.1 · std(ω)` for each shape
    /// weight, 0.05 rad for each goal joint.
    pub fn paper_noise(&self) -> Vec<f64> {
        self.paper_noise_with(WEIGHT_NOISE, GOAL_NOISE)
    }

    /// The diagonal exploration noise with `weight_noise · std(ω)` for each shape weight and
    /// `goal_noise` radians for each goal joint.
    pub fn paper_noise_with(&self, weight_noise: f64, goal_noise: f64) -> Vec<f64> {
        let n = self.dmp.n_parameters(false);
        let mut sigmas = vec![weight_noise * self.dmp.std_of_weights(); n];
        sigmas.extend([goal_noise; DOF]);
        sigmas
    }

    /// The bin's inner cuboid, metres: where the targets lie, and the box a learner scales its
    /// inputs to (docs/design.md §2: the bin then spans [−1, 1] in every direction).
    pub fn target_box(&self) -> ActionBounds {
        let (lo, hi) = self.cell.bin_inner();
        ActionBounds::new(lo.to_vec(), hi.to_vec()).expect("the bin's inner cuboid is a box")
    }

    /// The joint trajectory (`K + 30` postures) of action `y`, unclipped.
    pub fn motion(&self, y: &[f64]) -> Result<Vec<Vec<f64>>> {
        let mut out = vec![0.0; self.steps * DOF];
        self.dmp.rollout_with(y, true, self.steps, &mut out)?;
        Ok(out.chunks_exact(DOF).map(<[f64]>::to_vec).collect())
    }

    /// The tool point of every posture of a joint trajectory (for figures).
    pub fn tool_path(&self, joints: &Trajectory) -> Vec<[f64; 3]> {
        joints
            .iter()
            .map(|q| self.robot.tool_point(q).unwrap_or([f64::NAN; 3]))
            .collect()
    }

    /// The smallest clearance, in metres, of the robot's capsules from the cell over a joint
    /// trajectory (negative: the deepest penetration); NaN if a posture is not finite.
    pub fn clearance(&self, joints: &Trajectory) -> f64 {
        joints
            .iter()
            .map(|q| match self.robot.frames(q) {
                Ok(f) => self.cell.clearance(&f),
                Err(_) => f64::NAN,
            })
            .fold(f64::INFINITY, |a, b| if b.is_nan() { b } else { a.min(b) })
    }

    /// The region criterion: weight 1 when the outcome lies in the bin's inner cuboid.
    pub fn region_criterion(&self) -> impl Criterion + 'static {
        let cell = self.cell.clone();
        InRegion::new("in-bin", move |x: &[f64]| {
            x.len() == 3 && cell.in_bin([x[0], x[1], x[2]])
        })
    }

    /// The path-length criterion: a softmax with selectivity `alpha` (the paper: 1) over the
    /// joint-space length of the whole rollout.
    pub fn path_length_criterion(
        &self,
        alpha: f64,
        norm: SoftmaxNorm,
    ) -> Result<impl Criterion + 'static> {
        Softmax::new("path-length", alpha, norm, path_length)
    }

    /// The 64 test targets of docs/design.md §5: a 4×4×4 grid, [`TEST_WALL_MARGIN`] from the bin's
    /// side walls and [`TEST_FLOOR_MARGIN`] from floor and rim.
    pub fn test_set(&self) -> TestSet {
        let (lo, hi) = self.cell.bin_inner();
        let margin = [TEST_WALL_MARGIN, TEST_WALL_MARGIN, TEST_FLOOR_MARGIN];
        let axis = |k: usize| -> Vec<f64> {
            let (a, b) = (lo[k] + margin[k], hi[k] - margin[k]);
            (0..TEST_GRID)
                .map(|i| a + (b - a) * i as f64 / (TEST_GRID - 1) as f64)
                .collect()
        };
        let (xs, ys, zs) = (axis(0), axis(1), axis(2));
        let mut targets = Vec::new();
        for &x in &xs {
            for &y in &ys {
                for &z in &zs {
                    targets.push(vec![x, y, z]);
                }
            }
        }
        TestSet {
            name: "bin4x4x4".into(),
            targets,
            spacing: xs[1] - xs[0],
            margin: TEST_WALL_MARGIN,
            point_dim: None,
        }
    }

    /// The naive alternative of Sect. 5.3: the demonstration's DMP with its goal from
    /// position-only damped least-squares IK, started at the demonstration's goal posture.
    pub fn baseline(&self) -> IkBaseline {
        IkBaseline {
            weights: self.dmp.parameters(false),
            start: self.dmp.goal().to_vec(),
            robot: self.robot,
            params: IkParams {
                restarts: 0,
                ..IkParams::default()
            },
        }
    }
}

/// The joint-space length `Σ_j |q_{j+1} − q_j|` of a rollout's trajectory (NaN without one).
pub fn path_length(r: &Rollout) -> f64 {
    match &r.trajectory {
        Some(t) => t
            .as_slice()
            .windows(2 * DOF)
            .step_by(DOF)
            .map(|w| {
                (0..DOF)
                    .map(|k| (w[DOF + k] - w[k]).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .sum(),
        None => f64::NAN,
    }
}

impl Plant for BinPicking {
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn action_dim(&self) -> usize {
        self.dmp.n_parameters(true)
    }

    fn outcome_dim(&self) -> usize {
        3
    }

    fn action_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.bounds)
    }

    fn rollout(&self, action: &[f64]) -> Rollout {
        let failed = || Rollout {
            outcome: vec![f64::NAN; 3],
            trajectory: None,
            feasible: false,
        };
        let mut out = vec![0.0; self.steps * DOF];
        if self
            .dmp
            .rollout_with(action, true, self.steps, &mut out)
            .is_err()
        {
            return failed();
        }
        let goal = &action[action.len() - DOF..];
        let Ok(goal_frames) = self.robot.frames(goal) else {
            return failed();
        };
        let tool = goal_frames[goal_frames.len() - 1];
        // Checked goal first, then every step until the first violation.
        let feasible =
            within_limits(goal) && !self.cell.collides(&goal_frames) && self.path_is_free(&out);
        Rollout {
            outcome: tool.to_vec(),
            trajectory: Trajectory::new(DOF, out).ok(),
            feasible,
        }
    }
}

/// Safety margin, in metres, of skipping a posture's collision check in
/// [`BinPicking::path_is_free`]: far above the rounding of the kinematics and the distances
/// (1e-15 m) and above the band in which parry3d decides a verdict (1e-6 m), so a skipped
/// posture is one whose exact check would have found it free.
const SKIP_MARGIN: f64 = 1e-5;

impl BinPicking {
    /// Whether every posture of `path` (`steps × DOF`, row-major) keeps the joint ranges and is
    /// free of collisions: the same verdict as checking each with [`Cell::collides`].
    ///
    /// Consecutive postures of a rollout are close, so most checks are skipped (conservative
    /// advancement): the last posture checked (the anchor) leaves every link a clearance `c`,
    /// and a later posture whose joints differ from the anchor's by `Δq` moves each link's end
    /// points by at most `Σ |Δqᵢ| · armᵢ` ([`kuka::lever_arms`]); a capsule moves no further
    /// than its end points, so while that is below `c` (less [`SKIP_MARGIN`]) the posture cannot
    /// collide and needs neither kinematics nor a check. The joint ranges are checked for every
    /// posture. Measured (bench `plant_rollout`, one thread, with the faster checks of
    /// [`Cell::collides`]): 15.3 µs against 21.9 µs for checking every posture. (Making the
    /// goal a second anchor, since the motion settles there, gained nothing measurable.)
    fn path_is_free(&self, path: &[f64]) -> bool {
        let arms = &self.lever_arms;
        let mut anchor: Option<([f64; DOF], [f64; 3])> = None;
        for q in path.chunks_exact(DOF) {
            // Inside the limits means finite, so the unchecked kinematics are safe to use.
            if !within_limits(q) {
                return false;
            }
            let q: [f64; DOF] = q.try_into().expect("chunks of DOF");
            if let Some((qa, clear)) = &anchor {
                // How far the elbow, the wrist and the hand's end may have moved.
                let mut moved = [0.0; 3];
                for i in 0..DOF {
                    let dq = (q[i] - qa[i]).abs();
                    for (m, arm) in moved.iter_mut().zip(arms) {
                        *m += dq * arm[i];
                    }
                }
                // Upper arm: shoulder (fixed) to elbow; forearm: elbow to wrist; hand: wrist to
                // its end.
                let links = [moved[0], moved[0].max(moved[1]), moved[1].max(moved[2])];
                if links.iter().zip(clear).all(|(m, c)| m + SKIP_MARGIN < *c) {
                    continue;
                }
            }
            match self.cell.link_clearances(&self.robot.frames_unchecked(&q)) {
                Some(clear) => anchor = Some((q, clear)),
                None => return false,
            }
        }
        true
    }
}

/// The baseline "inverse model" of Sect. 5.3: fixed shape weights (the demonstration's) and a
/// goal posture from position-only IK. It does not learn.
#[derive(Clone, Debug)]
pub struct IkBaseline {
    weights: Vec<f64>,
    start: Vec<f64>,
    robot: Lwr4,
    params: IkParams,
}

impl InverseModel for IkBaseline {
    fn input_dim(&self) -> usize {
        3
    }

    fn output_dim(&self) -> usize {
        self.weights.len() + DOF
    }

    fn predict_into(&self, x: &[f64], y: &mut [f64]) {
        let n = self.weights.len();
        y[..n].copy_from_slice(&self.weights);
        let goal = x
            .try_into()
            .map_err(|_| Error::dimension("target", 3, x.len()))
            .and_then(|t| self.robot.ik(t, &self.start, &self.params));
        match goal {
            Ok(sol) => y[n..].copy_from_slice(&sol.q),
            Err(_) => y[n..].fill(f64::NAN),
        }
    }

    /// The baseline is fixed: samples are ignored.
    fn learn(&mut self, _samples: &crate::core::Samples) {}
}

/// The rest-to-rest minimum-jerk phase `10s³ − 15s⁴ + 6s⁵` for `s ∈ [0, 1]`.
fn min_jerk(s: f64) -> f64 {
    s * s * s * (10.0 - 15.0 * s + 6.0 * s * s)
}

/// The segment that arc length `t` falls on, and the position `s ∈ [0, 1]` on it.
fn locate(lengths: &[f64], t: f64) -> (usize, f64) {
    let mut rest = t;
    for (i, &l) in lengths.iter().enumerate() {
        if rest <= l || i + 1 == lengths.len() {
            return (
                i,
                if l > 0.0 {
                    (rest / l).clamp(0.0, 1.0)
                } else {
                    1.0
                },
            );
        }
        rest -= l;
    }
    (0, 0.0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::evaluation::metrics::{execute, outcome_error};

    fn task() -> BinPicking {
        BinPicking::paper(&DmpParams::default()).unwrap()
    }

    #[test]
    fn bin_demo_is_collision_free_with_margin() {
        let t = task();
        let d = t.demo();
        assert_eq!(d.joints.len(), DEMO_SAMPLES);
        let start: Vec<f64> = START_DEG.iter().map(|v| v.to_radians()).collect();
        assert_eq!(d.joints[0], start);
        let last = d.tool_path[DEMO_SAMPLES - 1];
        assert!(norm(sub(last, GRASP)) < 1e-4, "grasp {last:?}");
        let demo = Trajectory::new(DOF, d.joints.concat()).unwrap();
        let r = t.rollout(&t.initial_action());
        let motion = r.trajectory.as_ref().unwrap();
        eprintln!(
            "way points {:?}\ndemo clearance {:.4}, DMP clearance {:.4}, DMP goal {:?}",
            d.way_points,
            t.clearance(&demo),
            t.clearance(motion),
            r.outcome
        );
        assert!(r.feasible);
        // docs/design.md §5: the demonstration's DMP clears every obstacle by at least 3 cm.
        assert!(t.clearance(motion) >= 0.03);
        assert!(norm(sub([r.outcome[0], r.outcome[1], r.outcome[2]], GRASP)) < 0.01);
    }

    /// Skipping checks by conservative advancement gives the verdict of checking every posture,
    /// on noisy actions around the demonstration (a mix of free and colliding rollouts).
    #[test]
    fn bin_skipped_checks_give_the_same_verdicts() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, StandardNormal};
        let t = task();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(4);
        let mut out = vec![0.0; t.steps() * DOF];
        let (mut free, tried) = (0, 3000);
        for i in 0..tried {
            let scale = [1.0, 3.0, 10.0][i % 3];
            let mut y = t.initial_action();
            for (v, s) in y.iter_mut().zip(t.paper_noise()) {
                let z: f64 = StandardNormal.sample(&mut rng);
                *v += scale * s * z;
            }
            t.dmp().rollout_with(&y, true, t.steps(), &mut out).unwrap();
            let every = out
                .chunks_exact(DOF)
                .all(|q| within_limits(q) && !t.cell().collides(&t.robot().frames(q).unwrap()));
            assert_eq!(t.path_is_free(&out), every, "action {i}");
            free += every as usize;
        }
        eprintln!("{free} of {tried} rollouts free");
        assert!(free > tried / 10 && free < tried * 9 / 10, "{free}");
    }

    #[test]
    fn bin_baseline_collides_in_transit() {
        let t = task();
        let base = t.baseline();
        let set = t.test_set();
        assert_eq!(set.targets.len(), 64);
        let mut action = vec![0.0; t.action_dim()];
        let mut free = 0;
        let mut worst_goal = f64::INFINITY;
        let mut worst_err: f64 = 0.0;
        for x in &set.targets {
            let r = execute(&t, &base, x, &mut action);
            let goal = &action[action.len() - DOF..];
            let f = t.robot().frames(goal).unwrap();
            worst_goal = worst_goal.min(t.cell().clearance(&f));
            worst_err = worst_err.max(outcome_error(&r.outcome, x, None));
            free += r.feasible as usize;
        }
        eprintln!(
            "baseline: {free}/64 collision-free, goal clearance >= {worst_goal:.4}, error <= {worst_err:.2e}"
        );
        // Every goal posture is free (docs/design.md §5 asks ≈ 1.5 cm; here 1.49 cm), so the
        // baseline's collisions happen in the transit, as in the paper.
        assert!(worst_goal >= 0.0145, "goal clearance {worst_goal}");
        assert!(worst_err < 1e-3);
        // The bound: at most 35 % collision-free (22 of 64); the paper has 17 %.
        assert!(free <= 22, "{free} of 64 baseline motions collision-free");
    }
}
