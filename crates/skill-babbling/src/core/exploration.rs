//! Exploration noise in action space (2): isotropic or one standard deviation per dimension.

use super::BabbleRng;
use crate::error::{Result, check};
use rand_distr::{Distribution, StandardNormal};
use serde::{Deserialize, Serialize};

/// Perturbs the inverse model's estimate `g(x*)` before it is executed.
pub trait ExplorationNoise: Send + Sync {
    /// Adds noise to `y` in place.
    fn perturb(&self, y: &mut [f64], rng: &mut BabbleRng);
    /// The action dimension this noise is made for, if it has one (checked when building).
    fn dim(&self) -> Option<usize> {
        None
    }
}

/// Zero-mean Gaussian noise, isotropic (one σ) or diagonal (one σ per action dimension).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub enum GaussianNoise {
    /// `N(0, σ² I)`.
    Isotropic(f64),
    /// `N(0, diag(σ_1², …, σ_N²))`.
    Diagonal(Vec<f64>),
}

impl GaussianNoise {
    /// Isotropic noise with standard deviation `sigma` (≥ 0).
    pub fn isotropic(sigma: f64) -> Result<Self> {
        check::level("sigma_act", sigma).map(GaussianNoise::Isotropic)
    }

    /// Diagonal noise with one standard deviation (≥ 0) per action dimension.
    pub fn diagonal(sigmas: Vec<f64>) -> Result<Self> {
        for (i, s) in sigmas.iter().enumerate() {
            check::level(&format!("sigma_act[{i}]"), *s)?;
        }
        Ok(GaussianNoise::Diagonal(sigmas))
    }
}

impl ExplorationNoise for GaussianNoise {
    fn dim(&self) -> Option<usize> {
        match self {
            GaussianNoise::Isotropic(_) => None,
            GaussianNoise::Diagonal(s) => Some(s.len()),
        }
    }

    fn perturb(&self, y: &mut [f64], rng: &mut BabbleRng) {
        match self {
            GaussianNoise::Isotropic(s) => {
                for v in y.iter_mut() {
                    let z: f64 = StandardNormal.sample(rng);
                    *v += s * z;
                }
            }
            GaussianNoise::Diagonal(sigmas) => {
                for (v, s) in y.iter_mut().zip(sigmas) {
                    let z: f64 = StandardNormal.sample(rng);
                    *v += s * z;
                }
            }
        }
    }
}
