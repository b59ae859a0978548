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

use crate::core::{BabbleRng, Check, Demonstration, InverseModel, Learner, Samples, Valid};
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

/// Unchecked settings are checked when the babbler starts.
impl Learner for LlmParams {
    type Model = Llm;
    fn init(&self, demo: &Demonstration, rng: &mut BabbleRng) -> Result<Llm> {
        self.clone().check()?.init(demo, rng)
    }
}

impl Learner for Valid<LlmParams> {
    type Model = Llm;

    /// The LLM has no random initialisation: `rng` is not drawn from.
    fn init(&self, demo: &Demonstration, _rng: &mut BabbleRng) -> Result<Llm> {
        let (x_ini, y_ini) = (&demo.outcome[..], &demo.action[..]);
        Llm::new(self.clone(), x_ini, y_ini)
    }
}

/// A trained locally linear model; see the [module docs](self).
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(from = "LlmState", into = "LlmState")]
pub struct Llm {
    params: LlmParams,
    input_dim: usize,
    output_dim: usize,
    /// L × M: row l is the centre `p_l`.
    centres: Vec<f64>,
    /// L blocks of M × N, each row-major: row i of block l holds every output's slope along
    /// `x̂_i`, `W_l[·, i]`, so that the maps and their steps run along the outputs (saved as
    /// `W_l` itself, N × M; see [`LlmState`]).
    slopes: Vec<f64>,
    /// L × N: row l is the offset `b_l`.
    offsets: Vec<f64>,
    /// Beyond this `|x̂_l|² − min_k |x̂_k|²` a centre's responsibility is taken as 0:
    /// [`NEGLIGIBLE`] for the LLM itself (and in every file that lacks it), smaller for the
    /// hybrid's residual ([`Llm::with_cutoff`]).
    cutoff: f64,
    /// M × L, by dimension: lane i holds every centre's coordinate i, so that the scan for
    /// the distances runs along the centres (derived from `centres`, not saved).
    lanes: Vec<Vec<f64>>,
    /// Whether every slope and offset is finite, kept up to date by the writes of `learn`
    /// (a non-finite value never becomes finite again under `+=`), so that
    /// [`InverseModel::is_finite`] costs nothing after each episode instead of a pass over
    /// all L (N M + N) values (2 µs of the hybrid's 107 µs per 10-joint episode).
    finite: bool,
}

/// The saved form of an [`Llm`]: its fields without what is derived from them, the slopes as
/// L blocks of N × M, each row-major (block l is `W_l`, row j maps `x̂` to output j).
#[derive(Serialize, Deserialize)]
struct LlmState {
    params: LlmParams,
    input_dim: usize,
    output_dim: usize,
    centres: Vec<f64>,
    slopes: Vec<f64>,
    offsets: Vec<f64>,
    #[serde(default = "negligible", skip_serializing_if = "is_negligible")]
    cutoff: f64,
}

/// Transposes each block of `rows × cols` values of `v` (row-major), unless `v` is no whole
/// number of blocks (a corrupt file, which `check` then rejects).
fn transpose_blocks(v: &mut [f64], rows: usize, cols: usize) {
    let size = rows * cols;
    if size == 0 || !v.len().is_multiple_of(size) {
        return;
    }
    let mut block = vec![0.0; size];
    for chunk in v.chunks_exact_mut(size) {
        block.copy_from_slice(chunk);
        for r in 0..rows {
            for c in 0..cols {
                chunk[c * rows + r] = block[r * cols + c];
            }
        }
    }
}

impl From<LlmState> for Llm {
    /// Derives the lanes and the finiteness flag (`check` then tests the shapes).
    fn from(s: LlmState) -> Self {
        let (m, n) = (s.input_dim, s.output_dim);
        let lanes = (0..m)
            .map(|i| s.centres.iter().skip(i).step_by(m).copied().collect())
            .collect();
        let finite = s.offsets.iter().chain(&s.slopes).all(|v| v.is_finite());
        let mut slopes = s.slopes;
        transpose_blocks(&mut slopes, n, m);
        Llm {
            params: s.params,
            input_dim: m,
            output_dim: n,
            centres: s.centres,
            slopes,
            offsets: s.offsets,
            cutoff: s.cutoff,
            lanes,
            finite,
        }
    }
}

impl From<Llm> for LlmState {
    fn from(l: Llm) -> Self {
        let mut slopes = l.slopes;
        transpose_blocks(&mut slopes, l.input_dim, l.output_dim);
        LlmState {
            params: l.params,
            input_dim: l.input_dim,
            output_dim: l.output_dim,
            centres: l.centres,
            slopes,
            offsets: l.offsets,
            cutoff: l.cutoff,
        }
    }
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
            lanes: x1.iter().map(|&v| vec![v]).collect(),
            finite: true,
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

    /// `|x − p_l|²`, unscaled: the reference for [`Llm::sq_distances`].
    #[cfg(test)]
    fn sq_distance(&self, l: usize, x: &[f64]) -> f64 {
        self.centre(l)
            .iter()
            .zip(x)
            .map(|(p, v)| (v - p) * (v - p))
            .sum()
    }

    /// Index and squared distance of the centre nearest to `x` (the first one on ties).
    #[cfg(test)]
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

    /// `|x − p_l|²` of every centre into `s`, summed over the dimensions in order (the bits of
    /// [`Llm::sq_distance`]), one dimension at a time along the lanes: the loop over the
    /// centres vectorises where the one over a centre's M = 2 coordinates could not.
    fn sq_distances(&self, x: &[f64], s: &mut Vec<f64>) {
        s.clear();
        s.resize(self.centres(), 0.0);
        for (lane, &v) in self.lanes.iter().zip(x) {
            for (sl, p) in s.iter_mut().zip(lane) {
                let d = v - p;
                *sl += d * d;
            }
        }
    }

    /// From the unscaled distances `scan.s`: the centres that may lie within the cutoff, with
    /// their exact `x̂_l` and `|x̂_l|²` (computed as by [`Llm::scaled_offset`]); returns
    /// `min_k |x̂_k|²`.
    ///
    /// `|x̂_l|²` is `|x − p_l|²/d²` up to a relative rounding error of about (M + 3)·2⁻⁵³ (and
    /// an absolute one from underflow far below 10⁻³⁰⁰), so the bound below, a relative margin
    /// of 10⁻⁸ and an absolute one of 10⁻³⁰⁰, keeps every centre within the cutoff of the
    /// nearest; the exact values then select them as a scan of the exact `|x̂_l|²` of all
    /// centres would, bit for bit. Where the bound is not finite (far from every centre, or a
    /// non-finite input) every centre is a candidate. Dividing by d only for the candidates
    /// saves most of the divisions and of the pass over the centres: of the 125 centres of
    /// the hybrid's residual on the 10-joint arm (cutoff 4) 7.6 per scan are candidates, and
    /// all of them lie within the cutoff.
    fn candidates(&self, x: &[f64], s_min: f64, scan: &mut Scan) -> f64 {
        let (m, d) = (self.input_dim, self.params.radius);
        let Scan { s, cand, q, xh } = scan;
        let bound = (s_min + self.cutoff * d * d) * (1.0 + 1e-8) + 1e-300;
        cand.clear();
        if bound.is_finite() {
            // Eight centres' comparisons at a time into a bit mask, then the few set bits: a
            // filter's branch per centre mispredicted for the 8 of 130 centres that pass
            // (330 ns per scan, 7 µs per 10-joint episode).
            let chunks = s.chunks_exact(8);
            let tail = chunks.len() * 8;
            for (c, v) in chunks.enumerate() {
                let mut mask = v
                    .iter()
                    .enumerate()
                    .fold(0u32, |acc, (i, &v)| acc | (u32::from(v <= bound) << i));
                while mask != 0 {
                    cand.push(c * 8 + mask.trailing_zeros() as usize);
                    mask &= mask - 1;
                }
            }
            cand.extend((tail..s.len()).filter(|&l| s[l] <= bound));
        } else {
            cand.extend(0..s.len());
        }
        q.clear();
        xh.resize(cand.len() * m, 0.0);
        for (&l, o) in cand.iter().zip(xh.chunks_exact_mut(m)) {
            q.push(self.scaled_offset(l, x, o));
        }
        q.iter().copied().fold(f64::INFINITY, f64::min)
    }

    /// The blend `y(x)` from a scan filled by [`Llm::candidates`] at `x`.
    fn blend(&self, scan: &Scan, q_min: f64, y: &mut [f64]) {
        let m = self.input_dim;
        y.iter_mut().for_each(|v| *v = 0.0);
        let mut norm = 0.0;
        for ((&l, &q), xh) in scan.cand.iter().zip(&scan.q).zip(scan.xh.chunks_exact(m)) {
            // Relative to the nearest centre (whose factor is 1), so the sum is at least 1.
            let r = relative_responsibility(q_min, q, self.cutoff);
            if r > 0.0 {
                norm += r;
                self.add_local(l, xh, r, y);
            }
        }
        y.iter_mut().for_each(|v| *v /= norm);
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
    ///
    /// Eight outputs at a time along the rows of the transposed block, each `(W_l x̂)_j`
    /// summed as `((W_j0 x̂_0 + W_j1 x̂_1) + …)`: the order, and so the bits, of the iterator
    /// sum over row j of a row-major `W_l` (whose start, −0.0, adds nothing), which computed
    /// one output at a time. With the step below along the outputs too, the hybrid's extra
    /// time per episode over the ELM fell from 66 to 47 µs on the 50-joint arm and from 24
    /// to 21 µs on the 10-joint one (CPU time, loaded machine).
    fn add_local(&self, l: usize, xh: &[f64], f: f64, y: &mut [f64]) {
        const C: usize = 8;
        let (m, n) = (self.input_dim, self.output_dim);
        let w = &self.slopes[l * n * m..(l + 1) * n * m];
        let b = &self.offsets[l * n..(l + 1) * n];
        let Some((x0, rest)) = xh.split_first() else {
            return;
        };
        for j0 in (0..n).step_by(C) {
            let j1 = n.min(j0 + C);
            let mut lin = [0.0; C];
            let lin = &mut lin[..j1 - j0];
            lin.iter_mut()
                .zip(&w[j0..j1])
                .for_each(|(s, a)| *s = a * x0);
            for (i, v) in rest.iter().enumerate() {
                let row = &w[(i + 1) * n..(i + 2) * n];
                lin.iter_mut()
                    .zip(&row[j0..j1])
                    .for_each(|(s, a)| *s += a * v);
            }
            for ((yj, s), bj) in y[j0..j1].iter_mut().zip(lin.iter()).zip(&b[j0..j1]) {
                *yj += f * (s + bj);
            }
        }
    }

    /// Adds the centre `p = x` with `b = y(x)` and the nearest centre's `W` if no centre lies
    /// within the radius of `x`; returns whether it did. `scan.s` holds the distances to `x`
    /// (the new centre's 0 included afterwards) and `s_min` their [`min_of`]; the scan's other
    /// buffers are overwritten.
    fn insert_if_far(&mut self, x: &[f64], s_min: f64, scan: &mut Scan, b: &mut Vec<f64>) -> bool {
        let d = self.params.radius;
        if s_min <= d * d {
            return false;
        }
        // The first centre at the smallest distance, as a scan for the nearest finds it.
        let near = scan.s.iter().position(|&v| v == s_min).unwrap_or(0);
        let (m, n) = (self.input_dim, self.output_dim);
        b.resize(n, 0.0);
        let q_min = self.candidates(x, s_min, scan);
        self.blend(scan, q_min, b);
        self.finite &= b.iter().all(|v| v.is_finite());
        self.centres.extend_from_slice(x);
        self.lanes
            .iter_mut()
            .zip(x)
            .for_each(|(lane, &v)| lane.push(v));
        self.slopes
            .extend_from_within(near * n * m..(near + 1) * n * m);
        self.offsets.extend_from_slice(b);
        // |x − x|² = 0 exactly.
        scan.s.push(0.0);
        true
    }

    /// [`Llm::insert_if_far`] on its own, for tests.
    #[cfg(test)]
    fn insert(&mut self, x: &[f64]) -> bool {
        let mut sc = Scratch::default();
        self.sq_distances(x, &mut sc.scan.s);
        let s_min = min_of(&sc.scan.s);
        self.insert_if_far(x, s_min, &mut sc.scan, &mut sc.e)
    }

    /// Learns one sample: a centre where needed, then the capped gradient step of the module docs.
    fn learn_one(&mut self, x: &[f64], y: &[f64], w: f64, scratch: &mut Scratch) {
        // Only positive finite weights carry information; anything else would corrupt the model.
        if !(w > 0.0 && w.is_finite()) || x.iter().chain(y).any(|v| !v.is_finite()) {
            return;
        }
        let Scratch {
            scan,
            active,
            psi,
            e,
            fe,
        } = scratch;
        self.sq_distances(x, &mut scan.s);
        let mut s_min = min_of(&scan.s);
        if self.insert_if_far(x, s_min, scan, e) {
            // The new centre's distance, 0, is the smallest.
            s_min = 0.0;
        }
        let (m, n) = (self.input_dim, self.output_dim);
        let q_min = self.candidates(x, s_min, scan);
        let Scan { cand, q, xh, .. } = scan;
        // Only the candidates within the cutoff have a responsibility; the sums below skip the
        // others, whose terms are exact zeros, so the result has the same bits as sums over
        // all centres, in fewer passes over them. `active` holds positions in `cand`.
        active.clear();
        psi.clear();
        for (k, &qk) in q.iter().enumerate() {
            let r = relative_responsibility(q_min, qk, self.cutoff);
            if r > 0.0 {
                active.push(k);
                psi.push(r);
            }
        }
        let norm: f64 = psi.iter().sum();
        psi.iter_mut().for_each(|p| *p /= norm);

        // e = y_n − y(x_n), with the responsibilities just computed.
        e.clear();
        e.resize(n, 0.0);
        for (&k, &p) in active.iter().zip(psi.iter()) {
            if p > 0.0 {
                self.add_local(cand[k], &xh[k * m..(k + 1) * m], p, e);
            }
        }
        e.iter_mut().zip(y).for_each(|(ej, yj)| *ej = yj - *ej);

        let s: f64 = active
            .iter()
            .zip(psi.iter())
            .map(|(&k, p)| p * p * (1.0 + q[k]))
            .sum();
        let alpha = (self.params.learning_rate * w).min(1.0 / s);
        let mut finite = true;
        fe.resize(n, 0.0);
        for (&k, &p) in active.iter().zip(psi.iter()) {
            if p <= 0.0 {
                continue;
            }
            let l = cand[k];
            let f = alpha * p;
            let xl = &xh[k * m..(k + 1) * m];
            let wl = &mut self.slopes[l * n * m..(l + 1) * n * m];
            let bl = &mut self.offsets[l * n..(l + 1) * n];
            // `W_l[j, i] += (f e_j) x̂_i`, along the outputs (rows of the transposed block).
            fe.iter_mut().zip(e.iter()).for_each(|(g, ej)| *g = f * ej);
            bl.iter_mut().zip(fe.iter()).for_each(|(bj, g)| *bj += g);
            for (row, v) in wl.chunks_exact_mut(n).zip(xl) {
                row.iter_mut().zip(fe.iter()).for_each(|(a, g)| *a += g * v);
            }
            // One check of the block just written, while it is in the cache.
            finite &= all_finite(bl) & all_finite(wl);
        }
        self.finite &= finite;
    }
}

/// Whether every value of `v` is finite, without a branch per value (so that it vectorises).
fn all_finite(v: &[f64]) -> bool {
    v.iter().fold(true, |ok, x| ok & x.is_finite())
}

/// The smallest of `s` that is not NaN, or ∞: `fold(∞, f64::min)`, in four running minima
/// (the minimum does not depend on the order) so that the loop vectorises.
fn min_of(s: &[f64]) -> f64 {
    let mut acc = [f64::INFINITY; 4];
    let chunks = s.chunks_exact(4);
    let rest = chunks.remainder();
    for c in chunks {
        for (a, &v) in acc.iter_mut().zip(c) {
            if v < *a {
                *a = v;
            }
        }
    }
    rest.iter()
        .chain(&acc)
        .copied()
        .fold(f64::INFINITY, f64::min)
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

/// Buffers of a scan over the centres for one input.
#[derive(Default)]
struct Scan {
    /// `|x − p_l|²` of every centre.
    s: Vec<f64>,
    /// The centres that may lie within the cutoff, ascending.
    cand: Vec<usize>,
    /// Their `|x̂_l|²`.
    q: Vec<f64>,
    /// Their scaled offsets `x̂_l`, one row of M each.
    xh: Vec<f64>,
}

/// Buffers of `learn`, reused across its samples.
#[derive(Default)]
struct Scratch {
    scan: Scan,
    /// The positions in `scan.cand` of the centres with a responsibility above 0, ascending.
    active: Vec<usize>,
    /// Their normalised responsibilities ψ_l, in the order of `active`.
    psi: Vec<f64>,
    /// Output-sized: the prediction, then the error (also the new centre's offset).
    e: Vec<f64>,
    /// Output-sized: one centre's step `f e` of its offset.
    fe: Vec<f64>,
}

thread_local! {
    /// The buffers of predictions and of `learn`, one set per thread, so that neither
    /// allocates once they have grown (`&self` cannot reach a model's own buffers, and a
    /// model, its clones and its saved form then carry no work state).
    static SCRATCH: std::cell::RefCell<Scratch> = std::cell::RefCell::new(Scratch::default());
}

impl InverseModel for Llm {
    fn input_dim(&self) -> usize {
        self.input_dim
    }

    fn is_finite(&self) -> bool {
        self.finite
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
    /// blend of those within the cutoff; prediction allocates nothing once a thread's buffers
    /// have grown.
    ///
    /// The output is finite for finite `x` as long as the scaled distances `|x − p_l|/d` stay
    /// representable when squared (below about 10^154); beyond, the linear extrapolation itself
    /// would overflow.
    fn predict_into(&self, x: &[f64], y: &mut [f64]) {
        SCRATCH.with_borrow_mut(|sc| {
            self.sq_distances(x, &mut sc.scan.s);
            let q_min = self.candidates(x, min_of(&sc.scan.s), &mut sc.scan);
            self.blend(&sc.scan, q_min, y);
        });
    }

    fn learn(&mut self, samples: &Samples) {
        SCRATCH.with_borrow_mut(|sc| {
            for i in 0..samples.len() {
                self.learn_one(samples.input(i), samples.output(i), samples.weight(i), sc);
            }
        });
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

    /// [`Llm::add_local`] one output at a time, `(W_l x̂)_j` as the iterator sum over row j of
    /// `W_l`: the reference for the blocked form.
    fn reference_add_local(model: &Llm, l: usize, xh: &[f64], f: f64, y: &mut [f64]) {
        let (m, n) = (model.input_dim, model.output_dim);
        let w = &model.slopes[l * n * m..(l + 1) * n * m];
        for (j, yj) in y.iter_mut().enumerate() {
            let lin: f64 = (0..m).map(|i| w[i * n + j] * xh[i]).sum();
            *yj += f * (lin + model.offsets[l * n + j]);
        }
    }

    /// The prediction from the exact `|x̂_l|²` of every centre, without the candidate filter:
    /// the reference that [`Llm::predict_into`] must match bit for bit.
    fn reference_predict(model: &Llm, x: &[f64]) -> Vec<f64> {
        let mut xh = vec![0.0; model.input_dim];
        let sq: Vec<f64> = (0..model.centres())
            .map(|l| model.scaled_offset(l, x, &mut xh))
            .collect();
        let q_min = sq.iter().copied().fold(f64::INFINITY, f64::min);
        let mut y = vec![0.0; model.output_dim];
        let mut norm = 0.0;
        for (l, &q) in sq.iter().enumerate() {
            let r = relative_responsibility(q_min, q, model.cutoff);
            if r > 0.0 {
                model.scaled_offset(l, x, &mut xh);
                norm += r;
                reference_add_local(model, l, &xh, r, &mut y);
            }
        }
        y.iter_mut().for_each(|v| *v /= norm);
        y
    }

    /// The learning rule over every centre, without the candidate filter: the reference for
    /// [`Llm::learn_one`].
    fn reference_learn_one(model: &mut Llm, x: &[f64], y: &[f64], w: f64) {
        let (m, n) = (model.input_dim, model.output_dim);
        let (near, q) = model.nearest(x);
        let d = model.params.radius;
        if q > d * d {
            let b = reference_predict(model, x);
            model.centres.extend_from_slice(x);
            model.lanes.iter_mut().zip(x).for_each(|(l, &v)| l.push(v));
            model
                .slopes
                .extend_from_within(near * n * m..(near + 1) * n * m);
            model.offsets.extend_from_slice(&b);
        }
        let l_count = model.centres();
        let mut xh = vec![0.0; l_count * m];
        let q: Vec<f64> = (0..l_count)
            .map(|l| model.scaled_offset(l, x, &mut xh[l * m..(l + 1) * m]))
            .collect();
        let q_min = q.iter().copied().fold(f64::INFINITY, f64::min);
        let (mut active, mut psi) = (Vec::new(), Vec::new());
        for (l, &ql) in q.iter().enumerate() {
            let r = relative_responsibility(q_min, ql, model.cutoff);
            if r > 0.0 {
                active.push(l);
                psi.push(r);
            }
        }
        let norm: f64 = psi.iter().sum();
        psi.iter_mut().for_each(|p| *p /= norm);
        let mut e = vec![0.0; n];
        for (&l, &p) in active.iter().zip(&psi) {
            reference_add_local(model, l, &xh[l * m..(l + 1) * m], p, &mut e);
        }
        e.iter_mut().zip(y).for_each(|(ej, yj)| *ej = yj - *ej);
        let s: f64 = active
            .iter()
            .zip(&psi)
            .map(|(&l, p)| p * p * (1.0 + q[l]))
            .sum();
        let alpha = (model.params.learning_rate * w).min(1.0 / s);
        for (&l, &p) in active.iter().zip(&psi) {
            let f = alpha * p;
            for j in 0..n {
                let fe = f * e[j];
                model.offsets[l * n + j] += fe;
                for i in 0..m {
                    model.slopes[l * n * m + i * n + j] += fe * xh[l * m + i];
                }
            }
        }
    }

    fn same_bits(a: &[f64], b: &[f64]) -> bool {
        a.len() == b.len() && a.iter().zip(b).all(|(u, v)| u.to_bits() == v.to_bits())
    }

    #[test]
    fn filtered_scan_has_the_bits_of_the_full_one() {
        let p = LlmParams::default().check().unwrap();
        let mut rng = BabbleRng::seed_from_u64(11);
        for cutoff in [1.0, 4.0, NEGLIGIBLE] {
            let mut fast =
                Llm::with_cutoff(p.clone(), &[0.0, 0.0], &[0.0, 1.0, -1.0], cutoff).unwrap();
            let mut slow = fast.clone();
            for k in 0..400 {
                let x: [f64; 2] = [rng.random_range(-0.5..0.5), rng.random_range(-0.5..0.5)];
                let y = [x[0] + x[1], (4.0 * x[0]).sin(), x[1] * x[1]];
                let w = rng.random_range(0.1..1.5);
                fast.learn(&one(&x, &y, w));
                reference_learn_one(&mut slow, &x, &y, w);
                assert_eq!(fast.centres(), slow.centres(), "sample {k}");
                assert!(same_bits(&fast.slopes, &slow.slopes), "sample {k}");
                assert!(same_bits(&fast.offsets, &slow.offsets), "sample {k}");
            }
            assert!(fast.centres() > 20, "{} centres", fast.centres());
            let far = [
                [0.05, -0.02],
                [0.7, 0.7],
                [3.0, -1.0],
                [1e3, -1e3],
                [1e150, 1e150],
                [1e160, -1e160],
                [-1e300, 0.0],
                [f64::NAN, 0.0],
                [f64::INFINITY, 0.0],
            ];
            let near = (0..200).map(|_| [rng.random_range(-0.6..0.6), rng.random_range(-0.6..0.6)]);
            for x in far.into_iter().chain(near) {
                let (a, b) = (fast.predict(&x), reference_predict(&fast, &x));
                assert!(same_bits(&a, &b), "at {x:?}: {a:?} vs {b:?}");
            }
        }
    }

    #[test]
    fn finiteness_is_tracked_through_learning_and_loading() {
        let mut model = trained(8, 50);
        assert!(model.is_finite());
        let back: Llm = serde_json::from_str(&serde_json::to_string(&model).unwrap()).unwrap();
        assert!(back.is_finite());
        // Outputs of the largest double, then of its negative: the error overflows.
        model.learn(&one(&[0.01, 0.02], &[f64::MAX, -f64::MAX, f64::MAX], 1.0));
        assert!(model.is_finite());
        model.learn(&one(&[0.01, 0.02], &[-f64::MAX, f64::MAX, -f64::MAX], 1.0));
        let full = model
            .offsets
            .iter()
            .chain(&model.slopes)
            .all(|v| v.is_finite());
        assert!(!full, "no value overflowed");
        assert!(!model.is_finite());
        // A model whose values are not finite is recognised on loading too.
        let mut state = serde_json::to_value(trained(8, 50)).unwrap();
        state["offsets"][1] = serde_json::Value::from(1e308);
        let mut loaded: Llm = serde_json::from_value(state).unwrap();
        assert!(loaded.is_finite());
        loaded.offsets[1] = f64::INFINITY;
        let reloaded = Llm::from(LlmState {
            params: loaded.params.clone(),
            input_dim: loaded.input_dim,
            output_dim: loaded.output_dim,
            centres: loaded.centres.clone(),
            slopes: loaded.slopes.clone(),
            offsets: loaded.offsets.clone(),
            cutoff: loaded.cutoff,
        });
        assert!(!reloaded.is_finite());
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
        assert!(model.insert(&x));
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
        assert!(single.insert(&[0.2, 0.0]));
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
                assert!((model.slopes[i * 3 + j] - 0.2 * e[j] * xh[i]).abs() < 1e-12);
                // Saved as W itself, N × M row-major.
                let saved = serde_json::to_value(&model).unwrap()["slopes"][j * 2 + i]
                    .as_f64()
                    .unwrap();
                assert_eq!(saved, model.slopes[i * 3 + j]);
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
