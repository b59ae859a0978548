//! The paper's inverse-model learners (Appendix).

pub mod elm;
pub mod llm;

pub use elm::{Elm, ElmParams, InputScaling, RlsRule, RlsUpdate};
pub use llm::{Llm, LlmParams};
pub mod any;

pub use any::{AnyLearner, AnyModel, Babbler, LearnerKind};
