//! Algorithm 1 of the paper: [`SkillBabbler`] runs one exploration episode at a time.

use super::BabbleRng;
use super::criteria::{Criterion, Efficiency, EpisodeView};
use super::exploration::ExplorationNoise;
use super::model::{InverseModel, Learner, Samples};
use super::plant::{Plant, Rollout};
use super::workspace::{InverseAge, SeedSelection, WorkspaceModel};
use crate::error::{Error, Result, check};
use rand::SeedableRng;
use rand_distr::{Distribution, StandardNormal};
use rayon::prelude::*;
use serde::{Deserialize, Serialize};
use std::time::{Duration, Instant};

/// Settings of the exploration loop itself (the components bring their own).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BabblingParams {
    /// R: rollouts per episode (≥ 1).
    pub rollouts: usize,
    /// σ_tsk: standard deviation of the targets around the seed (> 0; the paper uses 0.75 γ).
    pub sigma_task: f64,
    /// Run the R rollouts of an episode on rayon's thread pool. Results never depend on it;
    /// it pays off only for plants whose rollout costs more than a few microseconds.
    pub parallel: bool,
}

impl BabblingParams {
    /// Checks every setting against its allowed range.
    pub fn check(&self) -> Result<()> {
        check::at_least("rollouts", self.rollouts, 1)?;
        check::positive("sigma_task", self.sigma_task)?;
        Ok(())
    }
}

/// What happened in one episode (lines 4-16 of Algorithm 1).
#[derive(Clone, Debug)]
pub struct EpisodeReport {
    /// Number of episodes run so far, this one included (1 for the first).
    pub episode: u64,
    /// Index of the seed prototype.
    pub seed_index: usize,
    /// The seed prototype `x_seed`.
    pub seed: Vec<f64>,
    /// The drawn targets `x*_i`.
    pub targets: Vec<Vec<f64>>,
    /// The executed (clipped) actions `y_i`.
    pub actions: Vec<Vec<f64>>,
    /// What each action produced.
    pub rollouts: Vec<Rollout>,
    /// Combined weight (5) of each rollout.
    pub weights: Vec<f64>,
    /// Indices of the rollouts whose outcome became a new prototype.
    pub added: Vec<usize>,
    /// Prototypes in the workspace model after this episode.
    pub prototypes: usize,
    /// Rollouts with a non-finite outcome (weight 0).
    pub invalid: usize,
    /// Rollouts learned (weight > 0).
    pub learned: usize,
    /// Time the algorithm spent on this episode (observers excluded).
    pub elapsed: Duration,
}

/// Returned by an observer: go on, or stop the run after this episode.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Control {
    /// Keep babbling.
    Continue,
    /// Stop after this episode.
    Stop,
}

/// Watches a run: progress display, logging, checkpoints, evaluation.
///
/// `B` is the babbler type, so that an observer can query the model, the workspace and the
/// plant; it gets no access to the run's random stream.
pub trait Observer<B: ?Sized> {
    /// Called once before the first episode of [`SkillBabbler::run`].
    fn start(&mut self, _babbler: &B) -> Result<()> {
        Ok(())
    }
    /// Called after every episode.
    fn observe(&mut self, babbler: &B, report: &EpisodeReport) -> Result<Control>;
}

/// When a run ends (Algorithm 1, line 17), besides an observer's stop.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct StopRule {
    /// Stop once this many episodes have run in total.
    pub max_episodes: Option<u64>,
    /// Stop once the workspace model has not grown for this many episodes.
    pub patience: Option<u64>,
}

impl StopRule {
    /// Stop after `episodes` episodes in total, whatever the workspace model does.
    pub fn after(episodes: u64) -> Self {
        StopRule {
            max_episodes: Some(episodes),
            patience: None,
        }
    }
}

/// Why [`SkillBabbler::run`] returned.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum StopReason {
    /// The episode budget is used up.
    Budget,
    /// The workspace model stopped growing.
    Converged,
    /// An observer asked to stop.
    Observer,
}

/// The babbler's state, enough to resume a run exactly (the plant and settings are rebuilt by
/// the caller).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BabblerState<G, W> {
    /// Episodes run.
    pub episode: u64,
    /// Episodes since the workspace model last grew.
    pub since_growth: u64,
    /// The run's random stream, where it stands.
    pub rng: BabbleRng,
    /// The inverse model.
    pub model: G,
    /// The workspace model.
    pub workspace: W,
}

/// Runs skill babbling (Algorithm 1) on a plant, one episode per [`SkillBabbler::step`].
///
/// Created by [`SkillBabbler::builder`]. Everything random draws from one generator seeded by
/// the builder's seed, in a fixed order, so a seed gives the same run on any number of threads.
pub struct SkillBabbler<P, G, W, S = InverseAge> {
    plant: P,
    model: G,
    workspace: W,
    selection: S,
    noise: Box<dyn ExplorationNoise>,
    criteria: Vec<Box<dyn Criterion>>,
    params: BabblingParams,
    rng: BabbleRng,
    episode: u64,
    since_growth: u64,
    x_ini: Vec<f64>,
    y_ini: Vec<f64>,
    samples: Samples,
}

/// Assembles a [`SkillBabbler`] from its components; see [`SkillBabbler::builder`].
pub struct SkillBabblerBuilder<P, L, W, S = InverseAge> {
    plant: P,
    learner: L,
    workspace: W,
    selection: S,
    initial_action: Option<Vec<f64>>,
    noise: Option<Box<dyn ExplorationNoise>>,
    criteria: Vec<Box<dyn Criterion>>,
    params: BabblingParams,
    seed: u64,
}

impl<P: Plant, G: InverseModel, W: WorkspaceModel> SkillBabbler<P, G, W, InverseAge> {
    /// Starts assembling a babbler for `plant`, learning with `learner`, recording the explored
    /// workspace in the (empty) `workspace` model.
    pub fn builder<L: Learner<Model = G>>(
        plant: P,
        learner: L,
        workspace: W,
    ) -> SkillBabblerBuilder<P, L, W, InverseAge> {
        SkillBabblerBuilder {
            plant,
            learner,
            workspace,
            selection: InverseAge,
            initial_action: None,
            noise: None,
            criteria: Vec::new(),
            params: BabblingParams {
                rollouts: 10,
                sigma_task: f64::NAN,
                parallel: false,
            },
            seed: 0,
        }
    }
}

impl<P: Plant, L: Learner, W: WorkspaceModel, S: SeedSelection> SkillBabblerBuilder<P, L, W, S> {
    /// The demonstration `y_ini` (required).
    pub fn initial_action(mut self, y_ini: Vec<f64>) -> Self {
        self.initial_action = Some(y_ini);
        self
    }

    /// R, rollouts per episode (default 10).
    pub fn rollouts(mut self, r: usize) -> Self {
        self.params.rollouts = r;
        self
    }

    /// σ_tsk, spread of targets around the seed (required; the paper uses 0.75 γ).
    pub fn sigma_task(mut self, sigma: f64) -> Self {
        self.params.sigma_task = sigma;
        self
    }

    /// All loop settings at once.
    pub fn params(mut self, params: BabblingParams) -> Self {
        self.params = params;
        self
    }

    /// Exploration noise in action space (required).
    pub fn noise(mut self, noise: impl ExplorationNoise + 'static) -> Self {
        self.noise = Some(Box::new(noise));
        self
    }

    /// Adds a weighting criterion, multiplied with the efficiency criterion (5).
    pub fn criterion(mut self, criterion: impl Criterion + 'static) -> Self {
        self.criteria.push(Box::new(criterion));
        self
    }

    /// Runs the R rollouts of an episode in parallel (default: sequentially).
    pub fn parallel(mut self, parallel: bool) -> Self {
        self.params.parallel = parallel;
        self
    }

    /// Seed of the run's random stream (default 0).
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Replaces the seed-selection rule (default: inverse age (7)).
    pub fn seed_selection<S2: SeedSelection>(
        self,
        selection: S2,
    ) -> SkillBabblerBuilder<P, L, W, S2> {
        SkillBabblerBuilder {
            plant: self.plant,
            learner: self.learner,
            workspace: self.workspace,
            selection,
            initial_action: self.initial_action,
            noise: self.noise,
            criteria: self.criteria,
            params: self.params,
            seed: self.seed,
        }
    }

    /// Checks every setting, executes the demonstration and initialises both models on it
    /// (Algorithm 1, lines 1-2).
    pub fn build(self) -> Result<SkillBabbler<P, L::Model, W, S>> {
        self.params.check()?;
        let (n, m) = (self.plant.action_dim(), self.plant.outcome_dim());
        check::at_least("action dimension", n, 1)?;
        check::at_least("outcome dimension", m, 1)?;
        let noise = self.noise.ok_or_else(|| {
            Error::setting("noise", "none", "set with SkillBabblerBuilder::noise")
        })?;
        if let Some(d) = noise.dim().filter(|&d| d != n) {
            return Err(Error::dimension("exploration noise", n, d));
        }
        let mut y_ini = self.initial_action.ok_or_else(|| {
            Error::setting(
                "initial_action",
                "none",
                "set with SkillBabblerBuilder::initial_action",
            )
        })?;
        if y_ini.len() != n {
            return Err(Error::dimension("initial action", n, y_ini.len()));
        }
        check::finite("initial action", &y_ini)?;
        if let Some(b) = self.plant.action_bounds() {
            b.clip(&mut y_ini);
        }
        let x_ini = self.plant.rollout(&y_ini).outcome;
        if x_ini.len() != m {
            return Err(Error::OutcomeDimension {
                rollout: 0,
                expected: m,
                got: x_ini.len(),
            });
        }
        if x_ini.iter().any(|v| !v.is_finite()) {
            return Err(Error::InvalidStart(x_ini));
        }
        let mut workspace = self.workspace;
        if workspace.dim() != m {
            return Err(Error::dimension("workspace model", m, workspace.dim()));
        }
        if !workspace.is_empty() || !workspace.integrate(&x_ini) {
            return Err(Error::IncompatibleState(
                "the workspace model must start empty; the babbler adds x_ini".into(),
            ));
        }
        let mut rng = BabbleRng::seed_from_u64(self.seed);
        let model = self.learner.init(&x_ini, &y_ini, &mut rng)?;
        if model.input_dim() != m || model.output_dim() != n {
            return Err(Error::IncompatibleState(format!(
                "the learner made a {}→{} model for a {m}→{n} task",
                model.input_dim(),
                model.output_dim()
            )));
        }
        let mut criteria: Vec<Box<dyn Criterion>> = vec![Box::new(Efficiency)];
        criteria.extend(self.criteria);
        Ok(SkillBabbler {
            plant: self.plant,
            model,
            workspace,
            selection: self.selection,
            noise,
            criteria,
            params: self.params,
            rng,
            episode: 0,
            since_growth: 0,
            x_ini,
            y_ini,
            samples: Samples::new(m, n),
        })
    }
}

impl<P: Plant, G: InverseModel, W: WorkspaceModel, S: SeedSelection> SkillBabbler<P, G, W, S> {
    /// Runs one episode: exploration (lines 4-9) and adaptation (lines 10-16).
    pub fn step(&mut self) -> Result<EpisodeReport> {
        let start = Instant::now();
        let (m, n, r) = (
            self.plant.outcome_dim(),
            self.plant.action_dim(),
            self.params.rollouts,
        );

        let seed_index = self.selection.select(&self.workspace, &mut self.rng);
        self.workspace.visit(seed_index);
        let seed = self.workspace.prototype(seed_index).to_vec();
        let seed_action = self.model.predict(&seed);

        let targets: Vec<Vec<f64>> = (0..r)
            .map(|_| {
                seed.iter()
                    .map(|&c| {
                        let z: f64 = StandardNormal.sample(&mut self.rng);
                        c + self.params.sigma_task * z
                    })
                    .collect()
            })
            .collect();
        let bounds = self.plant.action_bounds();
        let actions: Vec<Vec<f64>> = targets
            .iter()
            .map(|t| {
                let mut y = vec![0.0; n];
                self.model.predict_into(t, &mut y);
                self.noise.perturb(&mut y, &mut self.rng);
                if let Some(b) = bounds {
                    b.clip(&mut y);
                }
                y
            })
            .collect();

        let plant = &self.plant;
        let rollouts: Vec<Rollout> = if self.params.parallel {
            actions.par_iter().map(|y| plant.rollout(y)).collect()
        } else {
            actions.iter().map(|y| plant.rollout(y)).collect()
        };
        if let Some((i, ro)) = rollouts
            .iter()
            .enumerate()
            .find(|(_, ro)| ro.outcome.len() != m)
        {
            return Err(Error::OutcomeDimension {
                rollout: i,
                expected: m,
                got: ro.outcome.len(),
            });
        }
        // A non-finite action (a diverged model) or outcome (a failed execution) is never learned.
        let valid: Vec<bool> = rollouts
            .iter()
            .zip(&actions)
            .map(|(ro, y)| ro.outcome.iter().chain(y).all(|v| v.is_finite()))
            .collect();

        let weights = self.weigh(&EpisodeView {
            seed_outcome: &seed,
            seed_action: &seed_action,
            targets: &targets,
            actions: &actions,
            rollouts: &rollouts,
            valid: &valid,
        });

        self.samples.clear();
        for i in (0..r).filter(|&i| weights[i] > 0.0) {
            self.samples
                .push(&rollouts[i].outcome, &actions[i], weights[i]);
        }
        if !self.samples.is_empty() {
            self.model.learn(&self.samples);
        }
        let added: Vec<usize> = (0..r)
            .filter(|&i| weights[i] > 0.0 && self.workspace.integrate(&rollouts[i].outcome))
            .collect();

        self.episode += 1;
        self.since_growth = if added.is_empty() {
            self.since_growth + 1
        } else {
            0
        };
        Ok(EpisodeReport {
            episode: self.episode,
            seed_index,
            seed,
            targets,
            actions,
            rollouts,
            learned: self.samples.len(),
            weights,
            added,
            prototypes: self.workspace.len(),
            invalid: valid.iter().filter(|v| !**v).count(),
            elapsed: start.elapsed(),
        })
    }

    /// The combined weights (5): the product of all criteria, 0 for invalid rollouts.
    fn weigh(&self, view: &EpisodeView<'_>) -> Vec<f64> {
        let r = view.len();
        let mut weights: Vec<f64> = view
            .valid
            .iter()
            .map(|&v| if v { 1.0 } else { 0.0 })
            .collect();
        let mut scratch = vec![0.0; r];
        for criterion in &self.criteria {
            criterion.weigh(view, &mut scratch);
            for (w, s) in weights.iter_mut().zip(&scratch) {
                // NaN fails `s > 0`: a broken criterion silences a rollout instead of poisoning it.
                *w = if *s > 0.0 && s.is_finite() {
                    *w * s
                } else {
                    0.0
                };
            }
        }
        weights
    }

    /// Runs episodes until `stop` says so or an observer returns [`Control::Stop`].
    pub fn run(
        &mut self,
        stop: &StopRule,
        observers: &mut [&mut dyn Observer<Self>],
    ) -> Result<StopReason> {
        for obs in observers.iter_mut() {
            obs.start(self)?;
        }
        loop {
            if stop.max_episodes.is_some_and(|max| self.episode >= max) {
                return Ok(StopReason::Budget);
            }
            if stop.patience.is_some_and(|p| self.since_growth >= p) {
                return Ok(StopReason::Converged);
            }
            let report = self.step()?;
            let mut stop_now = false;
            for obs in observers.iter_mut() {
                stop_now |= obs.observe(self, &report)? == Control::Stop;
            }
            if stop_now {
                return Ok(StopReason::Observer);
            }
        }
    }

    /// The plant.
    pub fn plant(&self) -> &P {
        &self.plant
    }

    /// The inverse model `g` as learned so far.
    pub fn model(&self) -> &G {
        &self.model
    }

    /// The workspace model.
    pub fn workspace(&self) -> &W {
        &self.workspace
    }

    /// The loop's settings.
    pub fn params(&self) -> &BabblingParams {
        &self.params
    }

    /// Names of the weighting criteria in use, the efficiency criterion first.
    pub fn criteria(&self) -> Vec<&str> {
        self.criteria.iter().map(|c| c.name()).collect()
    }

    /// Episodes run so far.
    pub fn episode(&self) -> u64 {
        self.episode
    }

    /// Episodes since the workspace model last grew.
    pub fn since_growth(&self) -> u64 {
        self.since_growth
    }

    /// The demonstration's outcome `x_ini`.
    pub fn initial_outcome(&self) -> &[f64] {
        &self.x_ini
    }

    /// The demonstration `y_ini` (clipped to the plant's bounds).
    pub fn initial_action(&self) -> &[f64] {
        &self.y_ini
    }

    /// Everything needed to resume this run later.
    pub fn state(&self) -> BabblerState<G, W>
    where
        G: Clone,
        W: Clone,
    {
        BabblerState {
            episode: self.episode,
            since_growth: self.since_growth,
            rng: self.rng.clone(),
            model: self.model.clone(),
            workspace: self.workspace.clone(),
        }
    }

    /// Continues from a saved state, which must fit this babbler's plant.
    pub fn restore(&mut self, state: BabblerState<G, W>) -> Result<()> {
        state.model.validate()?;
        state.workspace.validate()?;
        let (m, n) = (self.plant.outcome_dim(), self.plant.action_dim());
        if state.model.input_dim() != m
            || state.model.output_dim() != n
            || state.workspace.dim() != m
        {
            return Err(Error::IncompatibleState(format!(
                "saved state is for a {}→{} task, this one is {m}→{n}",
                state.model.input_dim(),
                state.model.output_dim()
            )));
        }
        self.episode = state.episode;
        self.since_growth = state.since_growth;
        self.rng = state.rng;
        self.model = state.model;
        self.workspace = state.workspace;
        Ok(())
    }

    /// Takes the learned models out of the babbler.
    pub fn into_models(self) -> (G, W) {
        (self.model, self.workspace)
    }
}
