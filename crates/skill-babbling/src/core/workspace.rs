//! The workspace model (what has been explored so far) and how exploration seeds are chosen.

use super::BabbleRng;
use crate::error::{Error, Result, check};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// A model of the explored part of task space that also provides exploration seeds.
pub trait WorkspaceModel: Send + Sync {
    /// Dimension of task space.
    fn dim(&self) -> usize;
    /// Number of prototypes.
    fn len(&self) -> usize;
    /// Whether the model holds no prototype.
    fn is_empty(&self) -> bool {
        self.len() == 0
    }
    /// Prototype `i`.
    fn prototype(&self, i: usize) -> &[f64];
    /// Age of prototype `i`: 1 when added, +1 each time it served as seed.
    fn age(&self, i: usize) -> u64;
    /// The ages of all prototypes, in order: borrowed where the model stores them so, which
    /// spares seed selection one virtual call per prototype (thousands in 6-D task spaces).
    fn all_ages(&self) -> std::borrow::Cow<'_, [u64]> {
        (0..self.len()).map(|i| self.age(i)).collect()
    }
    /// Records that prototype `i` served as exploration seed.
    fn visit(&mut self, i: usize);
    /// Undoes one [`WorkspaceModel::visit`] of prototype `i` (a withdrawn proposal).
    fn unvisit(&mut self, i: usize);
    /// Integrates an observed outcome; returns whether it became a new prototype.
    fn integrate(&mut self, x: &[f64]) -> bool;
    /// Whether `x` lies inside the explored workspace.
    fn contains(&self, x: &[f64]) -> bool;
    /// How far `x` lies from the explored workspace's nearest prototype, task-space units
    /// (infinite when the model is empty): the expected error grows with it outside.
    fn distance(&self, x: &[f64]) -> f64 {
        (0..self.len())
            .map(|i| squared_distance(self.prototype(i), x))
            .fold(f64::INFINITY, f64::min)
            .sqrt()
    }
    /// Checks that the model's parts fit together (e.g. after loading it from a file).
    fn check(&self) -> Result<()> {
        Ok(())
    }
    /// The radius γ within which an outcome counts as explored, where the model has one.
    fn radius(&self) -> Option<f64> {
        None
    }
}

/// The paper's workspace model (Sect. 3.2.2): hyper-spheres of radius γ around prototypes.
///
/// An outcome farther than γ from every prototype becomes a new prototype with age 1.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct Prototypes {
    dim: usize,
    radius: f64,
    centres: Vec<f64>,
    ages: Vec<u64>,
    #[serde(skip)]
    lanes: Lanes,
}

/// The prototypes again, eight to a block and by dimension within a block (value `k` of
/// prototype `8 b + j` at `8 d b + 8 k + j`; an incomplete last block padded with +∞), so that
/// the search of a task space above 3-D runs on whole vectors: a 6-D via-point task grows to
/// 11,000 prototypes, and their one-by-one scan was about 40 % of its run time. Derived from
/// the centres, so neither saved nor compared; rebuilt when it does not match them (after
/// loading).
#[derive(Clone, Debug, Default)]
struct Lanes(Vec<f64>);

impl PartialEq for Lanes {
    fn eq(&self, _: &Lanes) -> bool {
        true
    }
}

/// Prototypes per block of [`Lanes`].
const LANES: usize = 8;

impl Prototypes {
    /// An empty model in `dim`-dimensional task space with sphere radius `gamma` (> 0).
    pub fn new(dim: usize, gamma: f64) -> Result<Self> {
        check::at_least("task dimension", dim, 1)?;
        check::scale("gamma", gamma)?;
        Ok(Prototypes {
            dim,
            radius: gamma,
            centres: Vec::new(),
            ages: Vec::new(),
            lanes: Lanes::default(),
        })
    }

    /// The sphere radius γ.
    pub fn radius(&self) -> f64 {
        self.radius
    }

    /// All ages, in prototype order.
    pub fn ages(&self) -> &[u64] {
        &self.ages
    }

    /// Distance from `x` to the nearest prototype (infinite when empty).
    pub fn nearest_distance(&self, x: &[f64]) -> f64 {
        // The planar arms' task space is 2-D, bin picking's 3-D: there the loop runs on whole
        // vectors (it took about 4 µs of a 10-joint episode at a few hundred prototypes, one
        // dependent `min` per prototype). The minimum of the same squared distances, so the
        // same bits.
        let nearest_sq = match self.dim {
            2 => nearest_squared_of::<2>(&self.centres, x),
            3 => nearest_squared_of::<3>(&self.centres, x),
            _ => None,
        };
        let nearest_sq = nearest_sq.unwrap_or_else(|| {
            self.centres
                .chunks_exact(self.dim)
                .map(|c| squared_distance(c, x))
                .fold(f64::INFINITY, f64::min)
        });
        nearest_sq.sqrt()
    }

    /// Whether some prototype lies within γ of `x`: exactly `nearest_distance(x) <= γ`, as the
    /// square root is monotonic, but it stops at the first block of eight that holds one.
    /// Newest first: seeds favour young prototypes (7), so outcomes mostly land near recent
    /// ones. In 2-D and 3-D the vectorised full search is as fast (hundreds of prototypes).
    fn within_radius(&self, x: &[f64]) -> bool {
        if matches!(self.dim, 2 | 3) || !self.lanes_match() {
            return self.nearest_distance(x) <= self.radius;
        }
        // Squared distances above this bound cannot have a root ≤ γ; it spares most roots.
        let bound = self.radius * self.radius * (1.0 + 8.0 * f64::EPSILON);
        // Each distance is summed over the dimensions in order, the bits of `squared_distance`.
        self.lanes.0.rchunks_exact(LANES * self.dim).any(|block| {
            let mut sums = [0.0f64; LANES];
            for (lane, &xk) in block.chunks_exact(LANES).zip(x) {
                for (sum, &c) in sums.iter_mut().zip(lane) {
                    let t = c - xk;
                    *sum += t * t;
                }
            }
            sums.iter()
                .any(|&d2| d2 <= bound && d2.sqrt() <= self.radius)
        })
    }

    /// Whether [`Lanes`] holds exactly the centres' blocks.
    fn lanes_match(&self) -> bool {
        self.lanes.0.len() == self.ages.len().div_ceil(LANES) * LANES * self.dim
    }

    /// Appends `x` as a prototype (centres, age 1 and lanes; the lanes rebuilt if stale).
    fn push(&mut self, x: &[f64]) {
        let stale = !self.lanes_match();
        let n = self.ages.len();
        self.centres.extend_from_slice(x);
        self.ages.push(1);
        if stale {
            self.lanes.0.clear();
            for i in 0..self.ages.len() {
                self.put_lane(i);
            }
        } else {
            self.put_lane(n);
        }
    }

    /// Writes prototype `i` into its block (which it opens when it is the block's first).
    fn put_lane(&mut self, i: usize) {
        let d = self.dim;
        if i.is_multiple_of(LANES) {
            self.lanes
                .0
                .resize(self.lanes.0.len() + LANES * d, f64::INFINITY);
        }
        let base = (i / LANES) * LANES * d + i % LANES;
        for k in 0..d {
            self.lanes.0[base + k * LANES] = self.centres[i * d + k];
        }
    }

    /// Adds `x` as a prototype regardless of distance (used for the initial outcome).
    pub fn insert(&mut self, x: &[f64]) -> Result<()> {
        if x.len() != self.dim {
            return Err(Error::dimension("prototype", self.dim, x.len()));
        }
        check::finite("prototype", x)?;
        self.push(x);
        Ok(())
    }
}

/// `Σ_i (a_i − b_i)²`, summed in order.
#[inline(always)]
fn squared_distance(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(p, q)| (p - q) * (p - q)).sum()
}

/// [`nearest_squared`] for centres and `x` of dimension `D` (`None` if they are not).
fn nearest_squared_of<const D: usize>(centres: &[f64], x: &[f64]) -> Option<f64> {
    match (centres.as_chunks::<D>(), <&[f64; D]>::try_from(x)) {
        ((centres, []), Ok(x)) => Some(crate::simd::nearest::nearest_squared(centres, x)),
        _ => None,
    }
}

/// The smallest [`squared_distance`] from `x` to the `centres` (infinite when there are none),
/// with eight independent minima so that the loop vectorises; [`crate::simd::nearest`]
/// compiles it with AVX-512 too.
#[inline(always)]
pub(crate) fn nearest_squared<const D: usize>(centres: &[[f64; D]], x: &[f64; D]) -> f64 {
    let mut best = [f64::INFINITY; 8];
    let (groups, tail) = centres.as_chunks::<8>();
    for group in groups {
        for (b, c) in best.iter_mut().zip(group) {
            *b = b.min(squared_distance(c, x));
        }
    }
    tail.iter()
        .map(|c| squared_distance(c, x))
        .chain(best)
        .fold(f64::INFINITY, f64::min)
}

impl WorkspaceModel for Prototypes {
    fn dim(&self) -> usize {
        self.dim
    }
    fn len(&self) -> usize {
        self.ages.len()
    }
    fn prototype(&self, i: usize) -> &[f64] {
        &self.centres[i * self.dim..(i + 1) * self.dim]
    }
    fn age(&self, i: usize) -> u64 {
        self.ages[i]
    }
    fn all_ages(&self) -> std::borrow::Cow<'_, [u64]> {
        std::borrow::Cow::Borrowed(&self.ages)
    }
    fn visit(&mut self, i: usize) {
        self.ages[i] += 1;
    }
    fn unvisit(&mut self, i: usize) {
        self.ages[i] = self.ages[i].saturating_sub(1).max(1);
    }
    fn integrate(&mut self, x: &[f64]) -> bool {
        if x.len() != self.dim || x.iter().any(|v| !v.is_finite()) || self.within_radius(x) {
            return false;
        }
        self.push(x);
        true
    }
    fn contains(&self, x: &[f64]) -> bool {
        x.len() == self.dim && self.within_radius(x)
    }
    fn radius(&self) -> Option<f64> {
        Some(self.radius)
    }
    fn distance(&self, x: &[f64]) -> f64 {
        if x.len() == self.dim {
            self.nearest_distance(x)
        } else {
            f64::INFINITY
        }
    }
    fn check(&self) -> Result<()> {
        check::at_least("workspace dimension", self.dim, 1)?;
        check::scale("gamma", self.radius)?;
        if self.centres.len() != self.dim * self.ages.len() {
            return Err(Error::IncompatibleState(format!(
                "workspace model has {} centre values for {} prototypes of dimension {}",
                self.centres.len(),
                self.ages.len(),
                self.dim
            )));
        }
        check::finite("prototypes", &self.centres)?;
        if self.ages.contains(&0) {
            return Err(Error::IncompatibleState("a prototype has age 0".into()));
        }
        Ok(())
    }
}

/// Chooses the prototype that seeds the next episode.
pub trait SeedSelection: Send + Sync {
    /// Index of the next seed prototype (the workspace model is never empty here).
    fn select(&self, workspace: &dyn WorkspaceModel, rng: &mut BabbleRng) -> usize;
}

/// The paper's rule (7): prototype `n` with probability `(1/a_n) / Σ_i 1/a_i`.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct InverseAge;

impl InverseAge {
    /// The selection probabilities (7) for the current ages.
    pub fn probabilities(workspace: &dyn WorkspaceModel) -> Vec<f64> {
        let inv: Vec<f64> = (0..workspace.len())
            .map(|i| 1.0 / workspace.age(i) as f64)
            .collect();
        let total: f64 = inv.iter().sum();
        inv.into_iter().map(|v| v / total).collect()
    }
}

impl SeedSelection for InverseAge {
    fn select(&self, workspace: &dyn WorkspaceModel, rng: &mut BabbleRng) -> usize {
        let ages = workspace.all_ages();
        let n = ages.len();
        let total: f64 = ages.iter().map(|&a| 1.0 / a as f64).sum();
        let mut u = rng.random::<f64>() * total;
        for (i, &a) in ages.iter().enumerate() {
            u -= 1.0 / a as f64;
            if u < 0.0 {
                return i;
            }
        }
        // Rounding can leave a tiny remainder: the last prototype takes it.
        n - 1
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    #[test]
    fn grows_only_beyond_gamma() {
        let mut ws = Prototypes::new(2, 0.1).unwrap();
        ws.insert(&[0.0, 0.0]).unwrap();
        assert!(!ws.integrate(&[0.1, 0.0]), "exactly γ away is inside");
        assert!(ws.integrate(&[0.1000001, 0.0]));
        assert!(
            !ws.integrate(&[0.15, 0.05]),
            "within γ of the second prototype"
        );
        assert!(ws.integrate(&[0.0, -0.2]));
        assert!(!ws.integrate(&[f64::NAN, 0.0]));
        assert_eq!(ws.len(), 3);
        assert_eq!(ws.ages(), &[1, 1, 1]);
        assert!(ws.contains(&[0.05, -0.25]));
        assert!(!ws.contains(&[0.5, 0.5]));
    }

    /// The early-exit scan decides exactly as the full one, also within rounding of γ.
    #[test]
    fn early_exit_agrees_with_the_nearest_distance() {
        let mut rng = BabbleRng::seed_from_u64(7);
        let gamma = 0.1;
        let mut ws = Prototypes::new(6, gamma).unwrap();
        for _ in 0..500 {
            let c: Vec<f64> = (0..6).map(|_| rng.random::<f64>()).collect();
            ws.insert(&c).unwrap();
        }
        let mut inside = 0;
        for k in 0..20_000 {
            // Half the points within a few ulps of γ from a prototype, in a random direction.
            let base = ws.prototype(k % 500).to_vec();
            let dir: Vec<f64> = (0..6).map(|_| rng.random::<f64>() - 0.5).collect();
            let norm = dir.iter().map(|d| d * d).sum::<f64>().sqrt();
            let r = if k % 2 == 0 {
                gamma * (1.0 + (rng.random::<f64>() - 0.5) * 1e-15)
            } else {
                rng.random::<f64>() * 0.3
            };
            let x: Vec<f64> = base
                .iter()
                .zip(&dir)
                .map(|(b, d)| b + r * d / norm)
                .collect();
            let full = ws.nearest_distance(&x) <= gamma;
            assert_eq!(ws.contains(&x), full, "{x:?}");
            inside += full as usize;
        }
        assert!((5_000..19_000).contains(&inside), "{inside}");
        // Loaded from a file the lanes are missing, and are rebuilt by the next new prototype.
        let mut loaded: Prototypes =
            serde_json::from_str(&serde_json::to_string(&ws).unwrap()).unwrap();
        assert!(!loaded.lanes_match());
        assert!(loaded.integrate(&[5.0; 6]));
        assert!(loaded.lanes_match());
        for k in 0..2_000 {
            let x: Vec<f64> = (0..6).map(|_| rng.random::<f64>() * 1.2 - 0.1).collect();
            let full = loaded.nearest_distance(&x) <= gamma;
            assert_eq!(loaded.contains(&x), full, "{k}");
        }
        assert!(loaded.contains(&[5.0; 6]));
    }

    /// The vectorised 2-D and 3-D searches (AVX-512 where the CPU has it) give the bits of the
    /// plain fold over all prototypes.
    #[test]
    fn nearest_distance_equals_the_plain_minimum() {
        let mut rng = BabbleRng::seed_from_u64(3);
        for dim in [1, 2, 3] {
            let mut ws = Prototypes::new(dim, 0.01).unwrap();
            for count in 0..40 {
                let x: Vec<f64> = (0..dim).map(|_| rng.random_range(-1.0..1.0)).collect();
                let plain = ws
                    .centres
                    .chunks_exact(dim)
                    .map(|c| {
                        c.iter()
                            .zip(&x)
                            .map(|(a, b)| (a - b) * (a - b))
                            .sum::<f64>()
                    })
                    .fold(f64::INFINITY, f64::min)
                    .sqrt();
                assert_eq!(
                    ws.nearest_distance(&x).to_bits(),
                    plain.to_bits(),
                    "{count}"
                );
                if dim == 2 {
                    // The portable loop too, which CPUs without AVX-512 run.
                    let (centres, _) = ws.centres.as_chunks::<2>();
                    let portable = nearest_squared(centres, &[x[0], x[1]]).sqrt();
                    assert_eq!(portable.to_bits(), plain.to_bits(), "{count}");
                }
                ws.insert(&x).unwrap();
            }
        }
    }

    #[test]
    fn rejects_bad_radius() {
        assert!(Prototypes::new(2, 0.0).is_err());
        assert!(Prototypes::new(2, -1.0).is_err());
        assert!(Prototypes::new(2, f64::NAN).is_err());
        assert!(Prototypes::new(0, 0.1).is_err());
    }

    #[test]
    fn seed_probabilities_follow_inverse_age() {
        let mut ws = Prototypes::new(1, 0.1).unwrap();
        for x in [0.0, 1.0, 2.0] {
            ws.insert(&[x]).unwrap();
        }
        ws.visit(0); // age 2
        ws.visit(1);
        ws.visit(1);
        ws.visit(1); // age 4
        let p = InverseAge::probabilities(&ws);
        // 1/2, 1/4, 1 over 1.75
        let expected = [0.5 / 1.75, 0.25 / 1.75, 1.0 / 1.75];
        for (a, b) in p.iter().zip(expected) {
            assert!((a - b).abs() < 1e-15);
        }
        let mut rng = BabbleRng::seed_from_u64(7);
        let mut counts = [0usize; 3];
        let draws = 70_000;
        for _ in 0..draws {
            counts[InverseAge.select(&ws, &mut rng)] += 1;
        }
        for (c, e) in counts.iter().zip(expected) {
            let freq = *c as f64 / draws as f64;
            // 5 standard deviations of a binomial frequency
            let sd = (e * (1.0 - e) / draws as f64).sqrt();
            assert!((freq - e).abs() < 5.0 * sd, "frequency {freq} vs {e}");
        }
    }
}
