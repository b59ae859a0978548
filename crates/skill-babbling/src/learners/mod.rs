//! The paper's inverse-model learners (Appendix), and a hybrid of the two (docs/design.md §2).

pub mod elm;
pub mod hybrid;
pub mod llm;

pub use elm::{Elm, ElmParams, InputScaling, RlsRule, RlsUpdate};
pub use hybrid::{Hybrid, HybridLearner, HybridParams, ResidualGate};
pub use llm::{Llm, LlmParams};
pub mod any;

pub use any::{AnyLearner, AnyModel, Babbler, LearnerKind};
