//! What an evaluation reports: the records that observers and monitors pass on (the
//! [`Evaluator`](crate::evaluation::Evaluator) that makes them lives in
//! [`crate::evaluation`]). They sit in the core because the run-control model, the
//! [`Monitor`](super::Monitor) of a run, shows them.

use serde::{Deserialize, Serialize};
use std::borrow::Cow;
use std::collections::BTreeMap;
use std::sync::{Arc, Mutex, MutexGuard};

/// Summary of a set of errors (e.g. the reaching errors on one test set).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct ErrorStats {
    /// Arithmetic mean (infinite if any error is).
    pub mean: f64,
    /// 50th percentile.
    pub median: f64,
    /// 25th percentile.
    pub p25: f64,
    /// 75th percentile.
    pub p75: f64,
    /// 90th percentile (absent in logs written before it was recorded).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub p90: Option<f64>,
    /// Largest error.
    pub max: f64,
    /// Number of errors summarised.
    pub count: usize,
}

/// The reaching-error statistics (8) of every test set at one episode, with the coverages.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Evaluation {
    /// Episodes run when evaluated (0: the initial model).
    pub episode: u64,
    /// Statistics per test set, in the order of the evaluator's sets.
    pub sets: Vec<SetEvaluation>,
    /// Share of the true workspace within γ of a prototype (Sect. 4.3), where measured.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub workspace_coverage: Option<f64>,
}

impl Evaluation {
    /// Every figure of this evaluation as `(name, value)`, e.g. `("margin5cm.median", 0.02)`:
    /// the flat form that trial statistics and tables use.
    pub fn metrics(&self) -> Vec<(String, f64)> {
        let mut out = Vec::new();
        for s in &self.sets {
            let e = &s.error;
            for (stat, v) in [
                ("mean", e.mean),
                ("median", e.median),
                ("p25", e.p25),
                ("p75", e.p75),
                ("max", e.max),
            ] {
                out.push((format!("{}.{stat}", s.name), v));
            }
            if let Some(p90) = e.p90 {
                out.push((format!("{}.p90", s.name), p90));
            }
            if let Some(c) = s.coverage {
                out.push((format!("{}.coverage", s.name), c));
            }
            if let Some(c) = s.calibration {
                out.push((format!("{}.calibration", s.name), c));
            }
            for (m, v) in &s.rollout_metrics {
                out.push((format!("{}.{m}", s.name), *v));
            }
        }
        if let Some(c) = self.workspace_coverage {
            out.push(("workspace_coverage".into(), c));
        }
        out
    }
}

/// The name of a rollout metric, the key under which evaluations report it.
#[derive(Clone, Debug, PartialEq, Eq, PartialOrd, Ord, Hash, Serialize, Deserialize)]
#[serde(transparent)]
pub struct MetricKey(Cow<'static, str>);

impl MetricKey {
    /// The share of feasible (for bin picking: collision-free) motions.
    pub const COLLISION_FREE: MetricKey = MetricKey(Cow::Borrowed("collision_free"));
    /// The jerk of a motion relative to the demonstration's (via points).
    pub const RELATIVE_JERK: MetricKey = MetricKey(Cow::Borrowed("relative_jerk"));

    /// A metric of the user's own, reported under `name`.
    pub fn custom(name: impl Into<String>) -> Self {
        MetricKey(Cow::Owned(name.into()))
    }

    /// The name as written in files.
    pub fn as_str(&self) -> &str {
        &self.0
    }
}

impl std::fmt::Display for MetricKey {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.0)
    }
}

/// Reaching errors on one test set.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SetEvaluation {
    /// The test set's name.
    pub name: String,
    /// Error statistics in task-space units (metres for the arms).
    pub error: ErrorStats,
    /// Mean over the targets of each of the evaluator's rollout metrics, by name (e.g. the
    /// relative jerk, or the share of collision-free motions).
    #[serde(default, skip_serializing_if = "BTreeMap::is_empty")]
    pub rollout_metrics: BTreeMap<MetricKey, f64>,
    /// Coverage C of Sect. 4.2.1: alpha-shape area of the targets reached with an error below
    /// [`REACHED`](crate::evaluation::REACHED) over that of all targets (2-D test grids only, and only with the `coverage`
    /// feature).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub coverage: Option<f64>,
    /// How well the expected error ranks the targets as their measured errors do:
    /// Spearman's ρ over the set, in [−1, 1] (where the run probed; absent before the first
    /// probe or when every error is equal).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub calibration: Option<f64>,
}

/// The evaluations of a run, shared between the [`Evaluator`](crate::evaluation::Evaluator) that makes them and the
/// observers that report them (log, progress): a cheap handle to one list.
#[derive(Clone, Debug, Default)]
pub struct EvaluationLog(Arc<Mutex<Vec<Evaluation>>>);

impl EvaluationLog {
    fn lock(&self) -> MutexGuard<'_, Vec<Evaluation>> {
        // A panic elsewhere cannot leave a half-pushed list: recover it as it is.
        self.0.lock().unwrap_or_else(|e| e.into_inner())
    }

    /// The most recent evaluation.
    pub fn latest(&self) -> Option<Evaluation> {
        self.lock().last().cloned()
    }

    /// The evaluation made at `episode`, if any.
    pub fn at(&self, episode: u64) -> Option<Evaluation> {
        self.lock()
            .iter()
            .rev()
            .find(|e| e.episode == episode)
            .cloned()
    }

    /// All evaluations, oldest first.
    pub fn all(&self) -> Vec<Evaluation> {
        self.lock().clone()
    }

    /// The evaluations after the first `first`, oldest first (none if there are no more): what
    /// an observer that follows the log has not seen yet, without copying what it has.
    pub fn since(&self, first: usize) -> Vec<Evaluation> {
        self.lock()
            .get(first..)
            .map_or_else(Vec::new, <[_]>::to_vec)
    }

    /// Number of evaluations.
    pub fn len(&self) -> usize {
        self.lock().len()
    }

    /// Whether there is none.
    pub fn is_empty(&self) -> bool {
        self.lock().is_empty()
    }

    /// Appends an evaluation.
    pub fn push(&self, evaluation: Evaluation) {
        self.lock().push(evaluation);
    }

    /// Replaces the most recent evaluation by `evaluation` (of the same episode, with more
    /// figures: the calibration measured when the run ended), or adds it if there is none.
    pub fn replace_latest(&self, evaluation: Evaluation) {
        let mut list = self.lock();
        list.pop();
        list.push(evaluation);
    }

    /// Replaces the list by `history` up to `episode` (a resumed run).
    pub fn restore(&self, mut history: Vec<Evaluation>, episode: u64) {
        history.retain(|e| e.episode <= episode);
        *self.lock() = history;
    }
}
