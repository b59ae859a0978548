//! The inverse model `y = g(x)` that skill babbling learns, and how it is created.

use super::BabbleRng;
use crate::error::Result;

/// Weighted training samples `(x_i, y_i, w_i)` of one episode, in the order they were drawn.
///
/// Only samples with `w_i > 0` are ever passed to a model (a zero weight means "not learned").
#[derive(Clone, Debug, Default)]
pub struct Samples {
    input_dim: usize,
    output_dim: usize,
    inputs: Vec<f64>,
    outputs: Vec<f64>,
    weights: Vec<f64>,
}

impl Samples {
    /// An empty batch for models with these dimensions.
    pub fn new(input_dim: usize, output_dim: usize) -> Self {
        Samples {
            input_dim,
            output_dim,
            ..Default::default()
        }
    }

    /// Removes all samples, keeping the allocation.
    pub fn clear(&mut self) {
        self.inputs.clear();
        self.outputs.clear();
        self.weights.clear();
    }

    /// Appends a sample; panics if a slice has the wrong length (a bug of the caller).
    pub fn push(&mut self, x: &[f64], y: &[f64], w: f64) {
        assert_eq!(x.len(), self.input_dim, "sample input dimension");
        assert_eq!(y.len(), self.output_dim, "sample output dimension");
        self.inputs.extend_from_slice(x);
        self.outputs.extend_from_slice(y);
        self.weights.push(w);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.weights.len()
    }

    /// Whether the batch holds no sample.
    pub fn is_empty(&self) -> bool {
        self.weights.is_empty()
    }

    /// Dimension of the inputs (outcomes `x`).
    pub fn input_dim(&self) -> usize {
        self.input_dim
    }

    /// Dimension of the outputs (actions `y`).
    pub fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// Input of sample `i`.
    pub fn input(&self, i: usize) -> &[f64] {
        &self.inputs[i * self.input_dim..(i + 1) * self.input_dim]
    }

    /// Output of sample `i`.
    pub fn output(&self, i: usize) -> &[f64] {
        &self.outputs[i * self.output_dim..(i + 1) * self.output_dim]
    }

    /// Weight of sample `i`.
    pub fn weight(&self, i: usize) -> f64 {
        self.weights[i]
    }

    /// All weights in order.
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }
}

/// A learnable inverse model: predicts actions for outcomes and learns weighted samples online.
///
/// Learners must minimise the weighted sum of squares (6) of the paper over all samples seen.
pub trait InverseModel: Send + Sync {
    /// Dimension of the inputs (outcomes `x`).
    fn input_dim(&self) -> usize;
    /// Dimension of the outputs (actions `y`).
    fn output_dim(&self) -> usize;
    /// Writes `g(x)` into `y`; both slices have the model's dimensions.
    fn predict_into(&self, x: &[f64], y: &mut [f64]);

    /// Writes `g(x)` for every row `x` of `xs` (K × M, row-major) into the rows of `ys` (K × N):
    /// the same values as [`InverseModel::predict_into`] row by row, which is what it does
    /// unless a model computes the rows together (the ELM reads its read-out weights once for
    /// all of them).
    fn predict_rows_into(&self, xs: &[f64], ys: &mut [f64]) {
        let (m, n) = (self.input_dim().max(1), self.output_dim().max(1));
        for (x, y) in xs.chunks_exact(m).zip(ys.chunks_exact_mut(n)) {
            self.predict_into(x, y);
        }
    }
    /// Learns the samples of one episode, in their order (every weight is > 0).
    fn learn(&mut self, samples: &Samples);

    /// Whether every number that predictions use is finite (checked after each update, so that
    /// a diverged model stops the run instead of being saved).
    fn is_finite(&self) -> bool {
        true
    }

    /// Checks that the model's parts fit together (e.g. after loading it from a file), so that a
    /// corrupted model is an error rather than a panic.
    fn check(&self) -> Result<()> {
        Ok(())
    }

    /// `g(x)` as a new vector.
    fn predict(&self, x: &[f64]) -> Vec<f64> {
        let mut y = vec![0.0; self.output_dim()];
        self.predict_into(x, &mut y);
        y
    }
}

/// A demonstration: an action and the outcome it produced, the pair `(y_ini, x_ini)` that
/// Algorithm 1 starts from.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Demonstration {
    /// `y_ini`, the demonstrated action (length N, action unit).
    pub action: Vec<f64>,
    /// `x_ini`, its outcome (length M, outcome unit).
    pub outcome: Vec<f64>,
}

impl Demonstration {
    /// The demonstration of `action` (length N) with its observed `outcome` (length M).
    pub fn new(action: Vec<f64>, outcome: Vec<f64>) -> Demonstration {
        Demonstration { action, outcome }
    }
}

/// A learner's settings: creates an inverse model from the demonstration.
///
/// The babbler calls this with its own random stream, so random initialisations (ELM weights)
/// are part of the run's seed.
pub trait Learner {
    /// The model this learner creates.
    type Model: InverseModel;
    /// Checks the settings and creates the model initialised on the demonstration (its
    /// outcome as the input, its action as the output).
    fn init(&self, demo: &Demonstration, rng: &mut BabbleRng) -> Result<Self::Model>;
}
