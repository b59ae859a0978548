//! Bin picking as a registered [`Task`] (`bin-picking`, Sect. 5.3): its settings (`[bin]`)
//! and the run it sets up.

use super::{BinPicking, kuka};
use crate::core::{Check, Feasible, GaussianNoise, Monitor, Plant, SoftmaxNorm};
use crate::dmp::DmpParams;
use crate::error::{Error, Result};
use crate::evaluation::RolloutMetric;
use crate::tasks::task::{PostureReport, Resolved, RunPreset, RunView, Sizes, Task, TaskSetup};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Settings of the bin-picking task (`[bin]`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct BinSettings {
    /// α of the path-length softmax over the joint-space path of each rollout; 0 switches it off.
    pub path_alpha: f64,
    /// Normalisation of that softmax: "max" (best rollout gets 1) or "sum".
    pub path_norm: SoftmaxNorm,
    /// Exploration noise of each shape weight relative to std(ω) of the demonstration.
    pub weight_noise: f64,
    /// Exploration noise of each goal joint, radians.
    pub goal_noise: f64,
    /// Scale the learner's inputs to the bin ((x − centre) / 0.15 m), docs/design.md §2; false
    /// feeds raw metres.
    pub scale_inputs: bool,
}

impl Default for BinSettings {
    fn default() -> Self {
        use super::{GOAL_NOISE, WEIGHT_NOISE};
        BinSettings {
            path_alpha: 1.0,
            path_norm: SoftmaxNorm::Max,
            weight_noise: WEIGHT_NOISE,
            goal_noise: GOAL_NOISE,
            scale_inputs: true,
        }
    }
}

impl Check for BinSettings {
    /// Checks the noise and criterion levels, each under its name in the file.
    fn check_ref(&self) -> Result<()> {
        for (name, v) in [
            ("bin.path_alpha", self.path_alpha),
            ("bin.weight_noise", self.weight_noise),
            ("bin.goal_noise", self.goal_noise),
        ] {
            crate::error::check::level(name, v)?;
        }
        Ok(())
    }
}

/// The bin-picking task of the paper: its cell, robot, demonstration and DMP (G = 10).
pub fn bin_task() -> Result<BinPicking> {
    BinPicking::paper(&DmpParams::default())
}

/// Sect. 5.3: a 7-joint KUKA LWR picking from a bin without collisions.
pub struct BinPickingTask;

/// The settings of `bin-picking`: the `[bin]` table.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct BinPickingSettings {
    /// The criteria and noise (`[bin]`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub bin: Option<BinSettings>,
}

impl Task for BinPickingTask {
    type Settings = BinPickingSettings;

    fn name(&self) -> &'static str {
        "bin-picking"
    }

    fn about(&self) -> &'static str {
        "Sect. 5.3: a 7-joint KUKA LWR picking from a bin without collisions"
    }

    fn preset(&self) -> (RunPreset, BinPickingSettings) {
        // Sect. 5.3.2: R = 10, γ = 0.02 m, 5000 episodes (Fig. 14); the diagonal noise is in
        // `[bin]`. Rollouts are costly (130 collision checks), so they run in parallel.
        let run = RunPreset {
            episodes: 5000,
            rollouts: 10,
            gamma: 0.02,
            eval_every: 100,
            checkpoint_every: 500,
            parallel: true,
            ..RunPreset::default()
        };
        (
            run,
            BinPickingSettings {
                bin: Some(BinSettings::default()),
            },
        )
    }

    fn resolve(&self, s: &mut BinPickingSettings, run: &RunView) -> Result<Resolved> {
        if run.sigma_act.is_some() {
            return Err(Error::Config(
                "setting `sigma_act` does not apply to bin-picking, whose noise is diagonal: set \
                 `[bin] weight_noise` (× std(ω)) and `goal_noise` (rad)"
                    .into(),
            ));
        }
        let bin = s.bin.get_or_insert_with(BinSettings::default);
        bin.check_ref()?;
        Ok(Resolved {
            sigma_act: None,
            target_box: if bin.scale_inputs {
                Some(bin_task()?.target_box())
            } else {
                None
            },
            outcome_points: 1,
        })
    }

    fn sizes(&self, _s: &BinPickingSettings) -> Sizes {
        // The actions are DMP weights and a goal (77 numbers, about 100); the tool point lies
        // within shoulder-to-flange plus tool of the shoulder (0.9 m).
        Sizes {
            action_dim: 100,
            outcome_dim: 3,
            outcome_ball: Some((1.0, 3)),
        }
    }

    fn plant(&self, _s: &BinPickingSettings) -> Result<Arc<dyn Plant>> {
        Ok(Arc::new(bin_task()?))
    }

    fn setup(&self, s: &BinPickingSettings, _monitor: &dyn Monitor) -> Result<TaskSetup> {
        let bin = s.bin.clone().unwrap_or_default();
        let task = bin_task()?;
        let mut criteria: Vec<Arc<dyn crate::core::Criterion>> =
            vec![Arc::new(task.region_criterion())];
        if bin.path_alpha > 0.0 {
            criteria.push(Arc::new(
                task.path_length_criterion(bin.path_alpha, bin.path_norm)?,
            ));
        }
        criteria.push(Arc::new(Feasible));
        let noise =
            GaussianNoise::diagonal(task.paper_noise_with(bin.weight_noise, bin.goal_noise))?;
        let baseline = Arc::new(task.baseline());
        let y_ini = task.initial_action();
        let sets = vec![task.test_set()];
        let mut setup = TaskSetup::new(Arc::new(task), y_ini, sets);
        setup.criteria = criteria;
        setup.rollout_metrics.push(RolloutMetric::collision_free());
        setup.noise = Some(noise);
        setup.baseline = Some(baseline);
        Ok(setup)
    }

    fn posture(&self, _s: &BinPickingSettings, q: &[f64]) -> Option<Result<PostureReport>> {
        Some(posture(q))
    }

    fn scene_mjcf(&self, _s: &BinPickingSettings) -> Option<Result<String>> {
        Some(bin_task().map(|t| super::mjcf::mjcf(&t)))
    }
}

/// The answer to `query --posture` (bin picking).
#[derive(Clone, Debug, Serialize)]
pub struct PostureAnswer {
    /// The joint angles, radians.
    pub posture: Vec<f64>,
    /// The tool point there, metres.
    pub tool_point: Vec<f64>,
    /// Smallest distance of the robot's capsules to the cell (negative: penetration), metres.
    pub clearance: f64,
    /// Whether the posture is free of collisions.
    pub collision_free: bool,
    /// Whether the tool point lies inside the bin.
    pub in_bin: bool,
}

/// Where the robot's tool is at posture `q` (7 joint angles, radians), and whether it collides.
/// A joint vector of the wrong length, non-finite or outside the joint ranges is an error.
pub fn posture_answer(q: &[f64]) -> Result<PostureAnswer> {
    kuka::check_posture(q)?;
    let task = bin_task()?;
    let frames = task.robot().frames(q)?;
    let tool = frames[frames.len() - 1];
    Ok(PostureAnswer {
        posture: q.to_vec(),
        tool_point: tool.to_vec(),
        clearance: task.cell().clearance(&frames),
        collision_free: !task.cell().collides(&frames),
        in_bin: task.cell().in_bin(tool),
    })
}

fn posture(q: &[f64]) -> Result<PostureReport> {
    let a = posture_answer(q)?;
    let fmt = |v: &[f64]| {
        v.iter()
            .map(|x| format!("{x:.4}"))
            .collect::<Vec<_>>()
            .join(", ")
    };
    let text = format!(
        "posture    ({})\ntool point ({}){}\nclearance  {:.4} m: {}\n",
        fmt(&a.posture),
        fmt(&a.tool_point),
        if a.in_bin { "  inside the bin" } else { "" },
        a.clearance,
        if a.collision_free {
            "collision-free"
        } else {
            "COLLIDES with the cell"
        }
    );
    let value = serde_json::to_value(&a).map_err(|e| Error::Config(e.to_string()))?;
    Ok(PostureReport { value, text })
}
