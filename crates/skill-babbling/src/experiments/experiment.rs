//! An experiment as a library value: a registered task's plant, demonstration, criteria,
//! exploration noise, test sets, rollout metrics and baseline, with the learner and the babbling
//! settings, assembled from one resolved, checked [`Config`].

use super::config::Config;
use crate::Babbler;
use crate::core::{
    BabblingParams, Check, Criterion, Direction, GaussianNoise, InverseModel, Plant, Prototypes,
    SkillBabbler, Valid,
};
use crate::core::{Monitor, Unwatched};
use crate::error::{Error, Result};
use crate::evaluation::coverage::WorkspaceCoverage;
use crate::evaluation::{Evaluation, Evaluator, RolloutMetric, TestSet};
use crate::learners::AnyLearner;
use crate::strategies::AnyStrategy;
use crate::tasks::TaskSetup;
use std::sync::Arc;

/// One experiment of the paper, ready to babble: build babblers with
/// [`Experiment::babbler`], evaluate them with [`Experiment::evaluate`].
#[derive(Clone)]
pub struct Experiment {
    config: Valid<Config>,
    plant: Arc<dyn Plant>,
    evaluation_plant: Arc<dyn Plant>,
    initial_action: Vec<f64>,
    test_sets: Vec<TestSet>,
    workspace_sample: Option<WorkspaceCoverage>,
    criteria: Vec<Arc<dyn Criterion>>,
    rollout_metrics: Vec<RolloutMetric>,
    noise: GaussianNoise,
    learner: AnyLearner,
    strategy: AnyStrategy,
    params: Valid<BabblingParams>,
    baseline: Option<Arc<dyn InverseModel>>,
    /// The test sets' point dimension, for the probes' errors.
    point_dim: Option<usize>,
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
        Experiment::watched(config, &Unwatched)
    }

    /// [`Experiment::new`] that stops a slow setup (the reach raster of a long arm) with
    /// [`Error::Cancelled`] once `monitor` asks.
    pub fn watched(config: Valid<Config>, monitor: &dyn Monitor) -> Result<Experiment> {
        let c = &*config;
        let TaskSetup {
            plant,
            evaluation_plant,
            demonstration: initial_action,
            test_sets,
            workspace_sample,
            mut criteria,
            rollout_metrics,
            noise,
            baseline,
        } = c.task()?.setup(&c.task, monitor)?;
        if c.direction {
            criteria.push(Arc::new(Direction));
        }
        let noise = match noise {
            Some(noise) => noise,
            None => GaussianNoise::isotropic(c.sigma_act.ok_or_else(|| {
                Error::Config(format!(
                    "setting `sigma_act` is not set, and the {} task brings no noise of its own",
                    c.experiment
                ))
            })?)?,
        };
        let learner = c.learner()?;
        let strategy = c.strategy()?;
        let params = BabblingParams::new(c.rollouts, c.sigma_task())
            .parallel(c.parallel)
            .probes(c.probes)
            .check()?;
        let point_dim = c.task()?.point_dim(&c.task)?;
        Ok(Experiment {
            evaluation_plant: evaluation_plant.unwrap_or_else(|| plant.clone()),
            plant,
            initial_action,
            test_sets,
            workspace_sample,
            criteria,
            rollout_metrics,
            noise,
            learner,
            strategy,
            params,
            baseline,
            point_dim,
            config,
        })
    }

    /// The experiment of the task named `task` with its preset (the paper's settings for the
    /// paper's tasks, see [`Config::preset`]).
    pub fn paper(task: &str) -> Result<Experiment> {
        Experiment::new(Config::preset(task)?.resolve()?)
    }

    /// The settings it was built from.
    pub fn config(&self) -> &Valid<Config> {
        &self.config
    }

    /// The plant (forward model).
    pub fn plant(&self) -> &Arc<dyn Plant> {
        &self.plant
    }

    /// The plant the evaluation runs the test targets on: [`Experiment::plant`] unless the
    /// task gives a noise-free one for a noisy babbling plant.
    pub fn evaluation_plant(&self) -> &Arc<dyn Plant> {
        &self.evaluation_plant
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

    /// The exploration strategy, as it starts.
    pub fn strategy(&self) -> &AnyStrategy {
        &self.strategy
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
        SkillBabbler::builder(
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
        .point_dim(self.point_dim)
        .strategy(self.strategy.clone())
        .start_on(&*self.plant, self.initial_action.clone())
    }

    /// The evaluator of this experiment: its test sets every `eval_every` episodes, with its
    /// rollout metrics and, for the planar arms, the workspace model's coverage.
    pub fn evaluator(&self) -> Result<Evaluator> {
        let c = &*self.config;
        let mut evaluator = Evaluator::new(
            self.evaluation_plant.clone(),
            self.test_sets.clone(),
            c.eval_every,
        )?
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
        self.evaluator()?.evaluate_with(
            babbler.model(),
            Some(babbler.workspace()),
            babbler.current_error_map(),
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
    config.task()?.plant(&config.task)
}
