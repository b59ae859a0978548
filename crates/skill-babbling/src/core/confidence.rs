//! How far to trust the skill at a target: an [`ErrorMap`] of measured errors.
//!
//! The workspace model says whether a target was explored, not how well the skill reaches
//! it (on a redundant arm it reports nearly every target while a quarter of them are more than
//! a centimetre off). The map holds what was measured: when a run ends,
//! [`SkillBabbler::calibrate`](super::SkillBabbler::calibrate) executes *probes*, the
//! noise-free action `g(x*)` at targets `x*` at and around every prototype, and records the
//! error each reached. Probes are measurements only: nothing is learned from them, so a run
//! with probes learns exactly the skill of a run without. Why this rather than the
//! exploratory rollouts' own errors, or a forward model: `docs/design.md` §6b.

use crate::error::{Error, Result, check};
use serde::{Deserialize, Serialize};

/// How many measured neighbours an expected error interpolates at least; a map of more
/// probes per prototype interpolates as many as there are per prototype, so that noisy
/// measurements average over the same neighbourhood.
pub const NEIGHBOURS: usize = 8;

/// Measured errors of the skill at targets, and the expected error anywhere from them.
///
/// A calibration fills it from empty (`SkillBabbler::calibrate`), so every measurement is of
/// the same model.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct ErrorMap {
    dim: usize,
    gamma: f64,
    /// Where the outcome stacks points of this dimension (via points), the error is the mean
    /// distance per point, as the evaluation measures it.
    #[serde(default, skip_serializing_if = "Option::is_none")]
    point_dim: Option<usize>,
    /// The measured targets, K × dim, task-space units.
    targets: Vec<f64>,
    /// The error measured at each, task-space units (length K).
    errors: Vec<f64>,
    /// The episode after which each was measured (length K).
    episodes: Vec<u64>,
    /// What each reached minus its target, K × dim, task-space units.
    residuals: Vec<f64>,
    /// How many nearest measurements an expected error interpolates.
    neighbours: usize,
}

impl ErrorMap {
    /// An empty map in `dim`-dimensional task space for a workspace model of radius `gamma`;
    /// errors per point of `point_dim` values where the outcome stacks points.
    pub fn new(dim: usize, gamma: f64, point_dim: Option<usize>) -> Result<ErrorMap> {
        check::at_least("task dimension", dim, 1)?;
        check::scale("gamma", gamma)?;
        if let Some(d) = point_dim
            && (d == 0 || !dim.is_multiple_of(d))
        {
            return Err(Error::setting(
                "point_dim",
                d,
                format!("a divisor of the task dimension {dim}"),
            ));
        }
        Ok(ErrorMap {
            dim,
            gamma,
            point_dim,
            targets: Vec::new(),
            errors: Vec::new(),
            episodes: Vec::new(),
            residuals: Vec::new(),
            neighbours: NEIGHBOURS,
        })
    }

    /// The same map interpolating the `k` nearest measurements (at least [`NEIGHBOURS`]).
    pub fn with_neighbours(mut self, k: usize) -> ErrorMap {
        self.neighbours = k.max(NEIGHBOURS);
        self
    }

    /// How many nearest measurements an expected error interpolates.
    pub fn neighbours(&self) -> usize {
        self.neighbours
    }

    /// Dimension of task space.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// The workspace model's radius γ it was made for, task-space units.
    pub fn gamma(&self) -> f64 {
        self.gamma
    }

    /// The episode after which every measurement was made, if they were all made after the
    /// same one (as a calibration makes them); `None` when empty or mixed.
    pub fn measured_at(&self) -> Option<u64> {
        let first = *self.episodes.first()?;
        self.episodes.iter().all(|&e| e == first).then_some(first)
    }

    /// Number of measurements held.
    pub fn len(&self) -> usize {
        self.errors.len()
    }

    /// Whether nothing has been measured.
    pub fn is_empty(&self) -> bool {
        self.errors.is_empty()
    }

    /// Measurement `i`: its target (length dim), error and episode.
    pub fn measurement(&self, i: usize) -> (&[f64], f64, u64) {
        (
            &self.targets[i * self.dim..(i + 1) * self.dim],
            self.errors[i],
            self.episodes[i],
        )
    }

    /// The error of reaching `outcome` for `target` (both length dim): the Euclidean distance,
    /// or its mean per point where the outcome stacks points.
    pub fn error(&self, outcome: &[f64], target: &[f64]) -> f64 {
        outcome_error(outcome, target, self.point_dim)
    }

    /// An empty map of the same settings.
    pub fn emptied(&self) -> ErrorMap {
        ErrorMap {
            targets: Vec::new(),
            errors: Vec::new(),
            episodes: Vec::new(),
            residuals: Vec::new(),
            ..self.clone()
        }
    }

    /// Adds that the skill, asked for `target`, reached `outcome` after `episode` episodes,
    /// beside every other measurement; returns the error, or `None` for a failed execution
    /// (a non-finite outcome, or one of the wrong length), which is not added.
    pub fn push(&mut self, target: &[f64], outcome: &[f64], episode: u64) -> Option<f64> {
        let e = self.valid_error(target, outcome)?;
        self.targets.extend_from_slice(target);
        self.errors.push(e);
        self.episodes.push(episode);
        self.residuals
            .extend(outcome.iter().zip(target).map(|(o, t)| o - t));
        Some(e)
    }

    fn valid_error(&self, target: &[f64], outcome: &[f64]) -> Option<f64> {
        if target.len() != self.dim || outcome.len() != self.dim {
            return None;
        }
        let e = self.error(outcome, target);
        (e.is_finite() && target.iter().all(|v| v.is_finite())).then_some(e)
    }

    /// The error expected when the skill is asked for `x` (length dim), task-space units,
    /// where `distance` is how far `x` lies from the explored workspace (the nearest
    /// prototype): over the [`ErrorMap::neighbours`] nearest probes, weighted by inverse
    /// distance (`1 / (d + γ/10)`), the mean of the mean error and of the mean residual's
    /// error, plus how far `x` lies beyond the workspace's spheres (per point where the
    /// outcome stacks points). `None` before any measurement.
    pub fn expected_error(&self, x: &[f64], distance: f64) -> Option<f64> {
        if self.is_empty() || x.len() != self.dim {
            return None;
        }
        // The K smallest distances by partial selection: K is 8 to 100, the map hundreds to
        // thousands long.
        let mut near: Vec<(f64, usize)> = self
            .targets
            .chunks_exact(self.dim)
            .enumerate()
            .map(|(i, t)| (squared_distance(t, x), i))
            .collect();
        let k = self.neighbours.clamp(1, near.len());
        if near.len() > k {
            near.select_nth_unstable_by(k - 1, |a, b| a.0.total_cmp(&b.0));
            near.truncate(k);
        }
        let soft = self.gamma / 10.0;
        let weights: Vec<f64> = near
            .iter()
            .map(|&(d2, _)| 1.0 / (d2.sqrt() + soft))
            .collect();
        let total: f64 = weights.iter().sum();
        // The mean of the errors keeps model errors that point different ways among the
        // neighbours (where the inverse switches branch) but also the outcome noise's spread;
        // the error of the mean residual cancels zero-mean noise but also those. Their average
        // ranked the benchmark's targets best of the two and of either alone (docs/design.md
        // §6b).
        let mean_error = near
            .iter()
            .zip(&weights)
            .map(|(&(_, i), w)| w * self.errors[i])
            .sum::<f64>()
            / total;
        let mut mean_residual = vec![0.0; self.dim];
        for (&(_, i), w) in near.iter().zip(&weights) {
            let r = &self.residuals[i * self.dim..(i + 1) * self.dim];
            for (m, v) in mean_residual.iter_mut().zip(r) {
                *m += w * v / total;
            }
        }
        let zero = vec![0.0; self.dim];
        let residual_error = self.error(&mean_residual, &zero);
        let points = self.point_dim.map_or(1, |d| self.dim / d) as f64;
        let beyond = (distance - self.gamma).max(0.0) / points.sqrt();
        let expected = 0.5 * (mean_error + residual_error) + beyond;
        expected.is_finite().then_some(expected)
    }

    /// Checks that the parts fit together (after loading the map from a file).
    pub fn check(&self) -> Result<()> {
        let k = self.errors.len();
        if self.targets.len() != k * self.dim
            || self.residuals.len() != k * self.dim
            || self.episodes.len() != k
        {
            return Err(Error::IncompatibleState(
                "the error map's targets, residuals, errors and episodes differ in number".into(),
            ));
        }
        if self.neighbours < NEIGHBOURS {
            return Err(Error::IncompatibleState(format!(
                "the error map interpolates {} neighbours, fewer than {NEIGHBOURS}",
                self.neighbours
            )));
        }
        if !self.gamma.is_finite() || self.gamma <= 0.0 {
            return Err(Error::IncompatibleState(
                "the error map's radius is not positive".into(),
            ));
        }
        if self
            .targets
            .iter()
            .chain(&self.errors)
            .chain(&self.residuals)
            .any(|v| !v.is_finite())
            || self.errors.iter().any(|&e| e < 0.0)
        {
            return Err(Error::IncompatibleState(
                "the error map holds a non-finite or negative value".into(),
            ));
        }
        Ok(())
    }
}

fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum()
}

/// The distance between an outcome and its target: `|x − f(g(x))|` (8), or with `point_dim`
/// the mean over the points of that dimension that the vectors concatenate (the via-point
/// error (16), averaged over the via points). Non-finite gives `f64::INFINITY`, never NaN.
///
/// Panics if the lengths differ or are not a multiple of `point_dim` (a bug of the caller).
pub fn outcome_error(outcome: &[f64], target: &[f64], point_dim: Option<usize>) -> f64 {
    assert_eq!(
        outcome.len(),
        target.len(),
        "reaching error: outcome and target dimensions differ"
    );
    let d = point_dim.unwrap_or(target.len()).max(1);
    assert_eq!(
        target.len() % d,
        0,
        "reaching error: target is not made of whole points"
    );
    let points = target.len() / d;
    let e = outcome
        .chunks_exact(d)
        .zip(target.chunks_exact(d))
        .map(|(o, x)| squared_distance(o, x).sqrt())
        .sum::<f64>()
        / points as f64;
    if e.is_nan() { f64::INFINITY } else { e }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn interpolates_the_measurements_and_adds_the_distance_beyond() {
        let mut map = ErrorMap::new(2, 0.1, None).unwrap();
        assert_eq!(map.expected_error(&[0.0, 0.0], 0.0), None);
        assert_eq!(map.push(&[0.0, 0.0], &[0.03, 0.04], 1), Some(0.05));
        assert_eq!(map.measurement(0), (&[0.0, 0.0][..], 0.05, 1));
        map.push(&[1.0, 0.0], &[1.0, 0.2], 1);
        assert_eq!((map.len(), map.measured_at()), (2, Some(1)));
        let near_first = map.expected_error(&[0.05, 0.0], 0.0).unwrap();
        let near_second = map.expected_error(&[0.95, 0.0], 0.0).unwrap();
        assert!(0.03 < near_first && near_first < 0.07, "{near_first}");
        assert!(0.15 < near_second && near_second < 0.2, "{near_second}");
        // Beyond the workspace, the distance past γ adds.
        let beyond = map.expected_error(&[0.05, 0.0], 0.6).unwrap();
        assert!((beyond - near_first - 0.5).abs() < 1e-12);
        // A failed execution is not added.
        assert_eq!(map.push(&[2.0, 0.0], &[f64::NAN, 0.0], 2), None);
        assert_eq!((map.len(), map.measured_at()), (2, Some(1)));
        map.check().unwrap();
        assert!(map.emptied().is_empty());
    }

    #[test]
    fn per_point_errors_as_the_evaluation_measures_them() {
        assert!(ErrorMap::new(6, 0.1, Some(4)).is_err());
        let mut map = ErrorMap::new(4, 0.1, Some(2)).unwrap();
        // Two points, off by 0.3 and 0.1: mean 0.2.
        let e = map.push(&[0.0; 4], &[0.3, 0.0, 0.0, 0.1], 1).unwrap();
        assert!((e - 0.2).abs() < 1e-12);
        assert_eq!(e, outcome_error(&[0.3, 0.0, 0.0, 0.1], &[0.0; 4], Some(2)));
        // Per point, a distance d beyond γ in the stacked space is d/√2 per point.
        let x = map.expected_error(&[0.0; 4], 0.1 + 2f64.sqrt()).unwrap();
        assert!((x - 1.2).abs() < 1e-9, "{x}");
    }

    #[test]
    fn noise_averages_out_over_as_many_neighbours_as_probes() {
        use rand::SeedableRng;
        use rand_distr::{Distribution, Normal};
        // Around (0, 0) the skill is exact, around (1, 0) 1 cm off; every measurement carries
        // 2 cm of noise per coordinate, as on the benchmark's noisy arms.
        let noise = Normal::new(0.0, 0.02).unwrap();
        let mut rng = rand_chacha::ChaCha8Rng::seed_from_u64(3);
        let mut map = ErrorMap::new(2, 0.1, None).unwrap().with_neighbours(100);
        assert_eq!(map.neighbours(), 100);
        for (centre, bias) in [(0.0, 0.0), (1.0, 0.01)] {
            for i in 0..100 {
                let t = [centre + 0.001 * i as f64, 0.0];
                let o = [
                    t[0] + bias + noise.sample(&mut rng),
                    t[1] + noise.sample(&mut rng),
                ];
                map.push(&t, &o, 1);
            }
        }
        let exact = map.expected_error(&[0.05, 0.0], 0.0).unwrap();
        let off = map.expected_error(&[1.05, 0.0], 0.0).unwrap();
        // The mean error alone tells them apart by about 1.5 mm (2.5 cm of noise against
        // 2.65 cm); the mean residual cancels most of the noise and adds about half the
        // centimetre.
        assert!(off - exact > 0.003, "{exact} {off}");
        assert_eq!(
            ErrorMap::new(2, 0.1, None)
                .unwrap()
                .with_neighbours(2)
                .neighbours(),
            NEIGHBOURS
        );
    }

    #[test]
    fn a_corrupt_map_is_refused() {
        let mut map = ErrorMap::new(2, 0.1, None).unwrap();
        map.push(&[0.0, 0.0], &[0.0, 0.1], 1);
        map.errors.push(0.1);
        assert!(map.check().is_err());
    }
}
