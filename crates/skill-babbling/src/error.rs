//! The library's error type: every rejected setting or input names what was wrong.

use std::fmt;

/// Everything that can go wrong in the library, each variant naming the offending value.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A setting outside its allowed range (checked before anything runs).
    #[error("invalid setting `{name}` = {value}: must be {allowed}")]
    InvalidSetting {
        /// Name of the setting, as in the config file.
        name: String,
        /// The rejected value, printed.
        value: String,
        /// What is allowed, in words.
        allowed: String,
    },
    /// A vector whose length does not match what the component expects.
    #[error("`{what}` has dimension {got}, expected {expected}")]
    Dimension {
        /// What was passed (e.g. "target", "initial action").
        what: String,
        /// The expected length.
        expected: usize,
        /// The length that was passed.
        got: usize,
    },
    /// A plant returned an outcome of the wrong length: a bug in the plant, never learned.
    #[error(
        "the plant returned an outcome of length {got} for rollout {rollout}, expected {expected}"
    )]
    OutcomeDimension {
        /// Index of the rollout within its episode.
        rollout: usize,
        /// The plant's declared outcome dimension.
        expected: usize,
        /// The length it returned.
        got: usize,
    },
    /// The initial action gives no usable outcome, so babbling cannot start.
    #[error("the initial action gives a non-finite outcome {0:?}: babbling needs a valid start")]
    InvalidStart(Vec<f64>),
    /// Settings that do not fit together, or a settings file that cannot be parsed.
    #[error("invalid settings: {0}")]
    Config(String),
    /// A saved state that does not fit the component it is loaded into.
    #[error("incompatible state: {0}")]
    IncompatibleState(String),
    /// An error raised by an observer (logging, checkpointing, evaluation).
    #[error("observer failed: {0}")]
    Observer(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// The inverse model holds non-finite numbers after an update: the numerics broke down
    /// (settings at the edge of their range, or outcomes of absurd size).
    #[error(
        "the inverse model diverged in episode {episode} (non-finite weights after its update); \
         the last checkpoint is kept: check the learner's settings and the plant's outcomes"
    )]
    Diverged {
        /// The episode whose update broke the model.
        episode: u64,
    },
    /// A run in which nothing was learned for many episodes in a row.
    #[error(
        "nothing was learned in {episodes} episodes in a row: every rollout was invalid (a \
         non-finite outcome, or one outside the plant's outcome bounds) or weighted 0 by the \
         criteria; check the plant and the criteria"
    )]
    NothingLearned {
        /// The limit that was reached.
        episodes: u64,
    },
    /// Work stopped early because the user asked (see [`crate::core::Monitor::check_stop`]).
    #[error("stopped by the user during {during}")]
    Cancelled {
        /// What was running, e.g. "the reach raster of the 1000-joint arm".
        during: String,
    },
    /// A plant that could not execute a batch at all (a lost connection, an exception in a
    /// simulator), as opposed to a failed rollout, which it reports as a non-finite outcome.
    #[error("the plant failed: {0}")]
    Plant(#[source] Box<dyn std::error::Error + Send + Sync>),
    /// A file that could not be read or written.
    #[error("{action} {path}: {source}")]
    Io {
        /// What was being done, e.g. "cannot write".
        action: String,
        /// The file or folder.
        path: std::path::PathBuf,
        /// The operating system's error.
        #[source]
        source: std::io::Error,
    },
    /// A file whose contents are not what the library wrote (corrupt, edited or of another
    /// format).
    #[error("{path} is not a valid {what}: {reason}")]
    File {
        /// The file.
        path: std::path::PathBuf,
        /// What it should hold, e.g. "skill file".
        what: String,
        /// What is wrong with it.
        reason: String,
    },
}

/// Shorthand for results of this library.
pub type Result<T, E = Error> = std::result::Result<T, E>;

impl Error {
    /// An [`Error::InvalidSetting`] for `name` = `value`, allowed range `allowed`.
    pub fn setting(
        name: impl Into<String>,
        value: impl fmt::Display,
        allowed: impl Into<String>,
    ) -> Self {
        Error::InvalidSetting {
            name: name.into(),
            value: value.to_string(),
            allowed: allowed.into(),
        }
    }

    /// An [`Error::Io`] for `path`.
    pub fn io(
        action: impl Into<String>,
        path: impl Into<std::path::PathBuf>,
        source: std::io::Error,
    ) -> Self {
        Error::Io {
            action: action.into(),
            path: path.into(),
            source,
        }
    }

    /// An [`Error::File`] for `path`.
    pub fn file(
        path: impl Into<std::path::PathBuf>,
        what: impl Into<String>,
        reason: impl fmt::Display,
    ) -> Self {
        Error::File {
            path: path.into(),
            what: what.into(),
            reason: reason.to_string(),
        }
    }

    /// An [`Error::Dimension`] for `what`.
    pub fn dimension(what: impl Into<String>, expected: usize, got: usize) -> Self {
        Error::Dimension {
            what: what.into(),
            expected,
            got,
        }
    }
}

/// Checks shared by every params struct: each returns the value or an [`Error::InvalidSetting`].
pub mod check {
    use super::{Error, Result};

    /// `value` must be finite and strictly positive.
    pub fn positive(name: &str, value: f64) -> Result<f64> {
        if value.is_finite() && value > 0.0 {
            Ok(value)
        } else {
            Err(Error::setting(name, value, "a finite number > 0"))
        }
    }

    /// `value` must be finite and not negative.
    pub fn non_negative(name: &str, value: f64) -> Result<f64> {
        if value.is_finite() && value >= 0.0 {
            Ok(value)
        } else {
            Err(Error::setting(name, value, "a finite number >= 0"))
        }
    }

    /// The largest magnitude a length, a noise level or a rate may have: beyond it, squares in
    /// the distances of (3)-(4) and (8) lose all precision or overflow.
    pub const MAX_SCALE: f64 = 1e9;
    /// The smallest positive length (γ, σ_tsk, an input range) the library accepts.
    pub const MIN_SCALE: f64 = 1e-9;

    /// `value` must be a length or a rate: finite and in `[MIN_SCALE, MAX_SCALE]`.
    pub fn scale(name: &str, value: f64) -> Result<f64> {
        in_range(name, value, MIN_SCALE, MAX_SCALE)
    }

    /// `value` must be a noise level or a weight that may be 0: finite and in
    /// `[0, MAX_SCALE]`.
    pub fn level(name: &str, value: f64) -> Result<f64> {
        in_range(name, value, 0.0, MAX_SCALE)
    }

    /// `x` in plain notation where that is short, else in scientific notation.
    fn readable(x: f64) -> String {
        if x == 0.0 || (1e-4..1e6).contains(&x.abs()) {
            format!("{x}")
        } else {
            format!("{x:e}")
        }
    }

    /// `value` must be finite and in `[min, max]`.
    pub fn in_range(name: &str, value: f64, min: f64, max: f64) -> Result<f64> {
        if value.is_finite() && (min..=max).contains(&value) {
            Ok(value)
        } else {
            Err(Error::setting(
                name,
                value,
                format!("a number in [{}, {}]", readable(min), readable(max)),
            ))
        }
    }

    /// `value` must be a whole number of at least `min`.
    pub fn at_least(name: &str, value: usize, min: usize) -> Result<usize> {
        if value >= min {
            Ok(value)
        } else {
            Err(Error::setting(name, value, format!("an integer >= {min}")))
        }
    }

    /// `samples` must be non-empty samples of one dimension with finite entries (a
    /// demonstration); returns that dimension. `what` names them in errors.
    pub fn samples(what: &str, samples: &[Vec<f64>]) -> Result<usize> {
        let dim = samples.first().map_or(0, Vec::len);
        if dim == 0 {
            return Err(Error::setting(
                format!("{what} dimension"),
                dim,
                format!("at least 1 (a non-empty {what} of non-empty samples)"),
            ));
        }
        for (j, sample) in samples.iter().enumerate() {
            if sample.len() != dim {
                return Err(Error::dimension(
                    format!("{what} sample {j}"),
                    dim,
                    sample.len(),
                ));
            }
            finite(&format!("{what} sample {j}"), sample)?;
        }
        Ok(dim)
    }

    /// Every entry of `values` must be finite.
    pub fn finite(name: &str, values: &[f64]) -> Result<()> {
        match values.iter().find(|v| !v.is_finite()) {
            None => Ok(()),
            Some(v) => Err(Error::setting(name, v, "finite numbers only")),
        }
    }
}
