//! Any of the library's learners behind one type, so that a run, its checkpoint and its saved
//! skill work the same with each, and a binding can hold one concrete babbler type.

use crate::core::{BabbleRng, Check, Demonstration, InverseModel, Learner, Samples, Valid};
use crate::error::{Error, Result};
use crate::learners::{Elm, ElmParams, Hybrid, HybridLearner, HybridParams, Llm, LlmParams};
use serde::{Deserialize, Serialize};

/// Which learner, by name.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum LearnerKind {
    /// Extreme learning machine with weighted RLS (Appendix).
    Elm,
    /// Locally linear model (Appendix).
    Llm,
    /// The ELM with a locally linear model of its residual (not in the paper; docs/design.md §2).
    Hybrid,
}

impl LearnerKind {
    /// Every learner, in the order tables list them.
    pub const ALL: [LearnerKind; 3] = [LearnerKind::Elm, LearnerKind::Llm, LearnerKind::Hybrid];

    /// The name used in files, folders, flags and tables.
    pub fn name(self) -> &'static str {
        match self {
            LearnerKind::Elm => "elm",
            LearnerKind::Llm => "llm",
            LearnerKind::Hybrid => "hybrid",
        }
    }
}

impl std::fmt::Display for LearnerKind {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(self.name())
    }
}

impl std::str::FromStr for LearnerKind {
    type Err = Error;
    fn from_str(s: &str) -> Result<Self> {
        LearnerKind::ALL
            .into_iter()
            .find(|l| l.name() == s)
            .ok_or_else(|| Error::setting("learner", format!("`{s}`"), "`elm`, `llm` or `hybrid`"))
    }
}

/// A learner's checked settings: creates an [`AnyModel`].
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum AnyLearner {
    /// An ELM.
    Elm(Valid<ElmParams>),
    /// An LLM.
    Llm(Valid<LlmParams>),
    /// An ELM with an LLM of its residual.
    Hybrid(HybridLearner),
}

impl AnyLearner {
    /// The learner `kind` with its settings (the others' are ignored), checked. The hybrid's
    /// global part has the ELM's settings `elm`.
    pub fn new(
        kind: LearnerKind,
        elm: &ElmParams,
        llm: &LlmParams,
        hybrid: &HybridParams,
    ) -> Result<Self> {
        Ok(match kind {
            LearnerKind::Elm => AnyLearner::Elm(elm.clone().check()?),
            LearnerKind::Llm => AnyLearner::Llm(llm.clone().check()?),
            LearnerKind::Hybrid => AnyLearner::Hybrid(HybridLearner {
                elm: elm.clone().check()?,
                residual: hybrid.clone().check()?,
            }),
        })
    }

    /// Which learner this is.
    pub fn kind(&self) -> LearnerKind {
        match self {
            AnyLearner::Elm(_) => LearnerKind::Elm,
            AnyLearner::Llm(_) => LearnerKind::Llm,
            AnyLearner::Hybrid(_) => LearnerKind::Hybrid,
        }
    }

    /// A one-line description for summaries, e.g. `elm (H = 250, weighted RLS rule, batch update)`.
    pub fn describe(&self) -> String {
        let elm = |p: &ElmParams| {
            format!(
                "H = {}, {} RLS rule, {} update",
                p.hidden,
                kebab(&p.rule),
                kebab(&p.update)
            )
        };
        match self {
            AnyLearner::Elm(p) => format!("elm ({})", elm(p)),
            AnyLearner::Llm(p) => format!("llm (d = {}, η = {})", p.radius, p.learning_rate),
            AnyLearner::Hybrid(h) => format!(
                "hybrid (ELM: {}; residual LLM: d = {}, η = {})",
                elm(&h.elm),
                h.residual.radius,
                h.residual.learning_rate
            ),
        }
    }
}

fn kebab(v: &impl Serialize) -> String {
    serde_json::to_value(v)
        .ok()
        .and_then(|v| v.as_str().map(String::from))
        .unwrap_or_default()
}

impl From<Valid<ElmParams>> for AnyLearner {
    fn from(p: Valid<ElmParams>) -> Self {
        AnyLearner::Elm(p)
    }
}

impl From<Valid<LlmParams>> for AnyLearner {
    fn from(p: Valid<LlmParams>) -> Self {
        AnyLearner::Llm(p)
    }
}

impl From<HybridLearner> for AnyLearner {
    fn from(p: HybridLearner) -> Self {
        AnyLearner::Hybrid(p)
    }
}

impl Learner for AnyLearner {
    type Model = AnyModel;
    fn init(&self, demo: &Demonstration, rng: &mut BabbleRng) -> Result<AnyModel> {
        Ok(match self {
            AnyLearner::Elm(p) => AnyModel::Elm(p.init(demo, rng)?),
            AnyLearner::Llm(p) => AnyModel::Llm(p.init(demo, rng)?),
            AnyLearner::Hybrid(p) => AnyModel::Hybrid(p.init(demo, rng)?),
        })
    }
}

/// Any of the library's inverse models.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case")]
pub enum AnyModel {
    /// Extreme learning machine.
    Elm(Elm),
    /// Locally linear model.
    Llm(Llm),
    /// ELM plus a locally linear model of its residual.
    Hybrid(Hybrid),
}

impl AnyModel {
    fn inner(&self) -> &dyn InverseModel {
        match self {
            AnyModel::Elm(m) => m,
            AnyModel::Llm(m) => m,
            AnyModel::Hybrid(m) => m,
        }
    }

    /// Which learner made this model.
    pub fn kind(&self) -> LearnerKind {
        match self {
            AnyModel::Elm(_) => LearnerKind::Elm,
            AnyModel::Llm(_) => LearnerKind::Llm,
            AnyModel::Hybrid(_) => LearnerKind::Hybrid,
        }
    }
}

impl From<Elm> for AnyModel {
    fn from(m: Elm) -> AnyModel {
        AnyModel::Elm(m)
    }
}

impl From<Llm> for AnyModel {
    fn from(m: Llm) -> AnyModel {
        AnyModel::Llm(m)
    }
}

impl From<Hybrid> for AnyModel {
    fn from(m: Hybrid) -> AnyModel {
        AnyModel::Hybrid(m)
    }
}

impl InverseModel for AnyModel {
    fn input_dim(&self) -> usize {
        self.inner().input_dim()
    }
    fn output_dim(&self) -> usize {
        self.inner().output_dim()
    }
    fn predict_into(&self, x: &[f64], y: &mut [f64]) {
        self.inner().predict_into(x, y)
    }
    fn predict_rows_into(&self, xs: &[f64], ys: &mut [f64]) {
        self.inner().predict_rows_into(xs, ys)
    }
    fn learn(&mut self, samples: &Samples) {
        match self {
            AnyModel::Elm(m) => m.learn(samples),
            AnyModel::Llm(m) => m.learn(samples),
            AnyModel::Hybrid(m) => m.learn(samples),
        }
    }
    fn is_finite(&self) -> bool {
        self.inner().is_finite()
    }
    fn check(&self) -> Result<()> {
        self.inner().check()
    }
}
