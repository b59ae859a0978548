//! Algorithm 1 and the traits of its components; this module knows no task.
//!
//! A run is assembled from a [`Learner`] that creates the [`InverseModel`], a
//! [`WorkspaceModel`] with its [`SeedSelection`], [`ExplorationNoise`] and any number of extra
//! [`Criterion`]s, with [`Valid`] [`BabblingParams`], and driven by [`SkillBabbler`]: by hand
//! through [`SkillBabbler::ask`] and [`SkillBabbler::tell`], or on a [`Plant`] (the forward
//! model) with [`Observers`], watched from outside by a [`Monitor`].

mod babbler;
mod confidence;
mod criteria;
mod episode;
mod evaluation;
mod exploration;
mod model;
mod monitor;
mod observer;
mod params;
mod plant;
mod rows;
mod strategy;
pub(crate) mod workspace;

pub use babbler::{
    BabblerState, BabblingParams, MAX_PROBES, MAX_ROLLOUTS, SkillBabbler, SkillBabblerBuilder,
    calibration_targets, predict_clipped,
};
pub use confidence::{ErrorMap, NEIGHBOURS, outcome_error};
pub use criteria::{
    Criterion, Direction, Efficiency, EpisodeView, Feasible, InRegion, Softmax, SoftmaxNorm,
};
pub use episode::{EpisodeReport, Proposal, StopReason, StopRule};
pub use evaluation::{ErrorStats, Evaluation, EvaluationLog, MetricKey, SetEvaluation};
pub use exploration::{ExplorationNoise, GaussianNoise};
pub use model::{Demonstration, InverseModel, Learner, Samples};
pub use monitor::{Monitor, Unwatched, Watch};
pub use observer::{Control, Frequency, Observer, Observers};
pub use params::{Check, IntoValid, Valid};
pub use plant::{ActionBounds, Plant, Rollout, Trajectory, batch_rows, rollout_each};
pub use rows::Rows;
pub use strategy::{AroundSeed, Draft, Explore, Setup, Strategy, Told};
pub use workspace::{InverseAge, Prototypes, SeedSelection, WorkspaceModel};

/// The run's random generator: ChaCha8 gives the same stream on every platform.
pub type BabbleRng = rand_chacha::ChaCha8Rng;
