//! Algorithm 1 and the traits of its components; this module knows no task.
//!
//! A run is assembled from a [`Plant`] (the forward model), a [`Learner`] that creates the
//! [`InverseModel`], a [`WorkspaceModel`] with its [`SeedSelection`], [`ExplorationNoise`] and
//! any number of extra [`Criterion`]s, and driven by [`SkillBabbler`].

mod babbler;
mod criteria;
mod exploration;
mod model;
mod plant;
mod workspace;

pub use babbler::{
    BabblerState, BabblingParams, Control, EpisodeReport, Observer, SkillBabbler,
    SkillBabblerBuilder, StopReason, StopRule,
};
pub use criteria::{
    Criterion, Direction, Efficiency, EpisodeView, Feasible, InRegion, Softmax, SoftmaxNorm,
};
pub use exploration::{ExplorationNoise, GaussianNoise};
pub use model::{InverseModel, Learner, Samples};
pub use plant::{ActionBounds, Plant, Rollout, Trajectory};
pub use workspace::{InverseAge, Prototypes, SeedSelection, WorkspaceModel};

/// The run's random generator: ChaCha8 gives the same stream on every platform.
pub type BabbleRng = rand_chacha::ChaCha8Rng;
