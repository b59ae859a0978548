//! Evaluation of a run on fixed test sets every k episodes, as an [`Observer`].
//!
//! It only queries the model and executes actions on the plant: it never trains the model and
//! never touches the run's random stream, so evaluating does not change the run.

use super::coverage::WorkspaceCoverage;
#[cfg(feature = "coverage")]
use super::coverage::reach_coverage;
use super::metrics::{error_stats, outcome_error, rank_correlation};
use crate::core::{
    Control, EpisodeReport, ErrorMap, Evaluation, EvaluationLog, Frequency, InverseModel,
    MetricKey, Observer, Plant, Rollout, Rows, SetEvaluation, SkillBabbler, StopReason, Strategy,
    WorkspaceModel, predict_clipped,
};
use crate::error::{Result, check};
use serde::{Deserialize, Serialize};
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
/// Alpha radius of the coverage's alpha shapes per test-grid spacing (docs/design.md §3).
pub const ALPHA_PER_SPACING: f64 = 0.9;

/// Evaluates the model on test sets at episode 0 and every `every` episodes, executing the
/// test targets on its own handle to the plant.
#[derive(Clone)]
pub struct Evaluator {
    plant: Arc<dyn Plant>,
    sets: Vec<TestSet>,
    every: u64,
    parallel: bool,
    history: EvaluationLog,
    workspace: Option<(WorkspaceCoverage, f64)>,
    rollout_metrics: Vec<RolloutMetric>,
}

impl std::fmt::Debug for Evaluator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Evaluator")
            .field("sets", &self.sets.len())
            .field("every", &self.every)
            .field("rollout_metrics", &self.rollout_metrics)
            .finish_non_exhaustive()
    }
}

/// A named figure of merit of one test rollout (e.g. its jerk relative to the demonstration's,
/// or 1 for a collision-free motion and 0 otherwise); evaluations report its mean over a set.
#[derive(Clone)]
pub struct RolloutMetric {
    name: MetricKey,
    metric: Arc<dyn Fn(&Rollout) -> f64 + Send + Sync>,
}

impl RolloutMetric {
    /// The metric `metric`, reported as `name`.
    pub fn new(name: MetricKey, metric: impl Fn(&Rollout) -> f64 + Send + Sync + 'static) -> Self {
        RolloutMetric {
            name,
            metric: Arc::new(metric),
        }
    }

    /// The share of feasible motions ([`Rollout::feasible`]), reported as
    /// [`MetricKey::COLLISION_FREE`].
    pub fn collision_free() -> Self {
        RolloutMetric::new(MetricKey::COLLISION_FREE, |r| {
            if r.feasible { 1.0 } else { 0.0 }
        })
    }

    /// The key it is reported under.
    pub fn name(&self) -> &MetricKey {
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
    /// An evaluator of `sets` on `plant` every `every` (≥ 1) episodes; each set needs at least
    /// one target of the plant's outcome dimension.
    pub fn new(plant: Arc<dyn Plant>, sets: Vec<TestSet>, every: u64) -> Result<Self> {
        check::at_least("eval_every", every as usize, 1)?;
        for s in &sets {
            check::at_least(&format!("test set `{}` size", s.name), s.targets.len(), 1)?;
            if let Some(t) = s.targets.iter().find(|t| t.len() != plant.outcome_dim()) {
                return Err(crate::Error::dimension(
                    format!("test set `{}` target", s.name),
                    plant.outcome_dim(),
                    t.len(),
                ));
            }
        }
        Ok(Evaluator {
            plant,
            sets,
            every,
            parallel: false,
            history: EvaluationLog::default(),
            workspace: None,
            rollout_metrics: Vec::new(),
        })
    }

    /// Executes the test targets of a set on rayon's thread pool (results never depend on it).
    pub fn parallel(mut self, parallel: bool) -> Self {
        self.parallel = parallel;
        self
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
    /// Actions are clipped to the plant's bounds, as the babbler executes them.
    pub fn evaluate<G: InverseModel + ?Sized>(
        &self,
        model: &G,
        workspace: Option<&dyn WorkspaceModel>,
        episode: u64,
    ) -> Result<Evaluation> {
        self.evaluate_with(model, workspace, None, episode)
    }

    /// [`Evaluator::evaluate`], and with the probes' `errors` and the workspace model, how
    /// well the expected error ranks the targets of each set as their measured errors do
    /// (`calibration`, Spearman's ρ).
    pub fn evaluate_with<G: InverseModel + ?Sized>(
        &self,
        model: &G,
        workspace: Option<&dyn WorkspaceModel>,
        error_map: Option<&ErrorMap>,
        episode: u64,
    ) -> Result<Evaluation> {
        let plant = &*self.plant;
        let mut sets = Vec::with_capacity(self.sets.len());
        for s in &self.sets {
            let targets = Rows::from_rows(plant.outcome_dim(), &s.targets)?;
            let actions = predict_clipped(model, plant.action_bounds(), &targets)?;
            let rollouts = plant.rollout_batch(actions.as_slice(), self.parallel)?;
            let mut metric_sums = vec![0.0; self.rollout_metrics.len()];
            let errors: Vec<f64> = rollouts
                .iter()
                .zip(&s.targets)
                .map(|(rollout, x)| {
                    for (sum, m) in metric_sums.iter_mut().zip(&self.rollout_metrics) {
                        *sum += m.of(rollout);
                    }
                    if rollout.outcome.len() == x.len() {
                        outcome_error(&rollout.outcome, x, s.point_dim)
                    } else {
                        f64::INFINITY
                    }
                })
                .collect();
            let calibration = match (error_map, workspace) {
                (Some(map), Some(ws)) => s
                    .targets
                    .iter()
                    .map(|x| map.expected_error(x, ws.distance(x)))
                    .collect::<Option<Vec<f64>>>()
                    .and_then(|expected| rank_correlation(&expected, &errors)),
                _ => None,
            };
            #[cfg(feature = "coverage")]
            let two_d =
                s.targets.iter().all(|t| t.len() == 2) && s.spacing > 0.0 && s.point_dim.is_none();
            #[cfg(feature = "coverage")]
            let alpha = ALPHA_PER_SPACING * s.spacing;
            sets.push(SetEvaluation {
                name: s.name.clone(),
                // Sets are non-empty (checked in `new`), so statistics exist.
                error: error_stats(&errors).expect("non-empty test set"),
                rollout_metrics: self
                    .rollout_metrics
                    .iter()
                    .zip(&metric_sums)
                    .map(|(m, sum)| (m.name.clone(), sum / s.targets.len() as f64))
                    .collect(),
                // A grid whose alpha shape has no area has no coverage to report.
                #[cfg(feature = "coverage")]
                coverage: two_d
                    .then(|| reach_coverage(&s.targets, &errors, REACHED, alpha).ok())
                    .flatten(),
                #[cfg(not(feature = "coverage"))]
                coverage: None,
                calibration,
            });
        }
        let workspace_coverage = match (&self.workspace, workspace) {
            (Some((cov, gamma)), Some(ws)) => cov.share_of_model(ws, *gamma).ok(),
            _ => None,
        };
        Ok(Evaluation {
            episode,
            sets,
            workspace_coverage,
        })
    }

    /// The frequency to register this evaluator's observer with.
    pub fn frequency(&self) -> Frequency {
        Frequency::Every(self.every)
    }

    /// The plant the targets are executed on.
    pub fn plant(&self) -> &Arc<dyn Plant> {
        &self.plant
    }

    /// Whether episode `episode` is an evaluation point.
    pub fn is_due(&self, episode: u64) -> bool {
        episode.is_multiple_of(self.every)
    }

    /// The evaluations so far: a handle that other observers can keep.
    pub fn history(&self) -> &EvaluationLog {
        &self.history
    }

    /// The most recent evaluation.
    pub fn latest(&self) -> Option<Evaluation> {
        self.history.latest()
    }

    /// Continues a resumed run: keeps evaluations up to `episode`.
    pub fn restore(&mut self, history: Vec<Evaluation>, episode: u64) {
        self.history.restore(history, episode);
    }

    /// The test sets.
    pub fn sets(&self) -> &[TestSet] {
        &self.sets
    }
}

/// Register with [`Evaluator::frequency`]: the start hook evaluates the untrained model (or,
/// on a resume, the current one if it is due and not yet evaluated), the episode hook the
/// model after the episode.
impl<G: InverseModel, W: WorkspaceModel, S: Strategy> Observer<SkillBabbler<G, W, S>>
    for Evaluator
{
    fn start(&mut self, babbler: &SkillBabbler<G, W, S>) -> Result<()> {
        let e = babbler.episode();
        if self.history.latest().is_none_or(|h| h.episode < e) && (e == 0 || self.is_due(e)) {
            let ev = self.evaluate_with(
                babbler.model(),
                Some(babbler.workspace()),
                babbler.current_error_map(),
                e,
            )?;
            self.history.push(ev);
        }
        Ok(())
    }

    fn episode(
        &mut self,
        babbler: &SkillBabbler<G, W, S>,
        report: &EpisodeReport,
    ) -> Result<Control> {
        let ev = self.evaluate_with(
            babbler.model(),
            Some(babbler.workspace()),
            babbler.current_error_map(),
            report.episode,
        )?;
        self.history.push(ev);
        Ok(Control::Continue)
    }

    /// A run that ends by its budget, convergence or a plateau between two due episodes
    /// evaluates its final model too, so that the final evaluation is of the final model (and
    /// with the calibration the run measured as it ended). A run stopped by
    /// an observer (Ctrl-C) does not: its resume must equal a run never stopped, whose
    /// evaluations fall on the due episodes only.
    fn finish(&mut self, babbler: &SkillBabbler<G, W, S>, reason: StopReason) -> Result<()> {
        let e = babbler.episode();
        let latest = self.history.latest();
        let stale = latest.as_ref().is_none_or(|h| h.episode < e);
        let ended = matches!(
            reason,
            StopReason::Budget | StopReason::Converged | StopReason::Plateau
        );
        // The run measured its skill as it ended (after the last evaluation): the final
        // evaluation is made again with its calibration; the errors are the same.
        let uncalibrated = babbler.current_error_map().is_some()
            && latest
                .as_ref()
                .is_some_and(|h| h.sets.iter().all(|s| s.calibration.is_none()));
        if ended && !stale && uncalibrated {
            let ev = self.evaluate_with(
                babbler.model(),
                Some(babbler.workspace()),
                babbler.current_error_map(),
                e,
            )?;
            self.history.replace_latest(ev);
        }
        if stale && ended {
            let ev = self.evaluate_with(
                babbler.model(),
                Some(babbler.workspace()),
                babbler.current_error_map(),
                e,
            )?;
            self.history.push(ev);
        }
        Ok(())
    }
}
