//! Locally linear model (Appendix of the paper; Ritter 1991, as implemented by Rolf et al. 2011).
//!
//! L local linear maps `g_l(x̂) = W_l x̂ + b_l` on the scaled offsets `x̂_l = (x − p_l)/d`, blended
//! by normalised Gaussian responsibilities:
//!
//! `y(x) = Σ_l ψ_l(x) g_l(x̂_l)`, `ψ_l(x) = exp(−|x̂_l|²) / Σ_k exp(−|x̂_k|²)`.
//!
//! Training, per sample `(x_n, y_n, w_n)` in order:
//! 1. if no centre lies within `d` of `x_n`, a centre `p = x_n` is added with `b = y(x_n)` (the
//!    current prediction) and the nearest centre's `W`. Its own map then gives `y(x_n)` at `x_n`,
//!    so the blend at `x_n` is unchanged, and where the model is one affine function (a single
//!    centre) it stays exactly that function everywhere;
//! 2. one gradient step on `E = ½ w_n |e|²`, `e = y_n − y(x_n)`, with the responsibilities held
//!    fixed as blend factors. `∂y/∂b_l = ψ_l I` and `∂y_j/∂W_l[j, i] = ψ_l x̂_li`, so
//!    `−∂E/∂b_l = w_n ψ_l e` and `−∂E/∂W_l = w_n ψ_l e x̂_lᵀ`, and the step is
//!
//!    `b_l += α ψ_l e`, `W_l += α ψ_l e x̂_lᵀ`, with `α = min(η w_n, 1/s)`,
//!    `s = Σ_l ψ_l² (1 + |x̂_l|²)`.
//!
//! η multiplies the raw gradient, not a normalised one: the paper (after Rolf et al. 2011) asks
//! for plain online gradient descent on the weighted squared error "with learning rate η", and
//! its η = 0.25 was tuned for that rule; the factor 2 of `d|e|²` is folded into η, as in the
//! usual LLM rule. The step moves the prediction at `x_n` by `α s e`, i.e. removes the share
//! `α s` of the sample's error. After step 1 the nearest centre is within `d` (`|x̂| ≤ 1`),
//! which bounds `ψ_l (1 + |x̂_l|²) ≤ 2` for every l and so `s ≤ 2`: with η = 0.25 the share is
//! at most `w_n / 2`. The cap `α ≤ 1/s` (an exact fit of the sample, the minimum of `E` along the
//! gradient) acts only for weights above `1/(η s) ≥ 2`; the efficiency criterion (3)-(4) is not
//! bounded by 1, and without the cap one large weight would overshoot the sample by a multiple
//! of its error and could make the model diverge.
//!
//! Responsibilities are computed relative to the nearest centre, `exp(−(|x̂_l|² − min_k |x̂_k|²))`,
//! which is the same after normalisation but never underflows to 0/0 far from every centre:
//! there the nearest centre's map takes over. Centres are searched by a linear scan (a few
//! hundred centres cost microseconds).

use crate::core::{BabbleRng, Check, InverseModel, Learner, Samples, Valid};
use crate::error::{Error, Result, check};
use serde::{Deserialize, Serialize};

/// Settings of the LLM learner; the defaults are the paper's planar-arm ones (Sect. 4.2).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct LlmParams {
    /// d, radius of the local models (finite, > 0): inputs are scaled by it, and a new centre
    /// is added where no centre is within d. The paper sets d = γ, the workspace radius.
    pub radius: f64,
    /// η, learning rate of the gradient step (finite, > 0; the paper: 0.25). A sample of weight
    /// w removes the share `η w s ≤ 2 η w` of its error (s: module docs). On the 10-joint planar
    /// arm (seeds 1-3, margin-5 cm targets) 0.1 to 1 learn well, faster with larger η: median
    /// errors after 1000 episodes of 1.2-1.6 cm at 0.1, 0.6-0.8 cm at 0.25 and 0.5-0.7 cm at 1,
    /// but 8-10 cm at 0.05. Larger values are not rejected, because the step is capped at an
    /// exact fit and cannot diverge; but from η = 1/(2w) on the cap can act, such a step fits
    /// the latest sample exactly and overwrites what the nearby maps knew (η = 4 stalls at
    /// about 2 cm).
    pub learning_rate: f64,
}

impl Default for LlmParams {
    fn default() -> Self {
        LlmParams {
            radius: 0.1,
            learning_rate: 0.25,
        }
    }
}

impl Check for LlmParams {
    fn check_ref(&self) -> Result<()> {
        // Below a micrometre every sample would open a local model of its own.
        check::in_range("llm.radius", self.radius, 1e-6, 1e6)?;
        check::in_range("llm.learning_rate", self.learning_rate, 1e-9, 1.0)?;
        Ok(())
    }
}

impl Learner for Valid<LlmParams> {
    type Model = Llm;

    /// The LLM has no random initialisation: `rng` is not drawn from.
    fn init(&self, x_ini: &[f64], y_ini: &[f64], _rng: &mut BabbleRng) -> Result<Llm> {
        Llm::new(self.clone(), x_ini, y_ini)
    }
}

/// A trained locally linear model; see the [module docs](self).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Llm {
    params: LlmParams,
    input_dim: usize,
    output_dim: usize,
    /// L × M: row l is the centre `p_l`.
    centres: Vec<f64>,
    /// L blocks of N × M, each row-major: block l is `W_l` (row j maps `x̂` to output j).
    slopes: Vec<f64>,
    /// L × N: row l is the offset `b_l`.
    offsets: Vec<f64>,
    /// Beyond this `|x̂_l|² − min_k |x̂_k|²` a centre's responsibility is taken as 0:
    /// [`NEGLIGIBLE`] for the LLM itself (and in every file that lacks it), smaller for the
    /// hybrid's residual ([`Llm::with_cutoff`]).
    #[serde(default = "negligible", skip_serializing_if = "is_negligible")]
    cutoff: f64,
}

fn negligible() -> f64 {
    NEGLIGIBLE
}

fn is_negligible(c: &f64) -> bool {
    *c == NEGLIGIBLE
}

impl Llm {
    /// An LLM with the single centre `p_1 = x1`, `W_1 = 0`, `b_1 = y1` (Appendix): it predicts
    /// `y1` everywhere.
    pub fn new(params: Valid<LlmParams>, x1: &[f64], y1: &[f64]) -> Result<Self> {
        let params = params.into_inner();
        let (m, n) = (x1.len(), y1.len());
        check::at_least("input dimension", m, 1)?;
        check::at_least("output dimension", n, 1)?;
        check::finite("initial outcome", x1)?;
        check::finite("initial action", y1)?;
        Ok(Llm {
            params,
            input_dim: m,
            output_dim: n,
            centres: x1.to_vec(),
            slopes: vec![0.0; n * m],
            offsets: y1.to_vec(),
            cutoff: NEGLIGIBLE,
        })
    }

    /// [`Llm::new`] with responsibilities cut off where `|x̂_l|² − min_k |x̂_k|²` exceeds
    /// `cutoff` (from 1 to [`NEGLIGIBLE`], the LLM's own): a smaller cutoff
    /// blends fewer centres, so that predictions and steps cost less.
    pub fn with_cutoff(
        params: Valid<LlmParams>,
        x1: &[f64],
        y1: &[f64],
        cutoff: f64,
    ) -> Result<Self> {
        check::in_range("LLM responsibility cutoff", cutoff, 1.0, NEGLIGIBLE)?;
        Ok(Llm {
            cutoff,
            ..Llm::new(params, x1, y1)?
        })
    }

    /// The responsibility cutoff (see [`Llm::with_cutoff`]).
    pub fn cutoff(&self) -> f64 {
        self.cutoff
    }

    /// The settings this model was made with.
    pub fn params(&self) -> &LlmParams {
        &self.params
    }

    /// L, the number of local linear models (centres).
    pub fn centres(&self) -> usize {
        self.offsets.len() / self.output_dim
    }

    fn centre(&self, l: usize) -> &[f64] {
        &self.centres[l * self.input_dim..(l + 1) * self.input_dim]
    }

    /// `|x − p_l|²`, unscaled.
    fn sq_distance(&self, l: usize, x: &[f64]) -> f64 {
        self.centre(l)
            .iter()
            .zip(x)
            .map(|(p, v)| (v - p) * (v - p))
            .sum()
    }

    /// Index and squared distance of the centre nearest to `x` (the first one on ties).
    fn nearest(&self, x: &[f64]) -> (usize, f64) {
        let mut best = (0, f64::INFINITY);
        for l in 0..self.centres() {
            let q = self.sq_distance(l, x);
            if q < best.1 {
                best = (l, q);
            }
        }
        best
    }

    /// Writes `x̂_l = (x − p_l)/d` into `xh` and returns `|x̂_l|²`.
    fn scaled_offset(&self, l: usize, x: &[f64], xh: &mut [f64]) -> f64 {
        let d = self.params.radius;
        let mut q = 0.0;
        for ((o, v), p) in xh.iter_mut().zip(x).zip(self.centre(l)) {
            *o = (v - p) / d;
            q += *o * *o;
        }
        q
    }

    /// Adds `y_j += f · (W_l x̂ + b_l)_j` for every output j.
    fn add_local(&self, l: usize, xh: &[f64], f: f64, y: &mut [f64]) {
        let (m, n) = (self.input_dim, self.output_dim);
        let w = &self.slopes[l * n * m..(l + 1) * n * m];
        let b = &self.offsets[l * n..(l + 1) * n];
        for (j, yj) in y.iter_mut().enumerate() {
            let lin: f64 = w[j * m..(j + 1) * m]
                .iter()
                .zip(xh)
                .map(|(a, v)| a * v)
                .sum();
            *yj += f * (lin + b[j]);
        }
    }

    /// Adds the centre `p = x` with `b = y(x)` and the nearest centre's `W` if no centre lies
    /// within the radius of `x`; returns whether it did.
    fn insert_if_far(&mut self, x: &[f64]) -> bool {
        let (near, q) = self.nearest(x);
        let d = self.params.radius;
        if q <= d * d {
            return false;
        }
        let (m, n) = (self.input_dim, self.output_dim);
        let b = self.predict(x);
        self.centres.extend_from_slice(x);
        self.slopes
            .extend_from_within(near * n * m..(near + 1) * n * m);
        self.offsets.extend_from_slice(&b);
        true
    }

    /// Learns one sample: a centre where needed, then the capped gradient step of the module docs.
    fn learn_one(&mut self, x: &[f64], y: &[f64], w: f64, scratch: &mut Scratch) {
        // Only positive finite weights carry information; anything else would corrupt the model.
        if !(w > 0.0 && w.is_finite()) || x.iter().chain(y).any(|v| !v.is_finite()) {
            return;
        }
        self.insert_if_far(x);
        let (m, n, l_count) = (self.input_dim, self.output_dim, self.centres());
        let Scratch {
            xh,
            q,
            active,
            psi,
            e,
        } = scratch;
        xh.resize(l_count * m, 0.0);
        q.clear();
        for l in 0..l_count {
            let ql = self.scaled_offset(l, x, &mut xh[l * m..(l + 1) * m]);
            q.push(ql);
        }
        let q_min = q.iter().copied().fold(f64::INFINITY, f64::min);
        // Only the centres within the cutoff have a responsibility; the sums below skip the
        // others, whose terms are exact zeros, so the result has the same bits as sums over
        // all centres, in fewer passes over them.
        active.clear();
        psi.clear();
        for (l, &ql) in q.iter().enumerate() {
            let r = relative_responsibility(q_min, ql, self.cutoff);
            if r > 0.0 {
                active.push(l);
                psi.push(r);
            }
        }
        let norm: f64 = psi.iter().sum();
        psi.iter_mut().for_each(|p| *p /= norm);

        // e = y_n − y(x_n), with the responsibilities just computed.
        e.clear();
        e.resize(n, 0.0);
        for (&l, &p) in active.iter().zip(psi.iter()) {
            if p > 0.0 {
                self.add_local(l, &xh[l * m..(l + 1) * m], p, e);
            }
        }
        e.iter_mut().zip(y).for_each(|(ej, yj)| *ej = yj - *ej);

        let s: f64 = active
            .iter()
            .zip(psi.iter())
            .map(|(&l, p)| p * p * (1.0 + q[l]))
            .sum();
        let alpha = (self.params.learning_rate * w).min(1.0 / s);
        for (&l, &p) in active.iter().zip(psi.iter()) {
            if p <= 0.0 {
                continue;
            }
            let f = alpha * p;
            let xl = &xh[l * m..(l + 1) * m];
            let wl = &mut self.slopes[l * n * m..(l + 1) * n * m];
            let bl = &mut self.offsets[l * n..(l + 1) * n];
            for j in 0..n {
                let fe = f * e[j];
                bl[j] += fe;
                wl[j * m..(j + 1) * m]
                    .iter_mut()
                    .zip(xl)
                    .for_each(|(a, v)| *a += fe * v);
            }
        }
    }
}

/// Beyond this `|x̂_l|² − min_k |x̂_k|²` the LLM takes a centre's responsibility as 0.
///
/// `exp(−40) ≈ 4·10⁻¹⁸` relative to the nearest centre's factor 1 moves no output by as much as
/// its rounding step (2⁻⁵³ relative) unless that far map's extrapolated output is some 25 times
/// the prediction. Skipping these centres spares their `exp` and linear map: on the 10-joint
/// planar arm after 3000 episodes 55 % of the 125 centres lie beyond √40·d of a test target,
/// and a prediction took about 4 µs instead of 5.5 µs (measured on a loaded machine).
pub const NEGLIGIBLE: f64 = 40.0;

/// `exp(−(q − q_min))`, or 0 beyond `cutoff` (the LLM's: [`NEGLIGIBLE`]).
fn relative_responsibility(q_min: f64, q: f64, cutoff: f64) -> f64 {
    if q - q_min > cutoff {
        0.0
    } else {
        (q_min - q).exp()
    }
}

/// Buffers of one `learn` call, reused across its samples.
#[derive(Default)]
struct Scratch {
    /// L × M scaled offsets `x̂_l`.
    xh: Vec<f64>,
    /// `|x̂_l|²`.
    q: Vec<f64>,
    /// The centres with a responsibility above 0, ascending.
    active: Vec<usize>,
    /// Their normalised responsibilities ψ_l, in the order of `active`.
    psi: Vec<f64>,
    /// Output-sized: the prediction, then the error.
    e: Vec<f64>,
}

impl InverseModel for Llm {
    fn input_dim(&self) -> usize {
        self.input_dim
    }

    fn is_finite(&self) -> bool {
        self.offsets
            .iter()
            .chain(&self.slopes)
            .all(|v| v.is_finite())
    }

    fn check(&self) -> Result<()> {
        self.params.check_ref()?;
        check::in_range("LLM responsibility cutoff", self.cutoff, 1.0, NEGLIGIBLE)?;
        let (m, n) = (self.input_dim, self.output_dim);
        let l = self.centres.len() / m.max(1);
        if m == 0
            || n == 0
            || l == 0
            || self.centres.len() != l * m
            || self.slopes.len() != l * n * m
            || self.offsets.len() != l * n
        {
            return Err(Error::IncompatibleState(format!(
                "LLM of {} centre values, {} slope values and {} offsets does not fit {m} inputs and {n} outputs",
                self.centres.len(),
                self.slopes.len(),
                self.offsets.len()
            )));
        }
        Ok(())
    }

    fn output_dim(&self) -> usize {
        self.output_dim
    }

    /// One scan over the centres for their distances (kept in a buffer per thread), then the
    /// blend of those within the cutoff; prediction allocates nothing for inputs of up to 16
    /// dimensions once a thread's buffer has grown.
    ///
    /// The output is finite for finite `x` as long as the scaled distances `|x − p_l|/d` stay
    /// representable when squared (below about 10^154); beyond, the linear extrapolation itself
    /// would overflow.
    fn predict_into(&self, x: &[f64], y: &mut [f64]) {
        let mut buf = [0.0; 16];
        let mut heap;
        let xh: &mut [f64] = if self.input_dim <= buf.len() {
            &mut buf[..self.input_dim]
        } else {
            heap = vec![0.0; self.input_dim];
            &mut heap
        };
        // One buffer of the |x̂_l|² per thread, so that the blend recomputes the offsets of only
        // the centres within the cutoff (`&self` cannot reach the learner's own buffers).
        thread_local! {
            static SQ: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
        }
        y.iter_mut().for_each(|v| *v = 0.0);
        let mut norm = 0.0;
        SQ.with_borrow_mut(|sq| {
            sq.clear();
            // The same expression as in the blend below, so that the nearest centre's factor
            // is exactly 1 and no other exceeds it (distances computed another way differ by
            // rounding, which at |x̂|² ~ 10^200 is itself a huge exponent).
            sq.extend((0..self.centres()).map(|l| self.scaled_offset(l, x, xh)));
            let q_min = sq.iter().copied().fold(f64::INFINITY, f64::min);
            for (l, &q) in sq.iter().enumerate() {
                // Relative to the nearest centre (whose factor is 1), so the sum is at least 1.
                let r = relative_responsibility(q_min, q, self.cutoff);
                if r > 0.0 {
                    self.scaled_offset(l, x, xh);
                    norm += r;
                    self.add_local(l, xh, r, y);
                }
            }
        });
        y.iter_mut().for_each(|v| *v /= norm);
    }

    fn learn(&mut self, samples: &Samples) {
        let mut scratch = Scratch::default();
        for i in 0..samples.len() {
            self.learn_one(
                samples.input(i),
                samples.output(i),
                samples.weight(i),
                &mut scratch,
            );
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::{RngExt, SeedableRng};

    fn one(x: &[f64], y: &[f64], w: f64) -> Samples {
        let mut s = Samples::new(x.len(), y.len());
        s.push(x, y, w);
        s
    }

    fn max_diff(a: &[f64], b: &[f64]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(u, v)| (u - v).abs())
            .fold(0.0, f64::max)
    }

    /// A 2 → 3 model trained on random samples of a smooth function around the origin.
    fn trained(seed: u64, samples: usize) -> Llm {
        let mut rng = BabbleRng::seed_from_u64(seed);
        let mut model = Llm::new(
            LlmParams::default().check().unwrap(),
            &[0.0, 0.0],
            &[0.0, 1.0, -1.0],
        )
        .unwrap();
        for _ in 0..samples {
            let x: [f64; 2] = [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)];
            let y = [x[0] + x[1], (4.0 * x[0]).sin(), x[1] * x[1]];
            model.learn(&one(&x, &y, rng.random_range(0.1..1.0)));
        }
        model
    }

    #[test]
    fn first_sample_is_reproduced() {
        let (x1, y1) = ([0.3, -0.7], [1.5, -2.25, 0.125]);
        let model = Llm::new(LlmParams::default().check().unwrap(), &x1, &y1).unwrap();
        assert_eq!(model.centres(), 1);
        assert_eq!(model.predict(&x1), y1);
        // W_1 = 0: the same action everywhere.
        assert!(max_diff(&model.predict(&[5.0, 3.0]), &y1) < 1e-15);
    }

    #[test]
    fn new_centre_only_beyond_radius() {
        let mut model =
            Llm::new(LlmParams::default().check().unwrap(), &[0.0, 0.0], &[1.0]).unwrap();
        model.learn(&one(&[0.099, 0.0], &[2.0], 1.0));
        assert_eq!(model.centres(), 1, "a sample within d made a centre");
        model.learn(&one(&[0.0, -0.101], &[2.0], 1.0));
        assert_eq!(model.centres(), 2, "a sample beyond d made no centre");
        assert_eq!(model.centre(1), &[0.0, -0.101]);
        // Within d of the new centre, beyond d of the first one.
        model.learn(&one(&[0.0, -0.19], &[2.0], 1.0));
        assert_eq!(model.centres(), 2);
    }

    #[test]
    fn adding_a_centre_keeps_the_prediction() {
        let mut model = trained(4, 300);
        let before_l = model.centres();
        assert!(before_l > 10, "only {before_l} centres");
        // Beyond d of every centre (all lie within the sampled square).
        let x = [0.42, -0.05];
        let before = model.predict(&x);
        assert!(model.insert_if_far(&x));
        assert_eq!(model.centres(), before_l + 1);
        let after = model.predict(&x);
        assert!(max_diff(&before, &after) < 1e-12, "{before:?} -> {after:?}");

        // One centre with a non-zero slope: the new centre continues its affine map exactly,
        // so the function does not change anywhere.
        let mut single = Llm::new(
            LlmParams::default().check().unwrap(),
            &[0.0, 0.0],
            &[1.0, 2.0],
        )
        .unwrap();
        single.learn(&one(&[0.05, 0.02], &[1.5, 1.0], 1.0));
        single.learn(&one(&[-0.03, 0.06], &[0.5, 2.5], 1.0));
        assert_eq!(single.centres(), 1);
        let probes = [[0.0, 0.0], [0.3, 0.1], [0.15, -0.2], [-0.4, 0.4]];
        let old: Vec<Vec<f64>> = probes.iter().map(|p| single.predict(p)).collect();
        assert!(single.insert_if_far(&[0.2, 0.0]));
        for (p, o) in probes.iter().zip(&old) {
            let new = single.predict(p);
            assert!(max_diff(&new, o) < 1e-12, "at {p:?}: {o:?} -> {new:?}");
        }
    }

    #[test]
    fn single_centre_step_has_the_closed_form() {
        let (x1, y1) = ([0.3, -0.2], [1.0, 2.0, -1.0]);
        let mut model = Llm::new(LlmParams::default().check().unwrap(), &x1, &y1).unwrap();
        // x̂ = (0.5, −0.3), |x̂|² = 0.34, within d. e = y − y1 = (1, −2, 2), α = η w = 0.2.
        let x = [0.35, -0.23];
        let y = [2.0, 0.0, 1.0];
        model.learn(&one(&x, &y, 0.8));
        assert_eq!(model.centres(), 1);
        let e = [1.0, -2.0, 2.0];
        let xh = [0.5, -0.3];
        for j in 0..3 {
            assert!((model.offsets[j] - (y1[j] + 0.2 * e[j])).abs() < 1e-12);
            for i in 0..2 {
                assert!((model.slopes[j * 2 + i] - 0.2 * e[j] * xh[i]).abs() < 1e-12);
            }
        }
        // y(x) = W x̂ + b moves by α (1 + |x̂|²) e = 0.268 e.
        let expected: Vec<f64> = (0..3).map(|j| y1[j] + 0.268 * e[j]).collect();
        let got = model.predict(&x);
        assert!(max_diff(&got, &expected) < 1e-12, "{got:?} vs {expected:?}");
    }

    #[test]
    fn large_weight_fits_the_sample_without_overshoot() {
        let (x1, y1) = ([0.0], [1.0, -1.0]);
        let x = [0.06];
        let y = [3.0, 0.0];
        // η w (1 + |x̂|²) = 0.25 · 10 · 1.36 = 3.4 > 1: the cap 1/s applies and fits exactly.
        let mut model = Llm::new(LlmParams::default().check().unwrap(), &x1, &y1).unwrap();
        model.learn(&one(&x, &y, 10.0));
        assert!(
            max_diff(&model.predict(&x), &y) < 1e-12,
            "{:?}",
            model.predict(&x)
        );
        // Just below the cap the raw step applies: share 0.25 · 2.9 · 1.36 = 0.986.
        let mut model = Llm::new(LlmParams::default().check().unwrap(), &x1, &y1).unwrap();
        model.learn(&one(&x, &y, 2.9));
        let share = 0.25 * 2.9 * 1.36;
        let expected = [1.0 + share * 2.0, -1.0 + share];
        assert!(max_diff(&model.predict(&x), &expected) < 1e-12);
    }

    #[test]
    fn zero_or_invalid_weight_changes_nothing() {
        let mut model = trained(2, 100);
        let before = serde_json::to_string(&model).unwrap();
        for w in [0.0, -1.0, f64::NAN, f64::INFINITY] {
            model.learn(&one(&[5.0, 5.0], &[1.0, 2.0, 3.0], w));
            model.learn(&one(&[0.01, 0.0], &[1.0, 2.0, 3.0], w));
        }
        model.learn(&one(&[f64::NAN, 0.0], &[1.0, 2.0, 3.0], 1.0));
        model.learn(&one(&[0.0, 0.0], &[1.0, f64::INFINITY, 3.0], 1.0));
        assert_eq!(serde_json::to_string(&model).unwrap(), before);
    }

    #[test]
    fn learns_a_linear_function() {
        // y = A x + c on x ∈ [−1, 1], from a wrong start; every local map can represent it exactly.
        // The blend has slow directions (an offset traded against a neighbour's slope), so the
        // error keeps shrinking slowly: measured 2.9e-3 mean, 1.1e-2 max after 5000 samples.
        let f = |x: f64| [2.0 * x + 0.5, -0.7 * x - 1.0];
        let mut rng = BabbleRng::seed_from_u64(7);
        let mut model =
            Llm::new(LlmParams::default().check().unwrap(), &[0.0], &[0.0, 0.0]).unwrap();
        let grid: Vec<f64> = (0..=180).map(|i| -0.9 + 0.01 * i as f64).collect();
        let errors = |model: &Llm| -> Vec<f64> {
            grid.iter()
                .map(|&x| max_diff(&model.predict(&[x]), &f(x)))
                .collect()
        };
        let untrained = errors(&model).iter().sum::<f64>() / grid.len() as f64;
        let mut batch = Samples::new(1, 2);
        for _ in 0..500 {
            batch.clear();
            for _ in 0..10 {
                let x = rng.random_range(-1.0..1.0);
                batch.push(&[x], &f(x), rng.random_range(0.5..=1.0));
            }
            model.learn(&batch);
        }
        // About one centre per d along the 2 m interval.
        assert!(
            (10..=25).contains(&model.centres()),
            "{} centres",
            model.centres()
        );
        let e = errors(&model);
        let mean = e.iter().sum::<f64>() / e.len() as f64;
        let worst = e.iter().copied().fold(0.0, f64::max);
        assert!(
            mean < 5e-3 && worst < 2e-2,
            "mean error {mean}, max {worst} (untrained mean {untrained})"
        );
    }

    #[test]
    fn far_away_input_gives_finite_output() {
        let model = trained(3, 200);
        for x in [[3.0, 0.0], [1e3, -1e3], [-1e100, 1e100]] {
            // exp(−|x̂|²) of every centre underflows to 0 here.
            let y = model.predict(&x);
            assert!(y.iter().all(|v| v.is_finite()), "{x:?} -> {y:?}");
        }
        // Far away the nearest centre's map alone answers.
        let x = [1e3, 0.0];
        let (near, _) = model.nearest(&x);
        let mut xh = [0.0; 2];
        model.scaled_offset(near, &x, &mut xh);
        let mut expected = [0.0; 3];
        model.add_local(near, &xh, 1.0, &mut expected);
        assert!(max_diff(&model.predict(&x), &expected) <= 1e-9 * expected[0].abs().max(1.0));
        // Learning far away adds a centre and stays finite.
        let mut model = model;
        model.learn(&one(&[1e3, -1e3], &[0.0, 0.0, 0.0], 1.0));
        assert!(model.predict(&[1e3, -1e3]).iter().all(|v| v.is_finite()));
    }

    #[test]
    fn serde_round_trip_keeps_the_model() {
        let model = trained(5, 100);
        let back: Llm = serde_json::from_str(&serde_json::to_string(&model).unwrap()).unwrap();
        assert_eq!(back.centres(), model.centres());
        assert_eq!(back.predict(&[0.1, 0.2]), model.predict(&[0.1, 0.2]));
        let p: LlmParams = serde_json::from_str(r#"{"radius": 0.2}"#).unwrap();
        assert_eq!(p.learning_rate, 0.25);
        assert!(serde_json::from_str::<LlmParams>(r#"{"radius": 0.2, "eta": 1}"#).is_err());
    }

    #[test]
    fn cutoff_is_kept_and_the_llms_own_is_not_written() {
        let p = LlmParams::default().check().unwrap();
        let plain = trained(6, 50);
        // Files of the LLM itself keep their form (and older files load).
        assert!(!serde_json::to_string(&plain).unwrap().contains("cutoff"));
        let mut cut = Llm::with_cutoff(p.clone(), &[0.0, 0.0], &[0.0, 1.0, -1.0], 4.0).unwrap();
        let mut same = Llm::with_cutoff(p.clone(), &[0.0, 0.0], &[0.0, 1.0, -1.0], 40.0).unwrap();
        let mut rng = BabbleRng::seed_from_u64(6);
        for _ in 0..50 {
            let x: [f64; 2] = [rng.random_range(-0.3..0.3), rng.random_range(-0.3..0.3)];
            let y = [x[0] + x[1], (4.0 * x[0]).sin(), x[1] * x[1]];
            let w = rng.random_range(0.1..1.0);
            cut.learn(&one(&x, &y, w));
            same.learn(&one(&x, &y, w));
        }
        // The LLM's own cutoff is the plain LLM, bit for bit; a smaller one blends fewer maps.
        assert_eq!(
            serde_json::to_string(&same).unwrap(),
            serde_json::to_string(&plain).unwrap()
        );
        assert_ne!(cut.predict(&[0.1, 0.1]), plain.predict(&[0.1, 0.1]));
        let back: Llm = serde_json::from_str(&serde_json::to_string(&cut).unwrap()).unwrap();
        back.check().unwrap();
        assert_eq!(back.cutoff(), 4.0);
        assert_eq!(back.predict(&[0.1, 0.1]), cut.predict(&[0.1, 0.1]));
        for bad in [0.5, 41.0, f64::NAN] {
            assert!(
                Llm::with_cutoff(p.clone(), &[0.0], &[1.0], bad).is_err(),
                "{bad}"
            );
        }
    }

    #[test]
    fn rejects_bad_settings() {
        for (bad, name) in [
            (0.0, "llm.radius"),
            (-0.1, "llm.radius"),
            (f64::NAN, "llm.radius"),
            (f64::INFINITY, "llm.radius"),
        ] {
            let p = LlmParams {
                radius: bad,
                ..LlmParams::default()
            };
            let err = p.check().unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        }
        for bad in [0.0, -0.25, f64::NAN, f64::INFINITY] {
            let p = LlmParams {
                learning_rate: bad,
                ..LlmParams::default()
            };
            let err = p.check().unwrap_err().to_string();
            assert!(err.contains("llm.learning_rate"), "{err}");
        }
        let p = LlmParams::default().check().unwrap();
        assert!(Llm::new(p.clone(), &[], &[1.0]).is_err());
        assert!(Llm::new(p.clone(), &[0.0], &[]).is_err());
        assert!(Llm::new(p.clone(), &[f64::NAN], &[1.0]).is_err());
        assert!(Llm::new(p, &[0.0], &[f64::INFINITY]).is_err());
    }

    #[test]
    fn skill_babbling_learns_the_ten_joint_arm() {
        let (start, end, b) =
            crate::learners::testing::babble_ten_joints(LlmParams::default().check().unwrap(), 300);
        assert!(b.model().centres() > 20, "{} centres", b.model().centres());
        assert!(
            end < 0.5 * start,
            "median error {start} m at episode 0, {end} m at 300"
        );
    }
}
