//! The planar-arm tasks as registered [`Task`]s: `planar-arm` (Sect. 4.2) and `arm-height`
//! (Sect. 4.1).

use super::{
    ArmHeight, NoisyArm, PlanarArm, TestSet, height_targets, paper_sigma_act, paper_workspace,
};
use crate::core::{Monitor, Plant};
use crate::error::{Error, Result};
use crate::evaluation::coverage::WorkspaceCoverage;
use crate::tasks::task::{
    FlagKind, Resolved, RunPreset, RunView, Sizes, SuiteTask, Task, TaskFlag, TaskSetup,
};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// The largest arm this tool builds; far beyond the paper's 50 joints.
pub const MAX_DOF: usize = 1000;

/// Sect. 4.2: an N-joint planar arm reaching 2-D end-effector positions.
pub struct PlanarArmTask;

/// The numbers of joints of the benchmark suite's arms (1 m long in total each).
pub const SUITE_DOFS: [usize; 5] = [2, 7, 20, 50, 100];
/// The outcome noise of the suite's noisy arms, metres.
pub const SUITE_NOISE: f64 = 0.02;
/// Calibration probes per prototype on the noisy arms. Each probe's error carries 2 cm of
/// noise against skill errors that differ by millimetres between targets; ranking them needs
/// about (σ/δ)² probes in a neighbourhood. With the default 3, Spearman's ρ on the noisy 7-
/// and 20-joint arms was 0.26-0.54; with 30, 0.7-0.8 (docs/benchmark.md).
pub const SUITE_NOISE_PROBES: usize = 30;

/// The benchmark suite's arm of `dof` joints with `ranges`, `noise` (m) and `targets`.
fn suite_arm(dof: usize, ranges: JointRanges, noise: f64, targets: ArmTargets) -> SuiteTask {
    let mut settings = toml::Table::new();
    settings.insert("dof".into(), toml::Value::Integer(dof as i64));
    if ranges != JointRanges::Paper {
        settings.insert("ranges".into(), toml::Value::String(ranges.name().into()));
    }
    if noise > 0.0 {
        settings.insert("outcome_noise".into(), toml::Value::Float(noise));
    }
    if targets != ArmTargets::Around {
        settings.insert("targets".into(), toml::Value::String(targets.name().into()));
    }
    SuiteTask {
        id: format!(
            "arm{dof}-{}-{}-{}",
            ranges.name(),
            if noise > 0.0 {
                format!("noise{}cm", (noise * 100.0).round())
            } else {
                "clean".into()
            },
            targets.name()
        ),
        settings,
        probes: (noise > 0.0).then_some(SUITE_NOISE_PROBES),
    }
}

/// The joint ranges of a planar arm.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum JointRanges {
    /// The paper's (Sect. 4.2): joint 1 in [−0.3π, 0.3π], the others in [0, 2π/(N−1)].
    #[default]
    Paper,
    /// Every joint in [−π/2, π/2]: the arm reaches all around its base.
    Symmetric,
}

impl JointRanges {
    /// The name in settings files: `paper` or `symmetric`.
    pub fn name(self) -> &'static str {
        match self {
            JointRanges::Paper => "paper",
            JointRanges::Symmetric => "symmetric",
        }
    }
}

impl ArmTargets {
    /// The name in settings files: `around` or `front`.
    pub fn name(self) -> &'static str {
        match self {
            ArmTargets::Around => "around",
            ArmTargets::Front => "front",
        }
    }
}

/// Which of the reachable set's test targets are measured.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum ArmTargets {
    /// All of them (the paper's two 76-target grids, docs/design.md §3).
    #[default]
    Around,
    /// Those in front of the base (x > 0), the side the demonstration points to.
    Front,
}

/// The settings of `planar-arm`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PlanarArmSettings {
    /// Number of joints N (the paper's arm: 10).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub dof: Option<usize>,
    /// The joint ranges: `"paper"` (the default) or `"symmetric"` (±90° each).
    #[serde(default, skip_serializing_if = "is_default")]
    pub ranges: JointRanges,
    /// Standard deviation of Gaussian noise on each babbled outcome coordinate, metres (in
    /// [0, 1]; 0). The evaluation runs the noise-free arm.
    #[serde(default, skip_serializing_if = "is_default")]
    pub outcome_noise: f64,
    /// The test targets: `"around"` (all, the default) or `"front"` (x > 0).
    #[serde(default, skip_serializing_if = "is_default")]
    pub targets: ArmTargets,
}

fn is_default<T: Default + PartialEq>(value: &T) -> bool {
    *value == T::default()
}

impl PlanarArmSettings {
    /// The noise-free arm of these settings.
    pub fn arm(&self) -> Result<PlanarArm> {
        PlanarArm::with_ranges(self.dof(), self.ranges)
    }
}

impl PlanarArmSettings {
    /// N, as resolved (10 unless set).
    pub fn dof(&self) -> usize {
        self.dof.unwrap_or(10)
    }
}

impl Task for PlanarArmTask {
    type Settings = PlanarArmSettings;

    fn name(&self) -> &'static str {
        "planar-arm"
    }

    fn about(&self) -> &'static str {
        "Sect. 4.2: an N-joint planar arm reaching 2-D end-effector positions"
    }

    fn preset(&self) -> (RunPreset, PlanarArmSettings) {
        // Sect. 4.2: a 10-joint arm, 1000 episodes, R = 10, γ = 0.1 m.
        (
            RunPreset::default(),
            PlanarArmSettings {
                dof: Some(10),
                ..PlanarArmSettings::default()
            },
        )
    }

    fn resolve(&self, s: &mut PlanarArmSettings, _run: &RunView) -> Result<Resolved> {
        let dof = s.dof();
        if !(2..=MAX_DOF).contains(&dof) {
            return Err(Error::setting(
                "dof",
                dof,
                format!(
                    "an integer in [2, {MAX_DOF}] (one joint reaches only an arc, with no test \
                     target inside it)"
                ),
            ));
        }
        s.dof = Some(dof);
        crate::error::check::in_range("outcome_noise", s.outcome_noise, 0.0, 1.0)?;
        // σ_act = 0.2·√(10/N) rad (docs/design.md §3; the paper refers to Rolf et al. 2011).
        Ok(Resolved::isotropic(paper_sigma_act(dof)))
    }

    fn sizes(&self, s: &PlanarArmSettings) -> Sizes {
        Sizes {
            action_dim: s.dof(),
            outcome_dim: 2,
            outcome_ball: Some((1.0, 2)),
        }
    }

    fn plant(&self, s: &PlanarArmSettings) -> Result<Arc<dyn Plant>> {
        Ok(Arc::new(s.arm()?))
    }

    fn setup(&self, s: &PlanarArmSettings, monitor: &dyn Monitor) -> Result<TaskSetup> {
        let arm = s.arm()?;
        let ws = paper_workspace(&arm, monitor)?;
        let home = arm.demonstration(s.ranges);
        let test_sets = match s.targets {
            ArmTargets::Around => ws.test_sets,
            ArmTargets::Front => ws
                .test_sets
                .into_iter()
                .map(|t| TestSet {
                    targets: t.targets.into_iter().filter(|x| x[0] > 0.0).collect(),
                    name: format!("{}-front", t.name),
                    ..t
                })
                .collect(),
        };
        let noisy = s.outcome_noise > 0.0;
        let plant: Arc<dyn Plant> = if noisy {
            Arc::new(NoisyArm::new(arm.clone(), s.outcome_noise)?)
        } else {
            Arc::new(arm.clone())
        };
        let mut setup = TaskSetup::new(plant, home, test_sets);
        if noisy {
            setup.evaluation_plant = Some(Arc::new(arm));
        }
        setup.workspace_sample = Some(WorkspaceCoverage::from_points(ws.points)?);
        Ok(setup)
    }

    /// The suite's arms: every number of joints of [`SUITE_DOFS`], each with both joint
    /// ranges, without and with [`SUITE_NOISE`], with targets all around and in front; and the
    /// paper's 10-joint arm. Quick: a 7-joint arm of the paper and a noisy symmetric one.
    fn suite(&self, quick: bool) -> Vec<SuiteTask> {
        use ArmTargets::{Around, Front};
        use JointRanges::{Paper, Symmetric};
        if quick {
            return vec![
                suite_arm(7, Paper, 0.0, Around),
                suite_arm(7, Symmetric, SUITE_NOISE, Front),
            ];
        }
        let mut out = vec![SuiteTask::preset("arm10-paper")];
        for dof in SUITE_DOFS {
            for ranges in [Paper, Symmetric] {
                for noise in [0.0, SUITE_NOISE] {
                    for targets in [Around, Front] {
                        out.push(suite_arm(dof, ranges, noise, targets));
                    }
                }
            }
        }
        out
    }

    fn label(&self, s: &PlanarArmSettings) -> String {
        let mut label = format!("-dof{}", s.dof());
        if s.ranges == JointRanges::Symmetric {
            label.push_str("-symmetric");
        }
        if s.outcome_noise > 0.0 {
            label.push_str(&format!("-noise{}mm", (s.outcome_noise * 1000.0).round()));
        }
        if s.targets == ArmTargets::Front {
            label.push_str("-front");
        }
        label
    }

    fn flags(&self) -> Vec<TaskFlag> {
        vec![TaskFlag {
            flag: "dof",
            setting: "dof",
            kind: FlagKind::Integer,
            help: "Number of joints (planar-arm)",
            clears: &[],
        }]
    }
}

/// Where the 2-joint height task starts (Figs. 3 and 4).
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum HeightStart {
    /// `y_ini = (π/4, −π/2)`, Fig. 3.
    ElbowUp,
    /// Close to the stretched-elbow singularity, Fig. 4.
    NearSingular,
}

/// Sect. 4.1: a 2-joint arm controlling only the end-effector height.
pub struct ArmHeightTask;

/// The settings of `arm-height`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ArmHeightSettings {
    /// The start posture (Fig. 3: elbow up; Fig. 4: near the singularity).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub start: Option<HeightStart>,
}

impl Task for ArmHeightTask {
    type Settings = ArmHeightSettings;

    fn name(&self) -> &'static str {
        "arm-height"
    }

    fn about(&self) -> &'static str {
        "Sect. 4.1: a 2-joint arm controlling only the end-effector height"
    }

    fn preset(&self) -> (RunPreset, ArmHeightSettings) {
        // Sect. 4.1: R = 100, γ = 0.2, σ_act = 15° = 0.26 rad, 17 episodes shown in Fig. 3 (the
        // run goes to 20); the snapshots are the episodes that Figs. 3/4 draw.
        let run = RunPreset {
            episodes: 20,
            rollouts: 100,
            gamma: 0.2,
            sigma_act: Some(0.26),
            eval_every: 1,
            checkpoint_every: 10,
            snapshots: vec![2, 3, 17, 20],
            // Not in the paper's (3)-(4); see docs/design.md §1 item 11: without it, rollouts
            // past the singular postures at ±1 m pull the model across branches.
            direction: true,
            ..RunPreset::default()
        };
        (
            run,
            ArmHeightSettings {
                start: Some(HeightStart::ElbowUp),
            },
        )
    }

    fn resolve(&self, s: &mut ArmHeightSettings, _run: &RunView) -> Result<Resolved> {
        s.start.get_or_insert(HeightStart::ElbowUp);
        Ok(Resolved::isotropic(0.26))
    }

    fn sizes(&self, _s: &ArmHeightSettings) -> Sizes {
        Sizes {
            action_dim: 2,
            outcome_dim: 1,
            outcome_ball: Some((1.0, 1)),
        }
    }

    fn plant(&self, _s: &ArmHeightSettings) -> Result<Arc<dyn Plant>> {
        Ok(Arc::new(ArmHeight::new()))
    }

    fn setup(&self, s: &ArmHeightSettings, _monitor: &dyn Monitor) -> Result<TaskSetup> {
        let task = ArmHeight::new();
        let start = match s.start.unwrap_or(HeightStart::ElbowUp) {
            HeightStart::ElbowUp => task.elbow_up_start(),
            HeightStart::NearSingular => task.near_singular_start(),
        };
        Ok(TaskSetup::new(
            Arc::new(task),
            start,
            vec![height_targets()],
        ))
    }
}
