//! Skill babbling: autonomous exploration of parameterized motor skills from a single
//! demonstration (R. F. Reinhart, Autonomous Robots 2017).
//!
//! [`core`] holds Algorithm 1 and the traits of its components and knows no task;
//! [`learners`] the paper's inverse models; [`dmp`] movement primitives; [`evaluation`] the evaluator
//! of a run and the evaluation measures; [`tasks`] the paper's plants with their test sets;
//! [`experiments`] the harness: experiments as values, run folders, trials, scaling and saved
//! skills, for any registered task; [`paper`] the paper's own studies on top of it
//! (`skill-babbling reproduce`).
//!
//! # Quickstart: your own plant, driven through ask and tell
//!
//! A robot or a simulator that owns its control loop asks for an episode's actions, executes
//! them itself and tells the babbler what they produced:
//!
//! ```
//! use skill_babbling::core::{
//!     BabblingParams, Demonstration, GaussianNoise, Prototypes, Rows, SkillBabbler,
//!     WorkspaceModel,
//! };
//! use skill_babbling::learners::ElmParams;
//!
//! // The plant: a 2-joint planar arm with unit links; the outcome is the hand's position.
//! fn hand(q: &[f64]) -> [f64; 2] {
//!     let (a, b) = (q[0], q[0] + q[1]);
//!     [a.cos() + b.cos(), a.sin() + b.sin()]
//! }
//!
//! let gamma = 0.1;
//! let y_ini = vec![0.5, 1.0]; // the demonstration
//! let mut babbler = SkillBabbler::builder(
//!     BabblingParams::new(10, 0.75 * gamma), // R = 10, σ_tsk = 0.75 γ (checked at start)
//!     ElmParams::default(),
//!     Prototypes::new(2, gamma)?,
//!     GaussianNoise::isotropic(0.1)?, // σ_act in radians
//! )
//! .seed(1)
//! .start(Demonstration::new(y_ini.clone(), hand(&y_ini).to_vec()))?;
//!
//! for _ in 0..200 {
//!     let proposal = babbler.ask(); // proposal.actions: R × N
//!     let mut outcomes = Rows::with_cols(2);
//!     for q in proposal.actions.iter() {
//!         outcomes.push(&hand(q)); // executed by your robot
//!     }
//!     babbler.tell_outcomes(&outcomes, None)?;
//! }
//!
//! let target = Rows::new(2, vec![1.2, 1.0])?;
//! let q = babbler.predict(&target)?;
//! let reached = hand(q.row(0));
//! let error = ((reached[0] - 1.2).powi(2) + (reached[1] - 1.0).powi(2)).sqrt();
//! assert!(babbler.workspace().len() > 5 && error < 0.1, "error {error}");
//! # Ok::<(), skill_babbling::Error>(())
//! ```
//!
//! With a [`core::Plant`], [`core::SkillBabbler::run`] is that loop, with observers for
//! evaluation, logs and checkpoints; `experiments::Experiment` assembles the paper's
//! experiments.

#![warn(missing_docs)]
// The code whose soundness rests on a written proof (`unsafe`) stays in one module, `simd`,
// which allows it, so that it can be reviewed as a whole.
#![deny(unsafe_code)]
// Index loops mirror the paper's equations (sums over i, j, k) more plainly than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod core;
pub mod dmp;
pub mod error;
pub mod evaluation;
#[cfg(feature = "experiments")]
pub mod experiments;
pub mod learners;
#[cfg(feature = "experiments")]
pub mod paper;
#[allow(unsafe_code)]
mod simd;
pub mod strategies;
pub mod tasks;

pub use error::{Error, Result};

/// The babbler with any of the library's learners and strategies and the paper's workspace
/// model: one concrete type, without type parameters, for bindings and the harness.
pub type Babbler =
    core::SkillBabbler<learners::AnyModel, core::Prototypes, strategies::AnyStrategy>;
