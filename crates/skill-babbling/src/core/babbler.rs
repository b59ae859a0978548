//! Algorithm 1 of the paper: [`SkillBabbler`] runs one exploration episode at a time, split
//! into [`SkillBabbler::ask`] (lines 4-7: seed, targets, actions) and [`SkillBabbler::tell`]
//! (lines 8-16: weighting, learning, workspace model), so that a robot or a simulator that owns
//! its control loop can execute the actions itself. [`SkillBabbler::run`] is the loop
//! ask → plant → tell.

use super::BabbleRng;
use super::confidence::ErrorMap;
use super::criteria::{Criterion, EpisodeView};
use super::episode::{EpisodeReport, Proposal, StopReason, StopRule};
use super::exploration::ExplorationNoise;
use super::model::{Demonstration, InverseModel, Learner, Samples};
use super::observer::{Control, Observers};
use super::params::{Check, IntoValid, Valid};
use super::plant::{ActionBounds, Plant, Rollout};
use super::rows::Rows;
use super::strategy::{AroundSeed, Explore, Setup, Strategy, Told};
use super::workspace::{InverseAge, SeedSelection, WorkspaceModel};
use crate::error::{Error, Result, check};
use rand::SeedableRng;
use serde::{Deserialize, Serialize};
use std::time::Instant;

/// Settings of the exploration loop itself (the components bring their own).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct BabblingParams {
    /// R: rollouts per episode (≥ 1; the paper uses 10 for the arms).
    pub rollouts: usize,
    /// σ_tsk: standard deviation of the targets around the seed, task-space units (> 0; the
    /// paper uses 0.75 γ, Sect. 4).
    pub sigma_task: f64,
    /// Run the R rollouts of an episode on rayon's thread pool. Results never depend on it;
    /// it pays off only for plants whose rollout costs more than a few microseconds.
    pub parallel: bool,
    /// Probes per prototype with which [`SkillBabbler::run`] measures the skill when it ends
    /// (its budget, convergence or a plateau; not an interruption), for
    /// [`SkillBabbler::expected_error`] (0 to [`MAX_PROBES`]; 3; 0: no measurement). Each
    /// probe is one rollout of the noise-free action `g(x*)`; nothing is learned from them.
    #[serde(default = "default_probes")]
    pub probes: usize,
}

/// The most probes per prototype the loop accepts.
pub const MAX_PROBES: usize = 100;

fn default_probes() -> usize {
    3
}

/// The largest number of rollouts per episode the loop accepts.
pub const MAX_ROLLOUTS: usize = 100_000;

impl BabblingParams {
    /// R rollouts per episode, targets spread by σ_tsk around the seed, rollouts in sequence.
    pub fn new(rollouts: usize, sigma_task: f64) -> Self {
        BabblingParams {
            rollouts,
            sigma_task,
            parallel: false,
            probes: default_probes(),
        }
    }

    /// The same settings with rollouts run in parallel (or not).
    pub fn parallel(self, parallel: bool) -> Self {
        BabblingParams { parallel, ..self }
    }

    /// The same settings with `probes` probes per prototype at the end of a run.
    pub fn probes(self, probes: usize) -> Self {
        BabblingParams { probes, ..self }
    }
}

impl Check for BabblingParams {
    fn check_ref(&self) -> Result<()> {
        if !(1..=MAX_ROLLOUTS).contains(&self.rollouts) {
            return Err(Error::setting(
                "rollouts",
                self.rollouts,
                format!("an integer in [1, {MAX_ROLLOUTS}]"),
            ));
        }
        check::scale("sigma_task", self.sigma_task)?;
        if self.probes > MAX_PROBES {
            return Err(Error::setting(
                "probes",
                self.probes,
                format!("an integer in [0, {MAX_PROBES}]"),
            ));
        }
        Ok(())
    }
}

/// The babbler's state, enough to resume a run exactly (the components and settings are
/// rebuilt by the caller), including an episode that was asked but not yet told.
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct BabblerState<G, W, S = AroundSeed> {
    /// Episodes run.
    pub episode: u64,
    /// Episodes since the workspace model last grew.
    pub since_growth: u64,
    /// Episodes since a rollout was last learned.
    #[serde(default)]
    pub since_learned: u64,
    /// The run's random stream, where it stands.
    pub rng: BabbleRng,
    /// The inverse model.
    pub model: G,
    /// The workspace model.
    pub workspace: W,
    /// The proposal of an episode asked but not told.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pending: Option<Proposal>,
    /// The random stream before that ask (to withdraw the proposal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub pending_rng: Option<BabbleRng>,
    /// The exploration strategy, where it stands (absent in states saved before strategies
    /// could be chosen: the paper's, which keeps no state).
    #[serde(default)]
    pub strategy: S,
    /// The errors the probes measured (absent in states saved before probes, or before any
    /// measurement).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub errors: Option<ErrorMap>,
}

/// Runs skill babbling (Algorithm 1): the inverse model `G`, the workspace model `W` and the
/// exploration strategy `S` (the paper's by default; [`SkillBabblerBuilder::strategy`]).
///
/// Created by [`SkillBabbler::builder`]. Everything random draws from one generator seeded by
/// the builder's seed, in a fixed order, so a seed gives the same run on any number of
/// threads, whether driven by [`SkillBabbler::run`] or by hand through ask and tell. The
/// babbler does not hold the plant: [`SkillBabbler::run`] and [`SkillBabbler::step`] take it.
pub struct SkillBabbler<G, W, S = AroundSeed> {
    model: G,
    workspace: W,
    strategy: S,
    selection: Box<dyn SeedSelection>,
    noise: Box<dyn ExplorationNoise>,
    criteria: Vec<Box<dyn Criterion>>,
    params: Valid<BabblingParams>,
    bounds: Option<ActionBounds>,
    outcome_bounds: Option<ActionBounds>,
    rng: BabbleRng,
    episode: u64,
    since_growth: u64,
    since_learned: u64,
    x_ini: Vec<f64>,
    y_ini: Vec<f64>,
    samples: Samples,
    pending: Option<Proposal>,
    /// The random stream as it stood before the pending ask, for [`SkillBabbler::withdraw`].
    pending_rng: Option<BabbleRng>,
    errors: ErrorMap,
}

/// Assembles a [`SkillBabbler`] from its components; see [`SkillBabbler::builder`].
pub struct SkillBabblerBuilder<L, W, S = AroundSeed> {
    learner: L,
    workspace: W,
    strategy: S,
    selection: Box<dyn SeedSelection>,
    noise: Box<dyn ExplorationNoise>,
    criteria: Vec<Box<dyn Criterion>>,
    params: Result<Valid<BabblingParams>>,
    bounds: Option<ActionBounds>,
    outcome_bounds: Option<ActionBounds>,
    seed: u64,
    point_dim: Option<usize>,
}

impl<G: InverseModel, W: WorkspaceModel> SkillBabbler<G, W, AroundSeed> {
    /// Starts assembling a babbler with its loop settings (checked here or not yet: then
    /// when it starts, the error naming the setting), a learner that creates the inverse
    /// model, the (empty) workspace model and the exploration noise in action space. Finish
    /// with [`SkillBabblerBuilder::start_on`] (a plant executes the demonstration) or
    /// [`SkillBabblerBuilder::start`] (its outcome is given).
    pub fn builder<L: Learner<Model = G>>(
        params: impl IntoValid<BabblingParams>,
        learner: L,
        workspace: W,
        noise: impl ExplorationNoise + 'static,
    ) -> SkillBabblerBuilder<L, W> {
        SkillBabblerBuilder {
            learner,
            workspace,
            strategy: AroundSeed,
            selection: Box::new(InverseAge),
            noise: Box::new(noise),
            criteria: Vec::new(),
            params: params.into_valid(),
            bounds: None,
            outcome_bounds: None,
            seed: 0,
            point_dim: None,
        }
    }
}

impl<L: Learner, W: WorkspaceModel, S: Strategy> SkillBabblerBuilder<L, W, S> {
    /// Replaces the exploration strategy (default: the paper's, [`AroundSeed`]).
    pub fn strategy<S2: Strategy>(self, strategy: S2) -> SkillBabblerBuilder<L, W, S2> {
        SkillBabblerBuilder {
            learner: self.learner,
            workspace: self.workspace,
            strategy,
            selection: self.selection,
            noise: self.noise,
            criteria: self.criteria,
            params: self.params,
            bounds: self.bounds,
            outcome_bounds: self.outcome_bounds,
            seed: self.seed,
            point_dim: self.point_dim,
        }
    }

    /// Adds a weighting criterion, multiplied with the efficiency criterion (5).
    pub fn criterion(mut self, criterion: impl Criterion + 'static) -> Self {
        self.criteria.push(Box::new(criterion));
        self
    }

    /// Adds several weighting criteria, in order.
    pub fn criteria(mut self, criteria: impl IntoIterator<Item = Box<dyn Criterion>>) -> Self {
        self.criteria.extend(criteria);
        self
    }

    /// Where the outcome stacks points of `point_dim` values (via points), the probes measure
    /// the error per point, as the evaluation does (default: over the whole outcome).
    pub fn point_dim(mut self, point_dim: Option<usize>) -> Self {
        self.point_dim = point_dim;
        self
    }

    /// Seed of the run's random stream (default 0).
    pub fn seed(mut self, seed: u64) -> Self {
        self.seed = seed;
        self
    }

    /// Replaces the seed-selection rule (default: inverse age (7)).
    pub fn seed_selection(mut self, selection: impl SeedSelection + 'static) -> Self {
        self.selection = Box::new(selection);
        self
    }

    /// Box constraints that every proposed action is clipped to (default: the plant's in
    /// [`SkillBabblerBuilder::start_on`], none in [`SkillBabblerBuilder::start`]).
    pub fn bounds(mut self, bounds: ActionBounds) -> Self {
        self.bounds = Some(bounds);
        self
    }

    /// The box that valid outcomes lie in (default: the plant's in
    /// [`SkillBabblerBuilder::start_on`], none in [`SkillBabblerBuilder::start`]): an outcome
    /// outside it is a failed execution, counted invalid and never learned.
    pub fn outcome_bounds(mut self, bounds: ActionBounds) -> Self {
        self.outcome_bounds = Some(bounds);
        self
    }

    /// Executes the demonstration's action `y_ini` (length N) on `plant`, clipped to its
    /// bounds, and starts the babbler on it (Algorithm 1, lines 1-2).
    pub fn start_on<P: Plant + ?Sized>(
        mut self,
        plant: &P,
        mut y_ini: Vec<f64>,
    ) -> Result<SkillBabbler<L::Model, W, S>> {
        let (n, m) = (plant.action_dim(), plant.outcome_dim());
        check::at_least("action dimension", n, 1)?;
        check::at_least("outcome dimension", m, 1)?;
        if y_ini.len() != n {
            return Err(Error::dimension("initial action", n, y_ini.len()));
        }
        check::finite("initial action", &y_ini)?;
        if self.bounds.is_none() {
            self.bounds = plant.action_bounds().cloned();
        }
        if self.outcome_bounds.is_none() {
            self.outcome_bounds = plant.outcome_bounds().cloned();
        }
        if let Some(b) = &self.bounds {
            b.clip(&mut y_ini);
        }
        let x_ini = plant
            .rollout_batch(&y_ini, false)?
            .into_iter()
            .next()
            .map(|r| r.outcome)
            .unwrap_or_default();
        if x_ini.len() != m {
            return Err(Error::OutcomeDimension {
                rollout: 0,
                expected: m,
                got: x_ini.len(),
            });
        }
        self.start(Demonstration::new(y_ini, x_ini))
    }

    /// Starts the babbler on the demonstration (its action `y_ini`, length N, and observed
    /// outcome `x_ini`, length M): checks the settings, then initialises both models on it
    /// (Algorithm 1, lines 1-2).
    pub fn start(self, demo: Demonstration) -> Result<SkillBabbler<L::Model, W, S>> {
        let params = self.params?;
        let Demonstration {
            action: mut y_ini,
            outcome: x_ini,
        } = demo;
        let (n, m) = (y_ini.len(), x_ini.len());
        check::at_least("initial action dimension", n, 1)?;
        check::at_least("initial outcome dimension", m, 1)?;
        if let Some(d) = self.noise.dim().filter(|&d| d != n) {
            return Err(Error::dimension("exploration noise", n, d));
        }
        check::finite("initial action", &y_ini)?;
        if let Some(b) = &self.bounds {
            if b.dim() != n {
                return Err(Error::dimension("action bounds", n, b.dim()));
            }
            b.clip(&mut y_ini);
        }
        if x_ini.iter().any(|v| !v.is_finite())
            || self
                .outcome_bounds
                .as_ref()
                .is_some_and(|b| !b.contains(&x_ini))
        {
            return Err(Error::InvalidStart(x_ini));
        }
        if let Some(b) = self.outcome_bounds.as_ref().filter(|b| b.dim() != m) {
            return Err(Error::dimension("outcome bounds", m, b.dim()));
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
        let mut strategy = self.strategy;
        strategy.start(&Setup {
            initial_outcome: &x_ini,
            initial_action: &y_ini,
            bounds: self.bounds.as_ref(),
            outcome_bounds: self.outcome_bounds.as_ref(),
        })?;
        // The workspace model's radius, or where it has none, σ_tsk = 0.75 γ (Sect. 4).
        let gamma = workspace.radius().unwrap_or(params.sigma_task / 0.75);
        let errors = ErrorMap::new(m, gamma, self.point_dim)?.with_neighbours(params.probes);
        let mut rng = BabbleRng::seed_from_u64(self.seed);
        let demo = Demonstration::new(y_ini, x_ini);
        let model = self.learner.init(&demo, &mut rng)?;
        let Demonstration {
            action: y_ini,
            outcome: x_ini,
        } = demo;
        if model.input_dim() != m || model.output_dim() != n {
            return Err(Error::IncompatibleState(format!(
                "the learner made a {}→{} model for a {m}→{n} task",
                model.input_dim(),
                model.output_dim()
            )));
        }
        Ok(SkillBabbler {
            model,
            workspace,
            strategy,
            selection: self.selection,
            noise: self.noise,
            criteria: self.criteria,
            params,
            bounds: self.bounds,
            outcome_bounds: self.outcome_bounds,
            rng,
            episode: 0,
            since_growth: 0,
            since_learned: 0,
            x_ini,
            y_ini,
            samples: Samples::new(m, n),
            pending: None,
            pending_rng: None,
            errors,
        })
    }
}

impl<G: InverseModel, W: WorkspaceModel, S: Strategy> SkillBabbler<G, W, S> {
    /// Dimension N of actions.
    pub fn action_dim(&self) -> usize {
        self.y_ini.len()
    }

    /// Dimension M of outcomes (task space).
    pub fn outcome_dim(&self) -> usize {
        self.x_ini.len()
    }

    /// Explores (Algorithm 1, lines 4-7): picks the seed prototype, draws R targets around it
    /// and proposes the actions to execute for them.
    ///
    /// The proposal stays pending until [`SkillBabbler::tell`]; asking again before that
    /// returns the same proposal, and a checkpoint taken in between keeps it.
    ///
    /// ```
    /// use skill_babbling::core::{
    ///     BabblingParams, Demonstration, GaussianNoise, Prototypes, Rollout, SkillBabbler,
    /// };
    /// use skill_babbling::learners::ElmParams;
    ///
    /// // A 2-joint arm with unit links: the hand's position.
    /// let arm = |q: &[f64]| vec![q[0].cos() + (q[0] + q[1]).cos(), q[0].sin() + (q[0] + q[1]).sin()];
    /// let mut b = SkillBabbler::builder(
    ///     BabblingParams::new(5, 0.075),
    ///     ElmParams::default(),
    ///     Prototypes::new(2, 0.1)?,
    ///     GaussianNoise::isotropic(0.1)?,
    /// )
    /// .seed(3)
    /// .start(Demonstration::new(vec![0.5, 1.0], arm(&[0.5, 1.0])))?;
    /// let p = b.ask();
    /// assert_eq!((p.actions.rows(), p.actions.cols()), (5, 2)); // R × N
    /// assert_eq!(b.ask().actions, p.actions, "pending until told");
    /// # Ok::<(), skill_babbling::Error>(())
    /// ```
    pub fn ask(&mut self) -> Proposal {
        self.propose().clone()
    }

    /// The pending proposal, drawn first if there is none: [`SkillBabbler::ask`] without the
    /// copy, for the babbler's own loop.
    fn propose(&mut self) -> &Proposal {
        if self.pending.is_none() {
            self.pending = Some(self.draw());
        }
        self.pending.as_ref().expect("set above")
    }

    /// Draws a new proposal (lines 4-7) from the strategy, remembering the random stream
    /// before it.
    fn draw(&mut self) -> Proposal {
        let start = Instant::now();
        self.pending_rng = Some(self.rng.clone());
        let explore = Explore {
            model: &self.model,
            workspace: &self.workspace,
            selection: &*self.selection,
            noise: &*self.noise,
            rollouts: self.params.rollouts,
            sigma_task: self.params.sigma_task,
            bounds: self.bounds.as_ref(),
            outcome_bounds: self.outcome_bounds.as_ref(),
            initial_outcome: &self.x_ini,
            initial_action: &self.y_ini,
            episode: self.episode + 1,
        };
        let draft = self.strategy.propose(&explore, &mut self.rng);
        if let Some(i) = draft.seed_index {
            self.workspace.visit(i);
        }
        let mut actions = draft.actions;
        if let Some(b) = &self.bounds {
            for i in 0..actions.rows() {
                b.clip(actions.row_mut(i));
            }
        }
        Proposal {
            episode: self.episode + 1,
            seed_index: draft.seed_index,
            seed: draft.seed,
            seed_action: draft.seed_action,
            targets: draft.targets,
            actions,
            elapsed: start.elapsed(),
        }
    }

    /// Withdraws the pending proposal (a plant or a criterion that failed): the babbler returns
    /// to exactly where it was before that `ask`, its random stream and the seed's age
    /// included. Returns whether there was a proposal to withdraw.
    pub fn withdraw(&mut self) -> bool {
        let Some(p) = self.pending.take() else {
            return false;
        };
        if let Some(i) = p.seed_index {
            self.workspace.unvisit(i);
        }
        self.strategy.withdraw();
        if let Some(rng) = self.pending_rng.take() {
            self.rng = rng;
        }
        true
    }

    /// The proposal asked but not yet told, if any.
    pub fn pending(&self) -> Option<&Proposal> {
        self.pending.as_ref()
    }

    /// Adapts (Algorithm 1, lines 8-16) to what the pending proposal's actions produced: weighs
    /// the rollouts, learns them and updates the workspace model.
    ///
    /// `rollouts` holds one rollout per proposed action, in order. Without a pending proposal,
    /// or with the wrong number of rollouts or an outcome of the wrong length, it is an error
    /// that changes nothing.
    ///
    /// ```
    /// use skill_babbling::core::{
    ///     BabblingParams, Demonstration, GaussianNoise, Prototypes, Rollout, SkillBabbler,
    /// };
    /// use skill_babbling::learners::ElmParams;
    ///
    /// // A 2-joint arm with unit links: the hand's position.
    /// let arm = |q: &[f64]| vec![q[0].cos() + (q[0] + q[1]).cos(), q[0].sin() + (q[0] + q[1]).sin()];
    /// let mut b = SkillBabbler::builder(
    ///     BabblingParams::new(5, 0.075),
    ///     ElmParams::default(),
    ///     Prototypes::new(2, 0.1)?,
    ///     GaussianNoise::isotropic(0.1)?,
    /// )
    /// .seed(3)
    /// .start(Demonstration::new(vec![0.5, 1.0], arm(&[0.5, 1.0])))?;
    /// let p = b.ask();
    /// let rollouts = p.actions.iter().map(|q| Rollout::outcome(arm(q))).collect();
    /// let report = b.tell(rollouts)?;
    /// assert_eq!((report.episode, b.episode()), (1, 1));
    /// assert!(b.tell(Vec::new()).is_err(), "nothing pending: an error that changes nothing");
    /// # Ok::<(), skill_babbling::Error>(())
    /// ```
    pub fn tell(&mut self, rollouts: Vec<Rollout>) -> Result<EpisodeReport> {
        let start = Instant::now();
        let m = self.outcome_dim();
        let Some(p) = &self.pending else {
            return Err(Error::IncompatibleState(
                "tell without a pending ask: call ask() first".into(),
            ));
        };
        let r = p.actions.rows();
        if rollouts.len() != r {
            return Err(Error::dimension("rollouts told", r, rollouts.len()));
        }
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
            .zip(p.actions.iter())
            .map(|(ro, y)| {
                ro.outcome.iter().chain(y).all(|v| v.is_finite())
                    && self
                        .outcome_bounds
                        .as_ref()
                        .is_none_or(|b| b.contains(&ro.outcome))
            })
            .collect();
        // Weighing changes nothing, so a criterion's error leaves the proposal pending.
        let weights = self.weigh(&p.view(&rollouts, &valid))?;
        let p = self.pending.take().expect("checked above");
        self.pending_rng = None;

        self.samples.clear();
        for i in (0..r).filter(|&i| weights[i] > 0.0) {
            self.samples
                .push(&rollouts[i].outcome, p.actions.row(i), weights[i]);
        }
        if !self.samples.is_empty() {
            self.model.learn(&self.samples);
            if !self.model.is_finite() {
                return Err(Error::Diverged {
                    episode: self.episode + 1,
                });
            }
        }
        let added: Vec<usize> = (0..r)
            .filter(|&i| weights[i] > 0.0 && self.workspace.integrate(&rollouts[i].outcome))
            .collect();
        self.strategy.observe(&Told {
            view: &p.view(&rollouts, &valid),
            weights: &weights,
            workspace: &self.workspace,
            seed_index: p.seed_index,
            added: &added,
        });

        self.episode += 1;
        self.since_growth = if added.is_empty() {
            self.since_growth + 1
        } else {
            0
        };
        self.since_learned = if self.samples.is_empty() {
            self.since_learned + 1
        } else {
            0
        };
        Ok(EpisodeReport {
            episode: self.episode,
            seed_index: p.seed_index,
            seed: p.seed,
            targets: p.targets,
            actions: p.actions,
            rollouts,
            learned: self.samples.len(),
            weights,
            added,
            prototypes: self.workspace.len(),
            invalid: valid.iter().filter(|v| !**v).count(),
            elapsed: p.elapsed + start.elapsed(),
            plant_elapsed: None,
        })
    }

    /// [`SkillBabbler::tell`] with outcomes only: `outcomes` R × M, and optionally whether
    /// each execution kept the plant's constraints (default: all did).
    pub fn tell_outcomes(
        &mut self,
        outcomes: &Rows,
        feasible: Option<&[bool]>,
    ) -> Result<EpisodeReport> {
        if let Some(f) = feasible.filter(|f| f.len() != outcomes.rows()) {
            return Err(Error::dimension("feasible flags", outcomes.rows(), f.len()));
        }
        let rollouts = outcomes
            .iter()
            .enumerate()
            .map(|(i, x)| Rollout {
                feasible: feasible.is_none_or(|f| f[i]),
                ..Rollout::outcome(x.to_vec())
            })
            .collect();
        self.tell(rollouts)
    }

    /// One whole episode on `plant`: ask, execute all R actions in one batch, tell.
    pub fn step<P: Plant + ?Sized>(&mut self, plant: &P) -> Result<EpisodeReport> {
        let parallel = self.params.parallel;
        let actions = self.propose().actions.as_slice();
        let start = Instant::now();
        let rollouts = plant.rollout_batch(actions, parallel)?;
        let plant_elapsed = start.elapsed();
        let mut report = self.tell(rollouts)?;
        report.plant_elapsed = Some(plant_elapsed);
        Ok(report)
    }

    /// The targets that [`SkillBabbler::calibrate`] probes: for each prototype, the prototype
    /// and `probes − 1` targets about γ/2 from it (at least one per prototype), P·probes × M.
    pub fn calibration_targets(&self) -> Rows {
        calibration_targets(
            &self.workspace,
            self.errors.gamma(),
            self.params.probes.max(1),
        )
    }

    /// Measures the skill as it is now: executes `g(x*)`, unperturbed and clipped to the
    /// bounds, for every [`SkillBabbler::calibration_targets`] in one batch on `plant`, and
    /// keeps the errors for [`SkillBabbler::expected_error`] (replacing earlier ones).
    /// [`SkillBabbler::run`] calls it when a run ends; nothing is learned from it, so the run
    /// goes on as it would have without. Returns how many probes were measured.
    pub fn calibrate<P: Plant + ?Sized>(&mut self, plant: &P) -> Result<usize> {
        let targets = self.calibration_targets();
        let actions = self.predict(&targets)?;
        let rollouts = plant.rollout_batch(actions.as_slice(), self.params.parallel)?;
        let outcomes = outcome_rows(&rollouts, self.outcome_dim())?;
        self.calibrate_with(&targets, &outcomes)
    }

    /// [`SkillBabbler::calibrate`] for a loop of its own: `targets` (K × M, e.g. the
    /// [`SkillBabbler::calibration_targets`]) and what executing the model's actions for them
    /// reached, `outcomes` (K × M; a non-finite row is a failed execution, left out). Replaces
    /// the measured errors; returns how many were measured.
    pub fn calibrate_with(&mut self, targets: &Rows, outcomes: &Rows) -> Result<usize> {
        let m = self.outcome_dim();
        if targets.cols() != m || outcomes.cols() != m {
            return Err(Error::dimension(
                "calibration targets and outcomes (columns)",
                m,
                targets.cols().max(outcomes.cols()),
            ));
        }
        if targets.rows() != outcomes.rows() {
            return Err(Error::dimension(
                "calibration outcomes (rows)",
                targets.rows(),
                outcomes.rows(),
            ));
        }
        check::finite("calibration targets", targets.as_slice())?;
        let mut errors = self.errors.emptied();
        for (x, o) in targets.iter().zip(outcomes.iter()) {
            errors.push(x, o, self.episode);
        }
        let measured = errors.len();
        self.errors = errors;
        Ok(measured)
    }

    /// The errors the last calibration measured.
    pub fn error_map(&self) -> &ErrorMap {
        &self.errors
    }

    /// The errors the last calibration measured, if it measured the model as it is now (no
    /// episode since): what an evaluation may compare with the errors it measures.
    pub fn current_error_map(&self) -> Option<&ErrorMap> {
        (self.errors.measured_at() == Some(self.episode)).then_some(&self.errors)
    }

    /// The error expected when the skill is asked for `x` (length M), task-space units:
    /// measured nearby by the probes, plus the distance beyond the explored workspace
    /// ([`ErrorMap::expected_error`]). `None` before the first probe, or if `x` has the
    /// wrong length.
    pub fn expected_error(&self, x: &[f64]) -> Option<f64> {
        self.errors.expected_error(x, self.workspace.distance(x))
    }

    /// The combined weights (5): the strategy's weight (the paper's: efficiency) times all
    /// criteria, 0 for invalid rollouts.
    fn weigh(&self, view: &EpisodeView<'_>) -> Result<Vec<f64>> {
        let r = view.len();
        let mut weights: Vec<f64> = view
            .valid
            .iter()
            .map(|&v| if v { 1.0 } else { 0.0 })
            .collect();
        let mut scratch = vec![0.0; r];
        // NaN fails `s > 0`: a broken criterion silences a rollout instead of poisoning it.
        let mut apply = |scratch: &[f64]| {
            for (w, s) in weights.iter_mut().zip(scratch) {
                *w = if *s > 0.0 && s.is_finite() {
                    *w * s
                } else {
                    0.0
                };
            }
        };
        self.strategy.weigh(view, &mut scratch)?;
        apply(&scratch);
        for criterion in &self.criteria {
            criterion.weigh(view, &mut scratch)?;
            apply(&scratch);
        }
        Ok(weights)
    }

    /// Runs episodes on `plant` until `stop` says so or an observer returns [`Control::Stop`].
    ///
    /// ```
    /// use skill_babbling::core::{
    ///     BabblingParams, Control, EpisodeReport, Frequency, GaussianNoise, Observer, Observers,
    ///     Plant, Prototypes, Rollout, SkillBabbler, StopReason, StopRule, WorkspaceModel,
    /// };
    /// use skill_babbling::learners::ElmParams;
    ///
    /// struct Arm;
    /// impl Plant for Arm {
    ///     fn action_dim(&self) -> usize { 2 }
    ///     fn outcome_dim(&self) -> usize { 2 }
    ///     fn rollout(&self, q: &[f64]) -> Rollout {
    ///         let (a, b) = (q[0], q[0] + q[1]);
    ///         Rollout::outcome(vec![a.cos() + b.cos(), a.sin() + b.sin()])
    ///     }
    /// }
    ///
    /// let mut b = SkillBabbler::builder(
    ///     BabblingParams::new(10, 0.075),
    ///     ElmParams::default(),
    ///     Prototypes::new(2, 0.1)?,
    ///     GaussianNoise::isotropic(0.1)?,
    /// )
    /// .start_on(&Arm, vec![0.5, 1.0])?;
    /// // An observer: it records the latest episode it was called for.
    /// struct Count(u64);
    /// impl<G, W> Observer<SkillBabbler<G, W>> for Count {
    ///     fn episode(&mut self, _: &SkillBabbler<G, W>, r: &EpisodeReport) -> skill_babbling::Result<Control> {
    ///         self.0 = r.episode;
    ///         Ok(Control::Continue)
    ///     }
    /// }
    /// let mut count = Count(0);
    /// let reason = b.run(
    ///     &Arm,
    ///     &StopRule::after(300),
    ///     &mut Observers::new().with(&mut count, Frequency::Every(10)),
    /// )?;
    /// assert_eq!((reason, count.0, b.episode()), (StopReason::Budget, 300, 300));
    /// assert!(b.workspace().len() > 5);
    /// # Ok::<(), skill_babbling::Error>(())
    /// ```
    pub fn run<P: Plant + ?Sized>(
        &mut self,
        plant: &P,
        stop: &StopRule,
        observers: &mut Observers<'_, Self>,
    ) -> Result<StopReason> {
        observers.start(self)?;
        let reason = loop {
            if stop.max_episodes.is_some_and(|max| self.episode >= max) {
                break StopReason::Budget;
            }
            if let Some(limit) = stop.idle_limit.filter(|&l| self.since_learned >= l) {
                return Err(Error::NothingLearned { episodes: limit });
            }
            if stop.patience.is_some_and(|p| self.since_growth >= p) {
                break StopReason::Converged;
            }
            let report = self.step(plant)?;
            match observers.episode(self, &report)? {
                Control::Continue => {}
                Control::Stop => break StopReason::Observer,
                Control::Plateau => break StopReason::Plateau,
            }
        };
        // An interrupted run is measured when it is resumed and ends.
        if reason != StopReason::Observer && self.params.probes > 0 {
            self.calibrate(plant)?;
        }
        observers.finish(self, reason)?;
        Ok(reason)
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

    /// The box every proposed action is clipped to, if any.
    pub fn bounds(&self) -> Option<&ActionBounds> {
        self.bounds.as_ref()
    }

    /// Names of the weighting criteria in use, the strategy's own weight (the paper's:
    /// efficiency) first.
    pub fn criteria(&self) -> Vec<&str> {
        std::iter::once(self.strategy.weighting())
            .chain(self.criteria.iter().map(|c| c.name()))
            .collect()
    }

    /// The exploration strategy, where it stands.
    pub fn strategy(&self) -> &S {
        &self.strategy
    }

    /// Episodes run so far.
    pub fn episode(&self) -> u64 {
        self.episode
    }

    /// Episodes since the workspace model last grew.
    pub fn since_growth(&self) -> u64 {
        self.since_growth
    }

    /// The demonstration's outcome `x_ini` (length M).
    pub fn initial_outcome(&self) -> &[f64] {
        &self.x_ini
    }

    /// The demonstration `y_ini` (length N, clipped to the bounds).
    pub fn initial_action(&self) -> &[f64] {
        &self.y_ini
    }

    /// `g(x)` for every row of `targets` (K × M), clipped to the bounds: K × N actions.
    pub fn predict(&self, targets: &Rows) -> Result<Rows> {
        predict_clipped(&self.model, self.bounds.as_ref(), targets)
    }

    /// Everything needed to resume this run later.
    pub fn state(&self) -> BabblerState<G, W, S>
    where
        G: Clone,
        W: Clone,
        S: Clone,
    {
        BabblerState {
            episode: self.episode,
            since_growth: self.since_growth,
            since_learned: self.since_learned,
            rng: self.rng.clone(),
            model: self.model.clone(),
            workspace: self.workspace.clone(),
            pending: self.pending.clone(),
            pending_rng: self.pending_rng.clone(),
            strategy: self.strategy.clone(),
            errors: (!self.errors.is_empty()).then(|| self.errors.clone()),
        }
    }

    /// Continues from a saved state, which must fit this babbler's dimensions.
    pub fn restore(&mut self, state: BabblerState<G, W, S>) -> Result<()> {
        state.model.check()?;
        state.workspace.check()?;
        let (m, n) = (self.outcome_dim(), self.action_dim());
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
        if state.workspace.is_empty() {
            return Err(Error::IncompatibleState(
                "saved workspace model holds no prototype".into(),
            ));
        }
        if let Some(p) = &state.pending {
            let r = self.params.rollouts;
            if p.targets.rows() != r
                || p.targets.cols() != m
                || p.actions.rows() != r
                || p.actions.cols() != n
                || p.seed.len() != m
                || p.seed_action.len() != n
                || p.episode != state.episode + 1
                || p.seed_index.is_some_and(|i| i >= state.workspace.len())
            {
                return Err(Error::IncompatibleState(
                    "saved pending proposal does not fit the run".into(),
                ));
            }
        }
        state.strategy.check_state(n, m)?;
        if let Some(errors) = &state.errors {
            errors.check()?;
            if errors.dim() != m {
                return Err(Error::IncompatibleState(
                    "saved error map does not fit the run".into(),
                ));
            }
        }
        self.episode = state.episode;
        self.since_growth = state.since_growth;
        self.since_learned = state.since_learned;
        self.rng = state.rng;
        self.model = state.model;
        self.workspace = state.workspace;
        self.pending = state.pending;
        self.pending_rng = state.pending_rng;
        self.strategy = state.strategy;
        self.errors = match state.errors {
            Some(errors) => errors,
            None => self.errors.emptied(),
        };
        Ok(())
    }

    /// Takes the learned models out of the babbler.
    pub fn into_models(self) -> (G, W) {
        (self.model, self.workspace)
    }
}

/// The outcomes of `rollouts` as rows of `m` values; an error naming the first of another
/// length.
fn outcome_rows(rollouts: &[Rollout], m: usize) -> Result<Rows> {
    let mut out = Rows::with_cols(m);
    for (i, r) in rollouts.iter().enumerate() {
        if r.outcome.len() != m {
            return Err(Error::OutcomeDimension {
                rollout: i,
                expected: m,
                got: r.outcome.len(),
            });
        }
        out.push(&r.outcome);
    }
    Ok(out)
}

/// For each prototype of `workspace`, the prototype and `per_prototype − 1` targets drawn
/// about `gamma`/2 from it (Gaussian, σ = γ/2 per coordinate), P·per_prototype × M. The draws
/// come from a stream seeded by the prototype's index alone, so the same workspace gives the
/// same targets whatever the run's history.
pub fn calibration_targets<W: WorkspaceModel + ?Sized>(
    workspace: &W,
    gamma: f64,
    per_prototype: usize,
) -> Rows {
    use rand_distr::{Distribution, Normal};
    let m = workspace.dim();
    let mut out = Rows::with_cols(m);
    let Ok(spread) = Normal::new(0.0, gamma / 2.0) else {
        return out;
    };
    let mut x = vec![0.0; m];
    for i in 0..workspace.len() {
        let centre = workspace.prototype(i);
        out.push(centre);
        let mut rng = BabbleRng::seed_from_u64(CALIBRATION_STREAM ^ i as u64);
        for _ in 1..per_prototype {
            for (v, &c) in x.iter_mut().zip(centre) {
                *v = c + spread.sample(&mut rng);
            }
            out.push(&x);
        }
    }
    out
}

/// Seeds the calibration targets' draws (with the prototype's index).
const CALIBRATION_STREAM: u64 = 0x6361_6c69_6272_6174;

/// `g(x)` for every row of `targets` (K × M), clipped to `bounds`: K × N actions.
pub fn predict_clipped<G: InverseModel + ?Sized>(
    model: &G,
    bounds: Option<&ActionBounds>,
    targets: &Rows,
) -> Result<Rows> {
    if targets.cols() != model.input_dim() {
        return Err(Error::dimension(
            "targets (columns)",
            model.input_dim(),
            targets.cols(),
        ));
    }
    check::finite("targets", targets.as_slice())?;
    let mut out = Rows::zeros(targets.rows(), model.output_dim());
    for (i, x) in targets.iter().enumerate() {
        let y = out.row_mut(i);
        model.predict_into(x, y);
        if let Some(b) = bounds {
            b.clip(y);
        }
    }
    Ok(out)
}
