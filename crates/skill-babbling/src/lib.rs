//! Skill babbling: autonomous exploration of parameterized motor skills from a single
//! demonstration (R. F. Reinhart, Autonomous Robots 2017).
//!
//! [`core`] holds Algorithm 1 and the traits of its components and knows no task;
//! [`learners`] the paper's inverse models; [`tasks`] the paper's plants with their test sets;
//! [`evaluation`] the evaluator of a run and the evaluation measures.

// Index loops mirror the paper's equations (sums over i, j, k) more plainly than iterator chains.
#![allow(clippy::needless_range_loop)]

pub mod core;
pub mod dmp;
pub mod error;
pub mod evaluation;
pub mod learners;
pub mod tasks;

pub use error::{Error, Result};
