//! How an episode explores: which targets it aims at, which actions it executes for them, how
//! its rollouts are weighted and what the strategy keeps of them. The paper's rule (Algorithm 1,
//! lines 4-7) is [`AroundSeed`]; the field's other ways of exploring live in
//! [`crate::strategies`].

use super::BabbleRng;
use super::criteria::{Criterion, Efficiency, EpisodeView};
use super::exploration::ExplorationNoise;
use super::model::InverseModel;
use super::plant::ActionBounds;
use super::rows::Rows;
use super::workspace::{SeedSelection, WorkspaceModel};
use crate::error::Result;
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// What a strategy sees when it proposes an episode: the models as they stand before the
/// episode, the babbler's components and settings.
pub struct Explore<'a> {
    /// The inverse model `g` before this episode's update (M → N).
    pub model: &'a dyn InverseModel,
    /// The workspace model (its prototypes in task-space units).
    pub workspace: &'a dyn WorkspaceModel,
    /// The babbler's seed-selection rule (the paper's: inverse age (7)).
    pub selection: &'a dyn SeedSelection,
    /// The babbler's exploration noise in action space.
    pub noise: &'a dyn ExplorationNoise,
    /// R: rollouts to propose.
    pub rollouts: usize,
    /// σ_tsk: the spread of targets around a seed, task-space units.
    pub sigma_task: f64,
    /// The box actions are clipped to after the proposal, if any (action units).
    pub bounds: Option<&'a ActionBounds>,
    /// The box valid outcomes lie in, if any (task-space units).
    pub outcome_bounds: Option<&'a ActionBounds>,
    /// The demonstration's outcome `x_ini` (length M).
    pub initial_outcome: &'a [f64],
    /// The demonstration's action `y_ini` (length N, clipped to the bounds).
    pub initial_action: &'a [f64],
    /// The number the proposed episode will have (1 for the first).
    pub episode: u64,
}

impl Explore<'_> {
    /// (M, N, R): the outcome and action dimensions and the rollouts to propose.
    pub fn sizes(&self) -> (usize, usize, usize) {
        (
            self.initial_outcome.len(),
            self.initial_action.len(),
            self.rollouts,
        )
    }
}

/// What a strategy learns of its task when the babbler starts.
#[derive(Clone, Copy, Debug)]
pub struct Setup<'a> {
    /// The demonstration's outcome `x_ini` (length M).
    pub initial_outcome: &'a [f64],
    /// The demonstration's action `y_ini` (length N, clipped to the bounds).
    pub initial_action: &'a [f64],
    /// The box actions are clipped to, if any (action units).
    pub bounds: Option<&'a ActionBounds>,
    /// The box valid outcomes lie in, if any (task-space units).
    pub outcome_bounds: Option<&'a ActionBounds>,
}

/// A strategy's proposal for one episode; the babbler clips the actions to its bounds.
#[derive(Clone, Debug, PartialEq)]
pub struct Draft {
    /// The prototype explored from, if the strategy explores from one: its age grows by one.
    pub seed_index: Option<usize>,
    /// The point the episode explores from (length M): the seed prototype, or the strategy's
    /// own reference (the previous outcome of a goal path, the demonstration).
    pub seed: Vec<f64>,
    /// The action at that point (length N): `g(seed)` or the action that reached it.
    pub seed_action: Vec<f64>,
    /// The targets `x*_i` aimed at, R × M (a strategy without targets repeats `seed`).
    pub targets: Rows,
    /// The actions to execute, R × N, before clipping.
    pub actions: Rows,
}

/// What an episode gave, shown to the strategy after the babbler has learned it.
pub struct Told<'a> {
    /// The episode as the criteria saw it.
    pub view: &'a EpisodeView<'a>,
    /// The combined weight of each rollout (length R; 0 for a rollout not learned).
    pub weights: &'a [f64],
    /// The workspace model after the episode.
    pub workspace: &'a dyn WorkspaceModel,
    /// The prototype the episode explored from, if any.
    pub seed_index: Option<usize>,
    /// The rollouts whose outcome became a new prototype, in the order they were added.
    pub added: &'a [usize],
}

/// An exploration strategy: proposes each episode's targets and actions, weighs what they
/// produced, and learns from the result what it needs for the next proposals.
///
/// Everything random draws from the `rng` it is given, so the run's seed fixes it. A strategy
/// changes its state only in [`Strategy::observe`] (or keeps what [`Strategy::propose`] changed
/// undoable by [`Strategy::withdraw`]), so that a withdrawn proposal leaves no trace; and it
/// is [`Serialize`], so that a checkpoint resumes it exactly.
pub trait Strategy: Send + Sync {
    /// The name used in files, flags and tables (kebab-case).
    fn name(&self) -> &str;

    /// Checks that the strategy can run on this task and prepares its state for it (called
    /// once when the babbler starts, not when it resumes from a checkpoint): an error names
    /// what is missing.
    fn start(&mut self, setup: &Setup<'_>) -> Result<()> {
        let _ = setup;
        Ok(())
    }

    /// Proposes the next episode's R targets and actions.
    fn propose(&mut self, explore: &Explore<'_>, rng: &mut BabbleRng) -> Draft;

    /// The name of the weight [`Strategy::weigh`] gives, as listed in reports.
    fn weighting(&self) -> &str {
        Efficiency.name()
    }

    /// The strategy's own weight of each rollout (the babbler multiplies it with the task's
    /// criteria and zeroes invalid rollouts): the paper's efficiency criterion (5) unless a
    /// strategy says otherwise.
    fn weigh(&self, episode: &EpisodeView<'_>, weights: &mut [f64]) -> Result<()> {
        Efficiency.weigh(episode, weights)
    }

    /// Takes note of what the last proposal produced (after the models learned it).
    fn observe(&mut self, told: &Told<'_>) {
        let _ = told;
    }

    /// Undoes what the pending [`Strategy::propose`] changed (the proposal was withdrawn).
    fn withdraw(&mut self) {}

    /// Checks that a state read from a checkpoint fits a task of action dimension `n` and
    /// outcome dimension `m`, so that a corrupted or foreign file is an error, not a panic
    /// in the next episode.
    fn check_state(&self, n: usize, m: usize) -> Result<()> {
        let _ = (n, m);
        Ok(())
    }
}

/// The paper's exploration (Algorithm 1, lines 4-7): a seed prototype by the babbler's seed
/// selection, R targets `x*_i ~ N(x_seed, σ_tsk² I)` and the actions `g(x*_i)` plus the
/// babbler's exploration noise. It keeps no state of its own.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
pub struct AroundSeed;

impl AroundSeed {
    /// The paper's proposal, for strategies that change only part of it: the seed
    /// `seed_index` and the noise `noise`.
    pub fn propose_with(
        explore: &Explore<'_>,
        seed_index: usize,
        noise: &dyn ExplorationNoise,
        rng: &mut BabbleRng,
    ) -> Draft {
        let (m, n, r) = explore.sizes();
        let seed = explore.workspace.prototype(seed_index).to_vec();
        let mut targets = Rows::zeros(r, m);
        for i in 0..r {
            for (t, &c) in targets.row_mut(i).iter_mut().zip(&seed) {
                let z: f64 = StandardNormal.sample(rng);
                *t = c + explore.sigma_task * z;
            }
        }
        // The seed's and the R targets' predictions in one batch (they draw nothing, and a
        // row's prediction does not depend on its batch), then the noise in row order. A
        // lone prediction waits on its sums' latency: batched, the seed's cost little.
        let mut xs = Vec::with_capacity((r + 1) * m);
        xs.extend_from_slice(&seed);
        xs.extend_from_slice(targets.as_slice());
        let mut ys = vec![0.0; (r + 1) * n];
        explore.model.predict_rows_into(&xs, &mut ys);
        let seed_action = ys[..n].to_vec();
        let mut actions = Rows::zeros(r, n);
        actions.as_mut_slice().copy_from_slice(&ys[n..]);
        for i in 0..r {
            noise.perturb(actions.row_mut(i), rng);
        }
        Draft {
            seed_index: Some(seed_index),
            seed,
            seed_action,
            targets,
            actions,
        }
    }
}

impl Strategy for AroundSeed {
    fn name(&self) -> &str {
        "skill-babbling"
    }

    fn propose(&mut self, explore: &Explore<'_>, rng: &mut BabbleRng) -> Draft {
        let seed_index = explore.selection.select(explore.workspace, rng);
        AroundSeed::propose_with(explore, seed_index, explore.noise, rng)
    }
}
