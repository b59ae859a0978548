//! Evaluation of a run on fixed test sets every k episodes, as an [`Observer`].
//!
//! It only queries the model and executes actions on the plant: it never trains the model and
//! never touches the run's random stream, so evaluating does not change the run.

use super::coverage::WorkspaceCoverage;
#[cfg(feature = "coverage")]
use super::coverage::reach_coverage;
use super::metrics::{ErrorStats, error_stats, execute, outcome_error};
use crate::core::Rollout;
use crate::core::{
    Control, EpisodeReport, InverseModel, Observer, Plant, SeedSelection, SkillBabbler,
    WorkspaceModel,
};
use crate::error::{Result, check};
use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::sync::Arc;

/// A fixed set of test targets for the reaching error (8), with how it was made.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct TestSet {
    /// The targets, each of the task's outcome dimension.
    pub targets: Vec<Vec<f64>>,
    /// Distance between neighbouring targets (the grid spacing).
    pub spacing: f64,
    /// How far inside the reachable set every target lies (0 where it does not apply).
    pub margin: f64,
    /// Short name for tables and file names, e.g. "margin5cm".
    pub name: String,
    /// Targets that concatenate points of this dimension (via points) have as error the mean
    /// distance per point (16); `None`: the distance of the whole vectors (8).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub point_dim: Option<usize>,
}

/// A target counts as reached for the coverage of a test set below this error (10 cm, Sect. 4.2.1).
pub const REACHED: f64 = 0.10;
/// Alpha radius of the coverage's alpha shapes, relative to the test grid's spacing (SPEC 3).
pub const ALPHA_PER_SPACING: f64 = 0.9;

/// The reaching-error statistics (8) of every test set at one episode, with the coverages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Episodes run when evaluated (0: the initial model).
    pub episode: u64,
    /// Statistics per test set, in the order of the evaluator's sets.
    pub sets: Vec<SetEvaluation>,
    /// Share of the true workspace within γ of a prototype (Sect. 4.3), where measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub workspace_coverage: Option<f64>,
}

impl Evaluation {
    /// Every figure of this evaluation as `(name, value)`, e.g. `("margin5cm.median", 0.02)`:
    /// the flat form that trial statistics and tables use.
    pub fn metrics(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        for s in &self.sets {
            let e = &s.error;
            for (stat, v) in [
                ("mean", e.mean),
                ("median", e.median),
                ("p25", e.p25),
                ("p75", e.p75),
                ("max", e.max),
            ] {
                out.push((format!("{}.{stat}", s.name), v));
            }
            if let Some(c) = s.coverage {
                out.push((format!("{}.coverage", s.name), c));
            }
            for (m, v) in &s.rollout_metrics {
                out.push((format!("{}.{m}", s.name), *v));
            }
        }
        if let Some(c) = self.workspace_coverage {
            out.push(("workspace_coverage".into(), c));
        }
        out
    }
}

/// Reaching errors on one test set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetEvaluation {
    /// The test set's name.
    pub name: String,
    /// Error statistics in task-space units (metres for the arms).
    pub error: ErrorStats,
    /// Mean over the targets of each of the evaluator's rollout metrics, by name (e.g. the
    /// relative jerk, or the share of collision-free motions).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub rollout_metrics: BTreeMap<String, f64>,
    /// Coverage C of Sect. 4.2.1: alpha-shape area of the targets reached with an error below
    /// [`REACHED`] over that of all targets (2-D test grids only, and only with the `coverage`
    /// feature).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<f64>,
}

/// Evaluates the model on test sets at episode 0 and every `every` episodes.
#[derive(Clone, Debug)]
pub struct Evaluator {
    sets: Vec<TestSet>,
    every: u64,
    history: Vec<Evaluation>,
    workspace: Option<(WorkspaceCoverage, f64)>,
    rollout_metrics: Vec<RolloutMetric>,
}

/// A named figure of merit of one test rollout (e.g. its jerk relative to the demonstration's,
/// or 1 for a collision-free motion and 0 otherwise); evaluations report its mean over a set.
#[derive(Clone)]
pub struct RolloutMetric {
    name: String,
    metric: Arc<dyn Fn(&Rollout) -> f64 + Send + Sync>,
}

impl RolloutMetric {
    /// The metric `metric`, reported as `name`.
    pub fn new(
        name: impl Into<String>,
        metric: impl Fn(&Rollout) -> f64 + Send + Sync + 'static,
    ) -> Self {
        RolloutMetric {
            name: name.into(),
            metric: Arc::new(metric),
        }
    }

    /// The share of feasible motions ([`Rollout::feasible`]), reported as `collision_free`.
    pub fn collision_free() -> Self {
        RolloutMetric::new("collision_free", |r| if r.feasible { 1.0 } else { 0.0 })
    }

    /// The name it is reported under.
    pub fn name(&self) -> &str {
        &self.name
    }

    /// The metric of one rollout.
    pub fn of(&self, rollout: &Rollout) -> f64 {
        (self.metric)(rollout)
    }
}

impl std::fmt::Debug for RolloutMetric {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        write!(f, "RolloutMetric({})", self.name)
    }
}

impl Evaluator {
    /// An evaluator of `sets` every `every` (≥ 1) episodes; each set needs at least one target.
    pub fn new(sets: Vec<TestSet>, every: u64) -> Result<Self> {
        check::at_least("eval_every", every as usize, 1)?;
        for s in &sets {
            check::at_least(&format!("test set `{}` size", s.name), s.targets.len(), 1)?;
        }
        Ok(Evaluator {
            sets,
            every,
            history: Vec::new(),
            workspace: None,
            rollout_metrics: Vec::new(),
        })
    }

    /// Also reports, per test set, the mean of `metric` over the targets' rollouts (any number
    /// of metrics, each under its name).
    pub fn with_rollout_metric(mut self, metric: RolloutMetric) -> Self {
        self.rollout_metrics.push(metric);
        self
    }

    /// Also measures the share of the true workspace (sampled by `coverage`) that lies within
    /// `gamma` of a prototype.
    pub fn with_workspace_coverage(mut self, coverage: WorkspaceCoverage, gamma: f64) -> Self {
        self.workspace = Some((coverage, gamma));
        self
    }

    /// Evaluates `model` on every set now, and the workspace model's coverage if one is given.
    pub fn evaluate<P: Plant + ?Sized, G: InverseModel + ?Sized>(
        &self,
        plant: &P,
        model: &G,
        workspace: Option<&dyn WorkspaceModel>,
        episode: u64,
    ) -> Evaluation {
        let sets = self
            .sets
            .iter()
            .map(|s| {
                let mut action = vec![0.0; model.output_dim()];
                let mut metric_sums = vec![0.0; self.rollout_metrics.len()];
                let errors: Vec<f64> = s
                    .targets
                    .iter()
                    .map(|x| {
                        let rollout = execute(plant, model, x, &mut action);
                        for (sum, m) in metric_sums.iter_mut().zip(&self.rollout_metrics) {
                            *sum += m.of(&rollout);
                        }
                        outcome_error(&rollout.outcome, x, s.point_dim)
                    })
                    .collect();
                #[cfg(feature = "coverage")]
                let two_d = s.targets.iter().all(|t| t.len() == 2)
                    && s.spacing > 0.0
                    && s.point_dim.is_none();
                #[cfg(feature = "coverage")]
                let alpha = ALPHA_PER_SPACING * s.spacing;
                SetEvaluation {
                    name: s.name.clone(),
                    // Sets are non-empty (checked in `new`), so statistics exist.
                    error: error_stats(&errors).expect("non-empty test set"),
                    // A grid whose alpha shape has no area has no coverage to report.
                    rollout_metrics: self
                        .rollout_metrics
                        .iter()
                        .zip(&metric_sums)
                        .map(|(m, sum)| (m.name.clone(), sum / s.targets.len() as f64))
                        .collect(),
                    #[cfg(feature = "coverage")]
                    coverage: two_d
                        .then(|| reach_coverage(&s.targets, &errors, REACHED, alpha).ok())
                        .flatten(),
                    // Without the alpha shapes of the `coverage` feature, no coverage.
                    #[cfg(not(feature = "coverage"))]
                    coverage: None,
                }
            })
            .collect();
        let workspace_coverage = match (&self.workspace, workspace) {
            (Some((cov, gamma)), Some(ws)) => cov.share_of_model(ws, *gamma).ok(),
            _ => None,
        };
        Evaluation {
            episode,
            sets,
            workspace_coverage,
        }
    }

    /// Whether episode `episode` is an evaluation point.
    pub fn is_due(&self, episode: u64) -> bool {
        episode % self.every == 0
    }

    /// All evaluations so far, oldest first.
    pub fn history(&self) -> &[Evaluation] {
        &self.history
    }

    /// The most recent evaluation.
    pub fn latest(&self) -> Option<&Evaluation> {
        self.history.last()
    }

    /// Continues a resumed run: keeps evaluations up to `episode`.
    pub fn restore(&mut self, mut history: Vec<Evaluation>, episode: u64) {
        history.retain(|e| e.episode <= episode);
        self.history = history;
    }

    /// The test sets.
    pub fn sets(&self) -> &[TestSet] {
        &self.sets
    }
}

impl<P, G, W, S> Observer<SkillBabbler<P, G, W, S>> for Evaluator
where
    P: Plant,
    G: InverseModel,
    W: WorkspaceModel,
    S: SeedSelection,
{
    fn start(&mut self, babbler: &SkillBabbler<P, G, W, S>) -> Result<()> {
        let e = babbler.episode();
        if self.history.last().is_none_or(|h| h.episode < e) && (e == 0 || self.is_due(e)) {
            let ev = self.evaluate(
                babbler.plant(),
                babbler.model(),
                Some(babbler.workspace()),
                e,
            );
            self.history.push(ev);
        }
        Ok(())
    }

    fn observe(
        &mut self,
        babbler: &SkillBabbler<P, G, W, S>,
        report: &EpisodeReport,
    ) -> Result<Control> {
        if self.is_due(report.episode) {
            let ev = self.evaluate(
                babbler.plant(),
                babbler.model(),
                Some(babbler.workspace()),
                report.episode,
            );
            self.history.push(ev);
        }
        Ok(Control::Continue)
    }
}
