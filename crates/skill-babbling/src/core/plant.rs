//! The plant: the forward model `x = f(y)` that skill babbling explores.

use crate::error::{Error, Result, check};
use rayon::prelude::*;
use std::sync::Arc;

/// A trajectory produced by a rollout, one row of `dim` values per time step.
#[derive(Clone, Debug, PartialEq)]
pub struct Trajectory {
    dim: usize,
    samples: Vec<f64>,
}

impl Trajectory {
    /// Wraps row-major samples (`steps × dim`); fails if the length is not a multiple of `dim`.
    pub fn new(dim: usize, samples: Vec<f64>) -> Result<Self> {
        if dim == 0 || !samples.len().is_multiple_of(dim) {
            return Err(Error::dimension(
                "trajectory samples (a multiple of dim)",
                dim,
                samples.len(),
            ));
        }
        Ok(Trajectory { dim, samples })
    }

    /// Dimension of one sample.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// Number of time steps.
    pub fn steps(&self) -> usize {
        self.samples.len() / self.dim
    }

    /// The sample at step `j`.
    pub fn step(&self, j: usize) -> &[f64] {
        &self.samples[j * self.dim..(j + 1) * self.dim]
    }

    /// The samples in time order.
    pub fn iter(&self) -> std::slice::ChunksExact<'_, f64> {
        self.samples.chunks_exact(self.dim)
    }

    /// All samples, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.samples
    }
}

/// What one executed action produced.
#[derive(Clone, Debug, PartialEq)]
pub struct Rollout {
    /// The observed outcome `x = f(y)` in task space.
    pub outcome: Vec<f64>,
    /// The motion that produced it, for plants that unroll actions in time (e.g. a DMP).
    pub trajectory: Option<Trajectory>,
    /// Whether the execution kept the plant's constraints (no collision, joint ranges at every
    /// step). Only a plant can tell, as a real robot reports a protective stop; the
    /// [`Feasible`](super::Feasible) criterion (17) turns it into a weight. `true` for plants
    /// without such constraints.
    pub feasible: bool,
}

impl Default for Rollout {
    fn default() -> Self {
        Rollout::outcome(Vec::new())
    }
}

impl Rollout {
    /// A feasible rollout with an outcome only.
    pub fn outcome(outcome: Vec<f64>) -> Self {
        Rollout {
            outcome,
            trajectory: None,
            feasible: true,
        }
    }
}

/// Box constraints on actions (e.g. joint ranges), applied by clipping before execution.
#[derive(Clone, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct ActionBounds {
    lower: Vec<f64>,
    upper: Vec<f64>,
}

impl ActionBounds {
    /// Bounds `lower[i] <= y[i] <= upper[i]`; both finite, same length, `lower <= upper`.
    pub fn new(lower: Vec<f64>, upper: Vec<f64>) -> Result<Self> {
        if lower.len() != upper.len() {
            return Err(Error::dimension(
                "upper action bounds",
                lower.len(),
                upper.len(),
            ));
        }
        check::finite("action lower bounds", &lower)?;
        check::finite("action upper bounds", &upper)?;
        if let Some(i) = (0..lower.len()).find(|&i| lower[i] > upper[i]) {
            return Err(Error::setting(
                format!("action bounds[{i}]"),
                format!("[{}, {}]", lower[i], upper[i]),
                "lower <= upper",
            ));
        }
        Ok(ActionBounds { lower, upper })
    }

    /// Lower bounds.
    pub fn lower(&self) -> &[f64] {
        &self.lower
    }

    /// Upper bounds.
    pub fn upper(&self) -> &[f64] {
        &self.upper
    }

    /// Number of bounded dimensions.
    pub fn dim(&self) -> usize {
        self.lower.len()
    }

    /// Clips `y` into the box in place (NaN stays NaN, so that the rollout is marked invalid).
    pub fn clip(&self, y: &mut [f64]) {
        for ((v, lo), hi) in y.iter_mut().zip(&self.lower).zip(&self.upper) {
            *v = v.clamp(*lo, *hi);
        }
    }

    /// Whether `y` lies inside the box.
    pub fn contains(&self, y: &[f64]) -> bool {
        y.len() == self.dim()
            && y.iter()
                .zip(&self.lower)
                .zip(&self.upper)
                .all(|((v, lo), hi)| lo <= v && v <= hi)
    }
}

/// The forward model: executes an action and reports the outcome.
///
/// Rollouts of one episode are independent and may run on several threads, hence `Sync`; a
/// babbler or an experiment may hold the plant across threads, hence `Send`. A plant signals a
/// failed execution with a non-finite outcome: that rollout then gets weight 0 and is never
/// learned.
///
/// ```
/// use skill_babbling::core::{ActionBounds, Plant, Rollout};
///
/// /// A pan-tilt camera: two joint angles (rad) in, where its axis meets a wall 1 m away
/// /// (m) out.
/// struct PanTilt {
///     joints: ActionBounds,
/// }
/// impl Plant for PanTilt {
///     fn action_dim(&self) -> usize { 2 }
///     fn outcome_dim(&self) -> usize { 2 }
///     fn action_bounds(&self) -> Option<&ActionBounds> { Some(&self.joints) }
///     fn rollout(&self, q: &[f64]) -> Rollout {
///         Rollout::outcome(vec![q[0].tan(), q[1].tan() / q[0].cos()])
///     }
/// }
/// let cam = PanTilt { joints: ActionBounds::new(vec![-0.5; 2], vec![0.5; 2])? };
/// // The batched rollout (R × N actions, row-major) that the babbler calls once an episode.
/// let out = cam.rollout_batch(&[0.0, 0.0, 0.1, -0.1], false)?;
/// assert_eq!(out.len(), 2);
/// assert!(out[0].outcome.iter().all(|v| v.abs() < 1e-12));
/// # Ok::<(), skill_babbling::Error>(())
/// ```
pub trait Plant: Send + Sync {
    /// Dimension `N` of actions `y`.
    fn action_dim(&self) -> usize;
    /// Dimension `M` of outcomes `x`.
    fn outcome_dim(&self) -> usize;
    /// Box constraints on actions; the executed action is the clipped one.
    fn action_bounds(&self) -> Option<&ActionBounds> {
        None
    }
    /// The box its outcomes can lie in (e.g. an arm's reach): an outcome outside it is a failed
    /// execution, counted invalid and never learned.
    fn outcome_bounds(&self) -> Option<&ActionBounds> {
        None
    }
    /// Executes `action` (length N, already clipped to [`Plant::action_bounds`]) and returns
    /// what happened.
    fn rollout(&self, action: &[f64]) -> Rollout;

    /// The plant as `Any`, for code that draws or describes plants of a known type (the
    /// command line's figures of a bin-picking cell); `None` hides the type.
    fn as_any(&self) -> Option<&dyn std::any::Any> {
        None
    }

    /// Executes all actions of an episode, `actions` row-major `R × N`, and returns the R
    /// rollouts in order.
    ///
    /// The default calls [`Plant::rollout`] for each row, on rayon's thread pool when
    /// `parallel` is set (results never depend on it). Override it where one call for the
    /// whole batch is cheaper (a simulator stepping R worlds at once, a plant in Python), or to
    /// report an error that is not a failed execution (a lost connection, an exception).
    fn rollout_batch(&self, actions: &[f64], parallel: bool) -> Result<Vec<Rollout>> {
        rollout_each(self, actions, parallel)
    }
}

/// The number of rows of a batch `actions` (row-major `R × n`), or an error if it is not a
/// whole number of actions of dimension `n`.
pub fn batch_rows(n: usize, actions: &[f64]) -> Result<usize> {
    if n == 0 || !actions.len().is_multiple_of(n) {
        return Err(Error::dimension(
            "actions (a multiple of the action dimension)",
            n,
            actions.len(),
        ));
    }
    Ok(actions.len() / n)
}

/// [`Plant::rollout`] for each row of `actions` (row-major `R × N`), on rayon's thread pool when
/// `parallel` is set: the default [`Plant::rollout_batch`], for overrides to fall back on.
pub fn rollout_each<P: Plant + ?Sized>(
    plant: &P,
    actions: &[f64],
    parallel: bool,
) -> Result<Vec<Rollout>> {
    let n = plant.action_dim();
    batch_rows(n, actions)?;
    Ok(if parallel {
        actions
            .par_chunks_exact(n)
            .map(|y| plant.rollout(y))
            .collect()
    } else {
        actions.chunks_exact(n).map(|y| plant.rollout(y)).collect()
    })
}

macro_rules! forward_plant {
    ($($ty:ty),*) => {$(
        impl<P: Plant + ?Sized> Plant for $ty {
            fn action_dim(&self) -> usize {
                (**self).action_dim()
            }
            fn outcome_dim(&self) -> usize {
                (**self).outcome_dim()
            }
            fn action_bounds(&self) -> Option<&ActionBounds> {
                (**self).action_bounds()
            }
            fn outcome_bounds(&self) -> Option<&ActionBounds> {
                (**self).outcome_bounds()
            }
            fn as_any(&self) -> Option<&dyn std::any::Any> {
                (**self).as_any()
            }
            fn rollout(&self, action: &[f64]) -> Rollout {
                (**self).rollout(action)
            }
            fn rollout_batch(&self, actions: &[f64], parallel: bool) -> Result<Vec<Rollout>> {
                (**self).rollout_batch(actions, parallel)
            }
        }
    )*};
}

forward_plant!(&P, Box<P>, Arc<P>);
