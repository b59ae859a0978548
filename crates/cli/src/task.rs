//! Builds the plant, the demonstration and the test sets of an experiment from its settings.

use crate::config::{Config, Experiment, HeightStart, ViaSettings};
use anyhow::{Result, anyhow, bail};
use skill_babbling::core::{Criterion, Direction, Feasible, InverseModel, Plant};
use skill_babbling::dmp::DmpParams;
use skill_babbling::evaluation::RolloutMetric;
use skill_babbling::evaluation::TestSet;
use skill_babbling::evaluation::coverage::WorkspaceCoverage;
use skill_babbling::tasks::bin_picking::BinPicking;
use skill_babbling::tasks::bin_picking::kuka::DOF;
use skill_babbling::tasks::lasa;
use skill_babbling::tasks::planar_arm::{ArmHeight, PlanarArm, height_targets, paper_workspace};
use skill_babbling::tasks::via_points::ViaPointTask;
use skill_babbling::tasks::via_points::{Shape, builtin_demo};

/// Everything task-specific that a run needs.
pub struct Task {
    /// The forward model.
    pub plant: Box<dyn Plant + Send>,
    /// The demonstration `y_ini`.
    pub y_ini: Vec<f64>,
    /// Test sets for the reaching error, the primary one first.
    pub test_sets: Vec<TestSet>,
    /// A dense sample of the true workspace, for the workspace model's coverage (2-D tasks).
    pub workspace_sample: Option<WorkspaceCoverage>,
    /// Weighting criteria besides the efficiency criterion.
    pub criteria: Vec<Box<dyn Criterion>>,
    /// Figures of merit of each test rollout, reported with the errors.
    pub rollout_metrics: Vec<RolloutMetric>,
    /// A diagonal exploration noise, one σ per action dimension (else σ_act, isotropic).
    pub noise: Option<Vec<f64>>,
    /// A fixed model to evaluate once beside the learned one (bin picking: the IK baseline).
    pub baseline: Option<Box<dyn InverseModel>>,
}

impl Task {
    /// The task of a resolved config.
    pub fn new(config: &Config) -> Result<Task> {
        let mut task = Task::of_experiment(config)?;
        if config.direction {
            task.criteria.push(Box::new(Direction));
        }
        Ok(task)
    }

    /// The experiment's own plant, test sets and criteria.
    fn of_experiment(config: &Config) -> Result<Task> {
        Ok(match config.experiment {
            Experiment::PlanarArm => {
                let arm = PlanarArm::paper(config.dof.unwrap_or(10))?;
                let ws = paper_workspace(&arm)?;
                Task {
                    y_ini: arm.home_posture(),
                    test_sets: ws.test_sets,
                    workspace_sample: Some(WorkspaceCoverage::from_points(ws.points)?),
                    plant: Box::new(arm),
                    criteria: Vec::new(),
                    rollout_metrics: Vec::new(),
                    noise: None,
                    baseline: None,
                }
            }
            Experiment::ArmHeight => {
                let task = ArmHeight::new();
                Task {
                    y_ini: match config.start.unwrap_or(HeightStart::ElbowUp) {
                        HeightStart::ElbowUp => task.elbow_up_start(),
                        HeightStart::NearSingular => task.near_singular_start(),
                    },
                    test_sets: vec![height_targets()],
                    workspace_sample: None,
                    plant: Box::new(task),
                    criteria: Vec::new(),
                    rollout_metrics: Vec::new(),
                    noise: None,
                    baseline: None,
                }
            }
            Experiment::ViaPoints => {
                let via = config.via.clone().unwrap_or_default();
                let task = via_task(&via)?;
                let mut criteria: Vec<Box<dyn Criterion>> = Vec::new();
                if via.jerk_alpha > 0.0 {
                    criteria.push(Box::new(
                        task.jerk_criterion(via.jerk_alpha, via.jerk_norm)?,
                    ));
                }
                criteria.push(Box::new(task.region_criterion(via.region_radius)?));
                let jerk = task.rollout_jerk();
                let demo_jerk = task.demo_jerk();
                Task {
                    y_ini: task.initial_action(),
                    test_sets: vec![task.test_set()],
                    workspace_sample: None,
                    criteria,
                    // The jerk of each test motion relative to the demonstration's.
                    rollout_metrics: vec![RolloutMetric::new("relative_jerk", move |r| {
                        jerk(r) / demo_jerk
                    })],
                    noise: None,
                    baseline: None,
                    plant: Box::new(task),
                }
            }
            Experiment::BinPicking => {
                let bin = config.bin.clone().unwrap_or_default();
                let task = bin_task()?;
                let mut criteria: Vec<Box<dyn Criterion>> = vec![Box::new(task.region_criterion())];
                if bin.path_alpha > 0.0 {
                    criteria.push(Box::new(
                        task.path_length_criterion(bin.path_alpha, bin.path_norm)?,
                    ));
                }
                criteria.push(Box::new(Feasible));
                let n = task.dmp().n_parameters(false);
                let mut noise = vec![bin.weight_noise * task.dmp().std_of_weights(); n];
                noise.extend([bin.goal_noise; DOF]);
                Task {
                    y_ini: task.initial_action(),
                    test_sets: vec![task.test_set()],
                    workspace_sample: None,
                    criteria,
                    rollout_metrics: vec![RolloutMetric::collision_free()],
                    noise: Some(noise),
                    baseline: Some(Box::new(task.baseline())),
                    plant: Box::new(task),
                }
            }
        })
    }

    /// Just the plant (for queries: building the test sets is not needed).
    pub fn plant(config: &Config) -> Result<Box<dyn Plant + Send>> {
        Ok(match config.experiment {
            Experiment::PlanarArm => Box::new(PlanarArm::paper(config.dof.unwrap_or(10))?),
            Experiment::ArmHeight => Box::new(ArmHeight::new()),
            Experiment::ViaPoints => Box::new(via_task(&config.via.clone().unwrap_or_default())?),
            Experiment::BinPicking => Box::new(bin_task()?),
        })
    }
}

/// The bin-picking task of the paper: its cell, robot, demonstration and DMP (G = 10).
pub fn bin_task() -> Result<BinPicking> {
    Ok(BinPicking::paper(&DmpParams::default())?)
}

/// Built-in shape names and the LASA shapes of the paper, with their numbers of via points.
const VIA_COUNTS: [(&str, usize); 6] = [
    ("arc", 1),
    ("s", 2),
    ("m", 3),
    ("Angle", 1),
    ("Sshape", 2),
    ("WShape", 3),
];

/// The via-point task of `via`: a built-in or LASA demonstration, its DMP and via points.
pub fn via_task(via: &ViaSettings) -> Result<ViaPointTask> {
    let (demo, name, smoothing) = match &via.lasa_shape {
        Some(shape) => {
            let Some(dir) = &via.lasa_dir else {
                bail!(
                    "setting `via.lasa_shape` needs `via.lasa_dir`, the folder of the LASA files (scripts/fetch-lasa.sh DIR)"
                );
            };
            let data = lasa::load(dir, shape)?;
            let demo = lasa::preprocess(data.demo(via.demo)?, via.samples, via.mirror)?;
            (demo, shape.clone(), via.smoothing.unwrap_or(5))
        }
        None => {
            let shape: Shape = via.shape.parse()?;
            if via.samples != 150 {
                bail!(
                    "setting `via.samples` = {}: the built-in demonstrations have 150 samples",
                    via.samples
                );
            }
            let demo = builtin_demo(shape);
            (
                if via.mirror {
                    demo.into_iter().map(|p| vec![p[0], -p[1]]).collect()
                } else {
                    demo
                },
                via.shape.clone(),
                via.smoothing.unwrap_or(0),
            )
        }
    };
    let count = match via.count {
        Some(c) => c,
        None => VIA_COUNTS.iter().find(|(n, _)| *n == name).map(|c| c.1).ok_or_else(|| {
            anyhow!("set `via.count`, the number of via points of `{name}` (known: arc/Angle 1, s/Sshape 2, m/WShape 3)")
        })?,
    };
    Ok(ViaPointTask::new(
        demo,
        count,
        smoothing,
        &DmpParams::default(),
    )?)
}
