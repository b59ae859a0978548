//! Evaluation of inverse models: the [`Evaluator`] that measures a run on fixed test sets every
//! k episodes, the reaching error and its statistics ([`metrics`]), and the coverage measures
//! ([`coverage`]).
//!
//! None of it trains a model or draws random numbers, so evaluating cannot change a run.

pub mod coverage;
mod evaluator;
pub mod metrics;

pub use crate::core::{Evaluation, EvaluationLog, MetricKey, SetEvaluation};
pub use evaluator::{ALPHA_PER_SPACING, Evaluator, REACHED, RolloutMetric, TestSet};
