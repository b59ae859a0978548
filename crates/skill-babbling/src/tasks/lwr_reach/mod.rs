//! `lwr-reach`: 3-D reaching with the 7-joint KUKA LWR 4 of the bin-picking task, without the
//! bin (not in the paper). The action is a posture (7 joint angles, radians, within the
//! robot's joint ranges), the outcome the flange's position (metres, shoulder at the origin).
//!
//! The test targets are a grid in front of the robot, kept where the arm reaches: a grid point
//! counts as reachable when one of [`REACH_SAMPLES`] postures, uniform in the joint ranges
//! from a fixed generator, puts the flange within [`REACH_TOLERANCE`] of it. The arm has seven
//! joints for three outcome dimensions, so the inverse model must pick one of many postures
//! for each target; the efficiency criterion of the paper makes that choice consistent.

use crate::core::{ActionBounds, Monitor, Plant, Rollout};
use crate::error::{Error, Result};
use crate::evaluation::TestSet;
use crate::tasks::bin_picking::kuka::{DOF, Lwr4, joint_bounds};
use crate::tasks::task::{Resolved, RunPreset, RunView, Sizes, Task, TaskSetup};
use rand::{RngExt, SeedableRng};
use serde::{Deserialize, Serialize};
use std::collections::HashMap;
use std::sync::{Arc, Mutex, PoisonError};

/// Postures sampled to find the reachable grid points.
pub const REACH_SAMPLES: usize = 200_000;

/// How close a sampled flange position must come to a grid point for it to count as
/// reachable, metres.
pub const REACH_TOLERANCE: f64 = 0.03;

/// The demonstration: the upper arm 30° forward, the elbow bent by 90° and the wrist
/// straight, which puts the flange 0.54 m in front of the shoulder and 0.15 m above it.
pub const DEMONSTRATION_DEG: [f64; DOF] = [0.0, -30.0, 0.0, 90.0, 0.0, 0.0, 0.0];

/// The LWR as a plant: posture in, flange position out.
#[derive(Clone, Debug)]
pub struct LwrReach {
    robot: Lwr4,
    bounds: ActionBounds,
    /// A box around everything the flange can reach (0.8 m of the shoulder).
    reach_box: ActionBounds,
}

impl LwrReach {
    /// The robot with its shoulder at the origin and its joint ranges as the action bounds.
    pub fn new() -> LwrReach {
        LwrReach {
            robot: Lwr4::new(),
            bounds: joint_bounds(),
            reach_box: ActionBounds::new(vec![-0.8; 3], vec![0.8; 3])
                .expect("a constant box is valid"),
        }
    }

    /// The demonstration posture [`DEMONSTRATION_DEG`], radians.
    pub fn demonstration(&self) -> Vec<f64> {
        DEMONSTRATION_DEG.iter().map(|d| d.to_radians()).collect()
    }

    /// The grid points of spacing `spacing` (metres) in the region in front of the robot
    /// (x ≥ 0.2 m, |y| ≤ 0.5 m, −0.3 ≤ z ≤ 0.6 m) that the flange reaches (see the module's
    /// doc); a slow build stops once `monitor` asks. The robot is fixed, so each spacing's
    /// grid is built once a process and shared: the trials of a study would otherwise sample
    /// the same 200,000 postures each.
    pub fn test_set(&self, spacing: f64, monitor: &dyn Monitor) -> Result<TestSet> {
        // One slot per spacing, locked while it is built, so parallel trials wait for the
        // first one's grid instead of building their own.
        type Slot = Arc<Mutex<Option<TestSet>>>;
        static GRIDS: Mutex<Vec<(u64, Slot)>> = Mutex::new(Vec::new());
        let slot = {
            let mut grids = GRIDS.lock().unwrap_or_else(PoisonError::into_inner);
            match grids.iter().find(|(s, _)| *s == spacing.to_bits()) {
                Some((_, slot)) => slot.clone(),
                None => {
                    let slot = Arc::new(Mutex::new(None));
                    grids.push((spacing.to_bits(), slot.clone()));
                    slot
                }
            }
        };
        let mut grid = slot.lock().unwrap_or_else(PoisonError::into_inner);
        if let Some(set) = &*grid {
            return Ok(set.clone());
        }
        let set = self.build_test_set(spacing, monitor)?;
        *grid = Some(set.clone());
        Ok(set)
    }

    /// [`LwrReach::test_set`] without the cache.
    fn build_test_set(&self, spacing: f64, monitor: &dyn Monitor) -> Result<TestSet> {
        let cell = |p: [f64; 3]| p.map(|v| (v / REACH_TOLERANCE).floor() as i64);
        // The sampled flange positions by voxel of side REACH_TOLERANCE, so that the samples
        // within the tolerance of a point are in its voxel or the 26 around it.
        let mut reached: HashMap<[i64; 3], Vec<[f64; 3]>> = HashMap::new();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(0x1a7e);
        let (lo, hi) = (self.bounds.lower(), self.bounds.upper());
        let mut q = [0.0; DOF];
        for i in 0..REACH_SAMPLES {
            if i % 10_000 == 0 {
                monitor.check_stop("sampling the LWR's reachable space")?;
            }
            for (k, v) in q.iter_mut().enumerate() {
                *v = lo[k] + (hi[k] - lo[k]) * rng.random::<f64>();
            }
            let p = self.robot.frames_unchecked(&q)[DOF];
            reached.entry(cell(p)).or_default().push(p);
        }
        let axis = |a: f64, b: f64| -> Vec<f64> {
            let n = ((b - a) / spacing + 1e-9).floor() as usize;
            (0..=n).map(|i| a + spacing * i as f64).collect()
        };
        let mut targets = Vec::new();
        for &x in &axis(0.2, 0.8) {
            for &y in &axis(-0.5, 0.5) {
                for &z in &axis(-0.3, 0.6) {
                    let c = cell([x, y, z]);
                    let close = |p: &[f64; 3]| {
                        let d = [p[0] - x, p[1] - y, p[2] - z];
                        d[0] * d[0] + d[1] * d[1] + d[2] * d[2] <= REACH_TOLERANCE.powi(2)
                    };
                    let near = (-1..=1).any(|i| {
                        (-1..=1).any(|j| {
                            (-1..=1).any(|k| {
                                reached
                                    .get(&[c[0] + i, c[1] + j, c[2] + k])
                                    .is_some_and(|ps| ps.iter().any(close))
                            })
                        })
                    });
                    if near {
                        targets.push(vec![x, y, z]);
                    }
                }
            }
        }
        if targets.is_empty() {
            return Err(Error::Config(
                "lwr-reach: no grid point is reachable (setting `grid_spacing` too large?)".into(),
            ));
        }
        Ok(TestSet {
            name: format!("reach{}", targets.len()),
            targets,
            spacing,
            margin: 0.0,
            point_dim: None,
        })
    }
}

impl Default for LwrReach {
    fn default() -> Self {
        LwrReach::new()
    }
}

impl Plant for LwrReach {
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        Some(self)
    }
    fn action_dim(&self) -> usize {
        DOF
    }
    fn outcome_dim(&self) -> usize {
        3
    }
    fn action_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.bounds)
    }
    fn outcome_bounds(&self) -> Option<&ActionBounds> {
        Some(&self.reach_box)
    }
    fn rollout(&self, action: &[f64]) -> Rollout {
        match self.robot.frames(action) {
            Ok(frames) => Rollout::outcome(frames[DOF].to_vec()),
            // A posture of the wrong length or with NaN: an invalid rollout.
            Err(_) => Rollout::outcome(vec![f64::NAN; 3]),
        }
    }
}

/// The task `lwr-reach`.
pub struct LwrReachTask;

/// The settings of `lwr-reach`: the `[reach]` table.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LwrReachSettings {
    /// Spacing of the test grid, metres (0.1: about 200 targets).
    pub grid_spacing: f64,
}

impl Default for LwrReachSettings {
    fn default() -> Self {
        LwrReachSettings { grid_spacing: 0.1 }
    }
}

/// The settings as they stand in a file: `[reach]`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct LwrReachFile {
    /// The task's settings (`[reach]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub reach: Option<LwrReachSettings>,
}

impl Task for LwrReachTask {
    type Settings = LwrReachFile;

    fn name(&self) -> &'static str {
        "lwr-reach"
    }

    fn about(&self) -> &'static str {
        "Not in the paper: the 7-joint KUKA LWR reaching 3-D flange positions in front of it"
    }

    fn preset(&self) -> (RunPreset, LwrReachFile) {
        // Not the paper's: γ = 5 cm over a region of about 0.3 m³, σ_act = 0.1 rad per joint
        // (the flange then spreads by about 5 cm), R = 10 as in Sect. 4.2.
        let run = RunPreset {
            episodes: 2000,
            rollouts: 10,
            gamma: 0.05,
            sigma_act: Some(0.1),
            eval_every: 50,
            checkpoint_every: 500,
            ..RunPreset::default()
        };
        (
            run,
            LwrReachFile {
                reach: Some(LwrReachSettings::default()),
            },
        )
    }

    fn resolve(&self, s: &mut LwrReachFile, _run: &RunView) -> Result<Resolved> {
        let reach = s.reach.get_or_insert_with(LwrReachSettings::default);
        crate::error::check::in_range("reach.grid_spacing", reach.grid_spacing, 0.02, 0.5)?;
        Ok(Resolved::isotropic(0.1))
    }

    fn sizes(&self, _s: &LwrReachFile) -> Sizes {
        Sizes {
            action_dim: DOF,
            outcome_dim: 3,
            outcome_ball: Some((0.8, 3)),
        }
    }

    fn plant(&self, _s: &LwrReachFile) -> Result<Arc<dyn Plant>> {
        Ok(Arc::new(LwrReach::new()))
    }

    fn setup(&self, s: &LwrReachFile, monitor: &dyn Monitor) -> Result<TaskSetup> {
        let plant = LwrReach::new();
        let spacing = s.reach.as_ref().map_or(0.1, |r| r.grid_spacing);
        let set = plant.test_set(spacing, monitor)?;
        let demo = plant.demonstration();
        Ok(TaskSetup::new(Arc::new(plant), demo, vec![set]))
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::Unwatched;

    #[test]
    fn the_test_grid_is_reachable_and_in_front() {
        let plant = LwrReach::new();
        let set = plant.test_set(0.1, &Unwatched).unwrap();
        assert!(set.targets.len() > 50, "{} targets", set.targets.len());
        for t in &set.targets {
            let r = (t[0] * t[0] + t[1] * t[1] + t[2] * t[2]).sqrt();
            // The LWR's elbow bends by at most 120°, so the flange stays 0.39-0.79 m from the
            // shoulder; the grid test allows for its tolerance.
            assert!(r > 0.36 && r < 0.82 && t[0] >= 0.2, "{t:?} at {r}");
        }
        let demo = plant.rollout(&plant.demonstration()).outcome;
        eprintln!("demo {demo:?}, {} targets", set.targets.len());
        assert!(
            demo[0] > 0.3 && demo.iter().all(|v| v.is_finite()),
            "{demo:?}"
        );
    }
}
