//! An experiment of the paper as a library value: the plant, the demonstration, the criteria,
//! the exploration noise, the test sets, the rollout metrics and the baseline, assembled from
//! one resolved, checked [`Config`].

use super::config::{Config, ExperimentKind, HeightStart};
pub use super::tasks::{bin_task, via_task};
use crate::core::{
    BabblingParams, Cancel, Check, Criterion, Direction, Feasible, GaussianNoise, InverseModel,
    Plant, Prototypes, Valid,
};
use crate::error::Result;
use crate::evaluation::coverage::WorkspaceCoverage;
use crate::evaluation::{Evaluation, Evaluator, MetricKey, RolloutMetric, TestSet};
use crate::learners::{AnyLearner, Babbler};
use crate::tasks::planar_arm::{ArmHeight, PlanarArm, height_targets, paper_workspace};
use std::sync::Arc;

/// One experiment of the paper, ready to babble: build babblers with
/// [`Experiment::babbler`], evaluate them with [`Experiment::evaluate`].
#[derive(Clone)]
pub struct Experiment {
    config: Valid<Config>,
    plant: Arc<dyn Plant>,
    initial_action: Vec<f64>,
    test_sets: Vec<TestSet>,
    workspace_sample: Option<WorkspaceCoverage>,
    criteria: Vec<Arc<dyn Criterion>>,
    rollout_metrics: Vec<RolloutMetric>,
    noise: GaussianNoise,
    learner: AnyLearner,
    params: Valid<BabblingParams>,
    baseline: Option<Arc<dyn InverseModel>>,
}

impl std::fmt::Debug for Experiment {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Experiment")
            .field("experiment", &self.config.experiment)
            .field("action_dim", &self.plant.action_dim())
            .field("outcome_dim", &self.plant.outcome_dim())
            .finish_non_exhaustive()
    }
}

impl Experiment {
    /// The experiment that `config` describes.
    pub fn new(config: Valid<Config>) -> Result<Experiment> {
        Experiment::with_cancel(config, &Cancel::never())
    }

    /// [`Experiment::new`] that stops a slow setup (the reach raster of a long arm) with
    /// [`Error::Cancelled`](crate::Error::Cancelled) once `cancel` asks.
    pub fn with_cancel(config: Valid<Config>, cancel: &Cancel) -> Result<Experiment> {
        let c = &*config;
        let mut criteria: Vec<Arc<dyn Criterion>> = Vec::new();
        let mut rollout_metrics = Vec::new();
        let mut workspace_sample = None;
        let mut baseline: Option<Arc<dyn InverseModel>> = None;
        let mut diagonal = None;
        let (plant, initial_action, test_sets): (Arc<dyn Plant>, Vec<f64>, Vec<TestSet>) =
            match c.experiment {
                ExperimentKind::PlanarArm => {
                    let arm = PlanarArm::paper(c.dof.unwrap_or(10))?;
                    let ws = paper_workspace(&arm, cancel)?;
                    workspace_sample = Some(WorkspaceCoverage::from_points(ws.points)?);
                    (Arc::new(arm.clone()), arm.home_posture(), ws.test_sets)
                }
                ExperimentKind::ArmHeight => {
                    let task = ArmHeight::new();
                    let y_ini = match c.start.unwrap_or(HeightStart::ElbowUp) {
                        HeightStart::ElbowUp => task.elbow_up_start(),
                        HeightStart::NearSingular => task.near_singular_start(),
                    };
                    (Arc::new(task), y_ini, vec![height_targets()])
                }
                ExperimentKind::ViaPoints => {
                    let via = c.via.clone().unwrap_or_default();
                    let task = via_task(&via)?;
                    if via.jerk_alpha > 0.0 {
                        criteria.push(Arc::new(
                            task.jerk_criterion(via.jerk_alpha, via.jerk_norm)?,
                        ));
                    }
                    criteria.push(Arc::new(task.region_criterion(via.region_radius)?));
                    let jerk = task.rollout_jerk();
                    let demo_jerk = task.demo_jerk();
                    // The jerk of each test motion relative to the demonstration's.
                    rollout_metrics.push(RolloutMetric::new(MetricKey::RELATIVE_JERK, move |r| {
                        jerk(r) / demo_jerk
                    }));
                    let y_ini = task.initial_action();
                    let sets = vec![task.test_set()];
                    (Arc::new(task), y_ini, sets)
                }
                ExperimentKind::BinPicking => {
                    let bin = c.bin.clone().unwrap_or_default();
                    let task = bin_task()?;
                    criteria.push(Arc::new(task.region_criterion()));
                    if bin.path_alpha > 0.0 {
                        criteria.push(Arc::new(
                            task.path_length_criterion(bin.path_alpha, bin.path_norm)?,
                        ));
                    }
                    criteria.push(Arc::new(Feasible));
                    rollout_metrics.push(RolloutMetric::collision_free());
                    diagonal = Some(task.paper_noise_with(bin.weight_noise, bin.goal_noise));
                    baseline = Some(Arc::new(task.baseline()));
                    let y_ini = task.initial_action();
                    let sets = vec![task.test_set()];
                    (Arc::new(task), y_ini, sets)
                }
            };
        if c.direction {
            criteria.push(Arc::new(Direction));
        }
        let noise = match diagonal {
            Some(sigmas) => GaussianNoise::diagonal(sigmas)?,
            None => GaussianNoise::isotropic(c.sigma_act.unwrap_or(f64::NAN))?,
        };
        let learner = c.learner()?;
        let params = BabblingParams::new(c.rollouts, c.sigma_task())
            .parallel(c.parallel)
            .check()?;
        Ok(Experiment {
            plant,
            initial_action,
            test_sets,
            workspace_sample,
            criteria,
            rollout_metrics,
            noise,
            learner,
            params,
            baseline,
            config,
        })
    }

    /// The experiment with the paper's settings (see [`Config::preset`]).
    pub fn paper(kind: ExperimentKind) -> Result<Experiment> {
        Experiment::new(Config::preset(kind).resolve()?)
    }

    /// The settings it was built from.
    pub fn config(&self) -> &Valid<Config> {
        &self.config
    }

    /// The plant (forward model).
    pub fn plant(&self) -> &Arc<dyn Plant> {
        &self.plant
    }

    /// The demonstration `y_ini` (length N).
    pub fn initial_action(&self) -> &[f64] {
        &self.initial_action
    }

    /// The test sets for the reaching error, the primary one first.
    pub fn test_sets(&self) -> &[TestSet] {
        &self.test_sets
    }

    /// The exploration noise in action space.
    pub fn noise(&self) -> &GaussianNoise {
        &self.noise
    }

    /// The learner that creates the inverse model.
    pub fn learner(&self) -> &AnyLearner {
        &self.learner
    }

    /// The fixed model evaluated once beside the learned one (bin picking: the IK baseline).
    pub fn baseline(&self) -> Option<&Arc<dyn InverseModel>> {
        self.baseline.as_ref()
    }

    /// Names of the weighting criteria besides the efficiency criterion.
    pub fn criteria(&self) -> Vec<&str> {
        self.criteria.iter().map(|c| c.name()).collect()
    }

    /// A new babbler for this experiment with the seed of its settings; the demonstration is
    /// executed on the plant.
    pub fn babbler(&self) -> Result<Babbler> {
        self.babbler_with_seed(self.config.seed)
    }

    /// A new babbler for this experiment with another seed.
    pub fn babbler_with_seed(&self, seed: u64) -> Result<Babbler> {
        let c = &*self.config;
        Babbler::builder(
            self.params.clone(),
            self.learner.clone(),
            Prototypes::new(self.plant.outcome_dim(), c.gamma)?,
            self.noise.clone(),
        )
        .criteria(
            self.criteria
                .iter()
                .map(|c| Box::new(c.clone()) as Box<dyn Criterion>),
        )
        .seed(seed)
        .start_on(&*self.plant, self.initial_action.clone())
    }

    /// The evaluator of this experiment: its test sets every `eval_every` episodes, with its
    /// rollout metrics and, for the planar arms, the workspace model's coverage.
    pub fn evaluator(&self) -> Result<Evaluator> {
        let c = &*self.config;
        let mut evaluator =
            Evaluator::new(self.plant.clone(), self.test_sets.clone(), c.eval_every)?
                .parallel(c.parallel);
        for m in self.rollout_metrics.iter().cloned() {
            evaluator = evaluator.with_rollout_metric(m);
        }
        if let Some(sample) = self.workspace_sample.clone() {
            evaluator = evaluator.with_workspace_coverage(sample, c.gamma);
        }
        Ok(evaluator)
    }

    /// Evaluates `babbler` now, as the runs do.
    pub fn evaluate(&self, babbler: &Babbler) -> Result<Evaluation> {
        self.evaluator()?.evaluate(
            babbler.model(),
            Some(babbler.workspace()),
            babbler.episode(),
        )
    }

    /// The same evaluation of the baseline, where the experiment has one.
    pub fn evaluate_baseline(&self) -> Result<Option<Evaluation>> {
        match &self.baseline {
            Some(b) => Ok(Some(self.evaluator()?.evaluate(&**b, None, 0)?)),
            None => Ok(None),
        }
    }
}

/// Just the plant of `config` (for queries: the test sets are not needed).
pub fn plant_of(config: &Config) -> Result<Arc<dyn Plant>> {
    Ok(match config.experiment {
        ExperimentKind::PlanarArm => Arc::new(PlanarArm::paper(config.dof.unwrap_or(10))?),
        ExperimentKind::ArmHeight => Arc::new(ArmHeight::new()),
        ExperimentKind::ViaPoints => Arc::new(via_task(&config.via.clone().unwrap_or_default())?),
        ExperimentKind::BinPicking => Arc::new(bin_task()?),
    })
}
