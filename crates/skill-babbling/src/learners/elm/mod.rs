//! Extreme learning machine with weighted recursive least squares (Appendix of the paper).
//!
//! `y(x) = W_outᵀ σ(W_inp s(x) + b)`: random fixed input weights, a sigmoid hidden layer of H
//! neurons and a linear read-out learned by RLS. The inverse correlation matrix `P` is stored
//! as `c · P̂`: the scalar absorbs the forgetting factor without a pass over the matrix. Every
//! update of `P̂` subtracts `Σ_k s_k s_kᵀ` with products `s_ik s_jk` that are the same for
//! `(i, j)` and `(j, i)`, so `P` stays exactly symmetric without a symmetrising pass (a
//! triangle-only update was measured 2.5× slower, because `P H` then needs two triangular products).

use crate::core::{BabbleRng, InverseModel, Learner, Samples};
use crate::error::{Error, Result, check};
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Which recursive least-squares rule updates the read-out (SPEC 2).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RlsRule {
    /// `κ = w P h / (λ + w hᵀ P h)`: minimises the weighted error (6), as the paper asks.
    #[default]
    Weighted,
    /// The Appendix as printed: the weight scales only the read-out step, `P` shrinks as if
    /// every weight were 1. Stalls where most weights are small.
    PaperLiteral,
}

/// How the samples of one episode are learned; both give the same result to rounding.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum RlsUpdate {
    /// All samples at once: two H×H×R products and an R×R recurrence (faster).
    #[default]
    Batch,
    /// One rank-one update per sample, as in the Appendix.
    Sequential,
}

/// An affine map of the inputs onto about [−1, 1] before the hidden layer: `(x − centre) / half_width`.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct InputScaling {
    /// Centre of the task region.
    pub centre: Vec<f64>,
    /// Half the extent of the region per dimension (> 0).
    pub half_width: Vec<f64>,
}

/// Settings of the ELM learner; the defaults are the paper's (Sect. 4.1.1).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct ElmParams {
    /// H, hidden neurons (≥ 1).
    pub hidden: usize,
    /// Input weights are drawn from U[−a, a] (a > 0; the paper: 2, or 2/V for V via points).
    pub input_range: f64,
    /// Biases are drawn from U[−b, b] (b ≥ 0; the paper: 1).
    pub bias_range: f64,
    /// ε, ridge of the first sample's `P1 = (h hᵀ + ε I)⁻¹` (> 0).
    pub epsilon: f64,
    /// λ, forgetting factor in (0, 1]; 1 forgets nothing.
    pub forgetting: f64,
    /// The RLS rule.
    pub rule: RlsRule,
    /// Batch or per-sample update.
    pub update: RlsUpdate,
    /// Optional input scaling `s(x)`; identity when absent.
    pub input_scaling: Option<InputScaling>,
}

impl Default for ElmParams {
    fn default() -> Self {
        ElmParams {
            hidden: 250,
            input_range: 2.0,
            bias_range: 1.0,
            epsilon: 1e-3,
            forgetting: 1.0 - 1e-6,
            rule: RlsRule::Weighted,
            update: RlsUpdate::Batch,
            input_scaling: None,
        }
    }
}

impl ElmParams {
    /// Checks every setting against its allowed range.
    pub fn check(&self) -> Result<()> {
        check::at_least("elm.hidden", self.hidden, 1)?;
        check::positive("elm.input_range", self.input_range)?;
        check::non_negative("elm.bias_range", self.bias_range)?;
        check::positive("elm.epsilon", self.epsilon)?;
        if !(self.forgetting > 0.0 && self.forgetting <= 1.0) {
            return Err(Error::setting(
                "elm.forgetting",
                self.forgetting,
                "in (0, 1]",
            ));
        }
        if let Some(s) = &self.input_scaling {
            if s.centre.len() != s.half_width.len() {
                return Err(Error::dimension(
                    "elm.input_scaling.half_width",
                    s.centre.len(),
                    s.half_width.len(),
                ));
            }
            check::finite("elm.input_scaling.centre", &s.centre)?;
            for (i, h) in s.half_width.iter().enumerate() {
                check::positive(&format!("elm.input_scaling.half_width[{i}]"), *h)?;
            }
        }
        Ok(())
    }
}

/// A trained extreme learning machine; see the [module docs](self).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct Elm {
    params: ElmParams,
    input_dim: usize,
    output_dim: usize,
    /// H × M, column-major: column m holds every neuron's weight of input m.
    w_inp: Vec<f64>,
    bias: Vec<f64>,
    /// H × N, column-major: column j is the read-out of output j.
    w_out: Vec<f64>,
    /// H × H column-major, symmetric. `P = p_scale · p`.
    p: Vec<f64>,
    p_scale: f64,
    samples_seen: u64,
}

/// Dot product with four independent sums: a single running sum is bound by the latency of
/// the additions (about 4× slower at H = 250).
fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; 4];
    let (ca, cb) = (a.chunks_exact(4), b.chunks_exact(4));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..4 {
            acc[i] += x[i] * y[i];
        }
    }
    (acc[0] + acc[1]) + (acc[2] + acc[3]) + tail
}

/// `σ(a) = 1 / (1 + e^{−a})` in place.
///
/// Hand-written because the sigmoids were 40 % of an episode with the C library's `exp` (one
/// call per neuron, never vectorised); this loop vectorises and computes the same function to
/// within a few ulp. On x86-64 it runs with AVX-512 or AVX2 where the CPU has them: only the
/// vector width changes (no fused multiply-add), so every CPU gives the same bits. NaN stays NaN.
fn sigmoid_in_place(a: &mut [f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { sigmoid_avx512(a) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { sigmoid_avx2(a) };
        }
    }
    sigmoid_loop(a)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn sigmoid_avx512(a: &mut [f64]) {
    sigmoid_loop(a)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn sigmoid_avx2(a: &mut [f64]) {
    sigmoid_loop(a)
}

#[inline(always)]
fn sigmoid_loop(a: &mut [f64]) {
    for v in a.iter_mut() {
        // e^{±700} stays finite, and σ is then 0 or 1 to double precision anyway.
        *v = 1.0 / (1.0 + exp_bounded((-*v).clamp(-700.0, 700.0)));
    }
}

/// `e^x` for |x| ≤ 700: `2^n e^r` with `n = round(x / ln 2)`, `|r| ≤ ln 2 / 2`, `e^r` by its
/// Taylor series to degree 13 (truncation below 10^-17) and `2^n` built in the exponent bits.
#[inline(always)]
fn exp_bounded(x: f64) -> f64 {
    // Adding 1.5·2^52 rounds to an integer held in the low mantissa bits.
    const SHIFT: f64 = 6_755_399_441_055_744.0;
    // ln 2 split so that n · LN2_HI is exact for |n| < 2^21 (as in fdlibm).
    const LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000);
    const LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76);
    let t = x * std::f64::consts::LOG2_E + SHIFT;
    let n = t - SHIFT;
    let r = (x - n * LN2_HI) - n * LN2_LO;
    const INV_FACT: [f64; 14] = [
        1.0,
        1.0,
        1.0 / 2.0,
        1.0 / 6.0,
        1.0 / 24.0,
        1.0 / 120.0,
        1.0 / 720.0,
        1.0 / 5_040.0,
        1.0 / 40_320.0,
        1.0 / 362_880.0,
        1.0 / 3_628_800.0,
        1.0 / 39_916_800.0,
        1.0 / 479_001_600.0,
        1.0 / 6_227_020_800.0,
    ];
    let mut p = INV_FACT[13];
    for c in INV_FACT[..13].iter().rev() {
        p = p * r + c;
    }
    // The low 12 bits of t's pattern are n (two's complement); n + 1023 is the biased exponent.
    let scale = f64::from_bits(t.to_bits().wrapping_add(1023) << 52);
    p * scale
}

impl Learner for ElmParams {
    type Model = Elm;

    fn init(&self, x_ini: &[f64], y_ini: &[f64], rng: &mut BabbleRng) -> Result<Elm> {
        Elm::new(self.clone(), x_ini, y_ini, rng)
    }
}

impl Elm {
    /// An ELM with random hidden layer drawn from `rng`, initialised on the pair `(x1, y1)`:
    /// `P1 = (h hᵀ + ε I)⁻¹`, `W1 = P1 h y1ᵀ`.
    pub fn new(params: ElmParams, x1: &[f64], y1: &[f64], rng: &mut BabbleRng) -> Result<Self> {
        params.check()?;
        let (m, n, h) = (x1.len(), y1.len(), params.hidden);
        check::at_least("input dimension", m, 1)?;
        check::at_least("output dimension", n, 1)?;
        check::finite("initial outcome", x1)?;
        check::finite("initial action", y1)?;
        if let Some(s) = &params.input_scaling {
            if s.centre.len() != m {
                return Err(Error::dimension(
                    "elm.input_scaling.centre",
                    m,
                    s.centre.len(),
                ));
            }
        }
        let a = params.input_range;
        // Drawn neuron by neuron, stored input by input (so the hidden layer is a sum of axpys).
        let drawn: Vec<f64> = (0..h * m).map(|_| rng.random_range(-a..=a)).collect();
        let w_inp = (0..m)
            .flat_map(|i| (0..h).map(move |k| (k, i)))
            .map(|(k, i)| drawn[k * m + i])
            .collect();
        let b = params.bias_range;
        let bias = (0..h)
            .map(|_| {
                if b > 0.0 {
                    rng.random_range(-b..=b)
                } else {
                    0.0
                }
            })
            .collect();
        let mut elm = Elm {
            params,
            input_dim: m,
            output_dim: n,
            w_inp,
            bias,
            w_out: vec![0.0; h * n],
            p: vec![0.0; h * h],
            p_scale: 1.0,
            samples_seen: 1,
        };
        let mut hv = vec![0.0; h];
        elm.hidden_into(x1, &mut hv);
        // Sherman-Morrison: (h hᵀ + εI)⁻¹ = (I − h hᵀ / (ε + hᵀh)) / ε, and then P1 h = h / (ε + hᵀh).
        let eps = elm.params.epsilon;
        let denom = eps + hv.iter().map(|v| v * v).sum::<f64>();
        elm.p_scale = 1.0 / eps;
        for j in 0..h {
            for i in 0..h {
                elm.p[i + j * h] = if i == j { 1.0 } else { 0.0 }
                    - (hv[i] / denom.sqrt()) * (hv[j] / denom.sqrt());
            }
        }
        for (j, yj) in y1.iter().enumerate() {
            for k in 0..h {
                elm.w_out[k + j * h] = hv[k] * yj / denom;
            }
        }
        Ok(elm)
    }

    /// The settings this model was made with.
    pub fn params(&self) -> &ElmParams {
        &self.params
    }

    /// Samples learned so far, the initial one included.
    pub fn samples_seen(&self) -> u64 {
        self.samples_seen
    }

    /// Hidden activations `h(x) = σ(W_inp s(x) + b)` into `out` (length H).
    pub fn hidden_into(&self, x: &[f64], out: &mut [f64]) {
        let m = self.input_dim;
        let mut buf = [0.0; 16];
        let xs: &[f64] = match &self.params.input_scaling {
            Some(s) if m <= buf.len() => {
                for i in 0..m {
                    buf[i] = (x[i] - s.centre[i]) / s.half_width[i];
                }
                &buf[..m]
            }
            Some(_) => &scaled_input(x, self.params.input_scaling.as_ref())[..],
            None => x,
        };
        let h = out.len();
        out.copy_from_slice(&self.bias);
        for (col, xi) in self.w_inp.chunks_exact(h).zip(xs) {
            out.iter_mut().zip(col).for_each(|(o, w)| *o += w * xi);
        }
        sigmoid_in_place(out);
    }

    /// Whether `P` is exactly (bitwise) symmetric, for tests.
    pub fn is_symmetric(&self) -> bool {
        let h = self.params.hidden;
        (0..h).all(|j| (j + 1..h).all(|i| self.p[i + j * h] == self.p[j + i * h]))
    }

    /// The inverse correlation matrix `P` (full, symmetric), for inspection and tests.
    pub fn correlation_inverse(&self) -> Vec<Vec<f64>> {
        let h = self.params.hidden;
        (0..h)
            .map(|i| (0..h).map(|j| self.p_scale * self.p[i + j * h]).collect())
            .collect()
    }

    /// Read-out weights `W_out` as H rows of N values, for inspection and tests.
    pub fn read_out(&self) -> Vec<Vec<f64>> {
        let h = self.params.hidden;
        (0..h)
            .map(|k| {
                (0..self.output_dim)
                    .map(|j| self.w_out[k + j * h])
                    .collect()
            })
            .collect()
    }

    /// The per-sample update: u = P̂ h, then rank-one downdates of `P̂` and `W_out`.
    fn learn_sequential(&mut self, samples: &Samples) {
        let (h, n) = (self.params.hidden, self.output_dim);
        let lambda = self.params.forgetting;
        let mut hv = vec![0.0; h];
        let mut u = vec![0.0; h];
        let mut resid = vec![0.0; n];
        for s in 0..samples.len() {
            let w = samples.weight(s);
            self.hidden_into(samples.input(s), &mut hv);
            // u = P̂ h; P̂ is symmetric, so column i is row i.
            for (i, ui) in u.iter_mut().enumerate() {
                *ui = dot(&self.p[i * h..(i + 1) * h], &hv);
            }
            let c = self.p_scale;
            let q = c * dot(&hv, &u);
            let (beta, omega) = match self.params.rule {
                RlsRule::Weighted => (w / (lambda + w * q), 1.0),
                RlsRule::PaperLiteral => (1.0 / (lambda + q), w),
            };
            for (j, r) in resid.iter_mut().enumerate() {
                let col = &self.w_out[j * h..(j + 1) * h];
                *r = samples.output(s)[j] - dot(col, &hv);
            }
            // W += ω β (P h) rᵀ with P h = c u.
            for (j, r) in resid.iter().enumerate() {
                let f = omega * beta * c * r;
                for (wk, uk) in self.w_out[j * h..(j + 1) * h].iter_mut().zip(&u) {
                    *wk += f * uk;
                }
            }
            // P_new = (P − β (Ph)(Ph)ᵀ) / λ = (c/λ) (P̂ − s sᵀ) with s = √(β c) u.
            let f = (beta * c).sqrt();
            u.iter_mut().for_each(|v| *v *= f);
            for (j, col) in self.p.chunks_exact_mut(h).enumerate() {
                let uj = u[j];
                col.iter_mut().zip(&u).for_each(|(pij, ui)| *pij -= ui * uj);
            }
            self.p_scale = c / lambda;
            self.renormalise();
        }
    }

    /// All samples of an episode at once, equal to the sequential rule up to rounding.
    ///
    /// With `v_k = P_k h_k`, `P_k = λ^{-k} P_0 − Σ_{j<k} λ^{-(k-j)} β_j v_j v_jᵀ`, so every `v_k`
    /// follows from `U = P_0 H` and the earlier `v_j`: `P` is read by one product and written
    /// by one rank-R update, and the recursion costs only O(R² H).
    fn learn_batch(&mut self, samples: &Samples) {
        let (h, nout, r) = (self.params.hidden, self.output_dim, samples.len());
        let lambda = self.params.forgetting;
        let c = self.p_scale;

        // Column-major H × R buffers: hidden activations and, in place of U, the vectors v_k.
        let mut hm = vec![0.0; h * r];
        for (s, col) in hm.chunks_exact_mut(h).enumerate() {
            self.hidden_into(samples.input(s), col);
        }
        let mut v = vec![0.0; h * r];
        {
            let p = MatRef::from_column_major_slice(&self.p, h, h);
            let hmat = MatRef::from_column_major_slice(&hm, h, r);
            let mut u = MatMut::from_column_major_slice_mut(&mut v, h, r);
            matmul(u.as_mut(), Accum::Replace, p, hmat, c, Par::Seq);
        }
        // Residuals of the model before this episode, E = Y − Hᵀ W_0 (R × N, column-major);
        // row k becomes r_k, the residual sample k meets in the sequential rule.
        let mut e = vec![0.0; r * nout];
        matmul(
            MatMut::from_column_major_slice_mut(&mut e, r, nout),
            Accum::Replace,
            MatRef::from_column_major_slice(&hm, h, r).transpose(),
            MatRef::from_column_major_slice(&self.w_out, h, nout),
            -1.0,
            Par::Seq,
        );
        for k in 0..r {
            for (o, y) in samples.output(k).iter().enumerate() {
                e[k + o * r] += y;
            }
        }

        let mut beta = vec![0.0; r];
        let mut step = vec![0.0; r]; // ω_k β_k: the read-out step of sample k
        let mut inv_lam = 1.0; // λ^{-k}
        for k in 0..r {
            let (done, rest) = v.split_at_mut(k * h);
            let vk = &mut rest[..h];
            let hk = &hm[k * h..(k + 1) * h];
            if k > 0 {
                vk.iter_mut().for_each(|x| *x *= inv_lam);
            }
            let mut lam_j = inv_lam; // λ^{-(k-j)}, from j = 0
            for j in 0..k {
                let vj = &done[j * h..(j + 1) * h];
                let vh = dot(vj, hk);
                let f = lam_j * beta[j] * vh;
                vk.iter_mut().zip(vj).for_each(|(a, b)| *a -= f * b);
                for o in 0..nout {
                    e[k + o * r] -= step[j] * vh * e[j + o * r];
                }
                lam_j *= lambda;
            }
            let q = dot(hk, vk);
            let w = samples.weight(k);
            (beta[k], step[k]) = match self.params.rule {
                RlsRule::Weighted => (w / (lambda + w * q), w / (lambda + w * q)),
                RlsRule::PaperLiteral => (1.0 / (lambda + q), w / (lambda + q)),
            };
            inv_lam /= lambda;
        }

        // W_R = W_0 + V diag(ω β) R.
        for k in 0..r {
            for o in 0..nout {
                e[k + o * r] *= step[k];
            }
        }
        matmul(
            MatMut::from_column_major_slice_mut(&mut self.w_out, h, nout),
            Accum::Add,
            MatRef::from_column_major_slice(&v, h, r),
            MatRef::from_column_major_slice(&e, r, nout),
            1.0,
            Par::Seq,
        );
        // P_R = λ^{-R} (P_0 − Z Zᵀ), Z = V diag(√(λ^k β_k)).
        let mut lam_k = 1.0;
        for (k, vk) in v.chunks_exact_mut(h).enumerate() {
            let f = (beta[k] * lam_k).sqrt();
            vk.iter_mut().for_each(|x| *x *= f);
            lam_k *= lambda;
        }
        let z = MatRef::from_column_major_slice(&v, h, r);
        matmul(
            MatMut::from_column_major_slice_mut(&mut self.p, h, h),
            Accum::Add,
            z,
            z.transpose(),
            -1.0 / c,
            Par::Seq,
        );
        self.p_scale = c * inv_lam;
        self.renormalise();
    }

    /// Folds an extreme scale factor back into `P̂` (needed only after ~10^8 samples with λ < 1).
    fn renormalise(&mut self) {
        if !(1e-100..=1e100).contains(&self.p_scale) {
            let c = self.p_scale;
            self.p.iter_mut().for_each(|v| *v *= c);
            self.p_scale = 1.0;
        }
    }
}

fn scaled_input(x: &[f64], scaling: Option<&InputScaling>) -> Vec<f64> {
    match scaling {
        Some(s) => x
            .iter()
            .zip(&s.centre)
            .zip(&s.half_width)
            .map(|((v, c), h)| (v - c) / h)
            .collect(),
        None => x.to_vec(),
    }
}

impl InverseModel for Elm {
    fn input_dim(&self) -> usize {
        self.input_dim
    }

    fn output_dim(&self) -> usize {
        self.output_dim
    }

    fn predict_into(&self, x: &[f64], y: &mut [f64]) {
        let h = self.params.hidden;
        let mut buf = [0.0; 512];
        let mut heap;
        let hv: &mut [f64] = if h <= buf.len() {
            &mut buf[..h]
        } else {
            heap = vec![0.0; h];
            &mut heap
        };
        self.hidden_into(x, hv);
        for (j, yj) in y.iter_mut().enumerate() {
            *yj = dot(&self.w_out[j * h..(j + 1) * h], hv);
        }
    }

    fn validate(&self) -> Result<()> {
        self.params.check()?;
        let (m, n, h) = (self.input_dim, self.output_dim, self.params.hidden);
        let sizes = [
            ("input weights", self.w_inp.len(), h * m),
            ("biases", self.bias.len(), h),
            ("read-out weights", self.w_out.len(), h * n),
            ("P", self.p.len(), h * h),
        ];
        for (what, got, expected) in sizes {
            if got != expected {
                return Err(Error::IncompatibleState(format!(
                    "ELM {what}: {got} values, expected {expected}"
                )));
            }
        }
        if m == 0 || n == 0 || !(self.p_scale.is_finite() && self.p_scale > 0.0) {
            return Err(Error::IncompatibleState(
                "ELM dimensions or P scale out of range".into(),
            ));
        }
        if let Some(s) = &self.params.input_scaling {
            if s.centre.len() != m {
                return Err(Error::dimension(
                    "elm.input_scaling.centre",
                    m,
                    s.centre.len(),
                ));
            }
        }
        Ok(())
    }

    fn learn(&mut self, samples: &Samples) {
        if samples.is_empty() {
            return;
        }
        match self.params.update {
            RlsUpdate::Batch => self.learn_batch(samples),
            RlsUpdate::Sequential => self.learn_sequential(samples),
        }
        self.samples_seen += samples.len() as u64;
        clear_upper_simd_state();
    }
}

/// Clears the upper halves of the vector registers after faer's wide kernels.
///
/// Measured on this project's AVX-512 machine: after an RLS update, ordinary (SSE-encoded)
/// code such as a bin-picking rollout ran 10-17× slower (22 µs → 360-390 µs) until some AVX
/// code happened to clear the state, because every SSE instruction then pays the AVX–SSE
/// transition penalty. One `vzeroupper` here costs nothing measurable.
fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX (checked just above).
        unsafe { zero_upper() }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zero_upper() {
    // The intrinsic is safe inside an AVX function on newer compilers, unsafe on older ones.
    #[allow(unused_unsafe)]
    unsafe {
        std::arch::x86_64::_mm256_zeroupper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// Random data in batches: `(x, y, w)` with x ∈ R², y ∈ R³, w ∈ (0, 1].
    fn data(seed: u64, batches: usize, per_batch: usize) -> Vec<Samples> {
        let mut rng = BabbleRng::seed_from_u64(seed);
        (0..batches)
            .map(|_| {
                let mut s = Samples::new(2, 3);
                for _ in 0..per_batch {
                    let x: [f64; 2] = [rng.random_range(-1.0..1.0), rng.random_range(-1.0..1.0)];
                    let y = [
                        x[0] + x[1] * x[1],
                        (3.0 * x[0]).sin(),
                        rng.random_range(-0.5..0.5),
                    ];
                    s.push(&x, &y, rng.random_range(0.01..=1.0));
                }
                s
            })
            .collect()
    }

    fn elm(params: ElmParams) -> Elm {
        let mut rng = BabbleRng::seed_from_u64(3);
        Elm::new(params, &[0.2, -0.3], &[0.1, 0.5, -0.2], &mut rng).unwrap()
    }

    /// Relative difference of two matrices in the Frobenius norm, `‖a − b‖ / ‖b‖`.
    fn rel_diff(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        let diff: f64 = a
            .iter()
            .flatten()
            .zip(b.iter().flatten())
            .map(|(x, y)| (x - y) * (x - y))
            .sum();
        let norm: f64 = b.iter().flatten().map(|y| y * y).sum();
        (diff / norm).sqrt()
    }

    /// Solves `A X = B` by Gaussian elimination with partial pivoting (tests only).
    fn solve(mut a: Vec<Vec<f64>>, mut b: Vec<Vec<f64>>) -> Vec<Vec<f64>> {
        let n = a.len();
        for col in 0..n {
            let piv = (col..n)
                .max_by(|&i, &j| a[i][col].abs().total_cmp(&a[j][col].abs()))
                .unwrap();
            a.swap(col, piv);
            b.swap(col, piv);
            for row in col + 1..n {
                let f = a[row][col] / a[col][col];
                for k in col..n {
                    a[row][k] -= f * a[col][k];
                }
                for k in 0..b[row].len() {
                    b[row][k] -= f * b[col][k];
                }
            }
        }
        for col in (0..n).rev() {
            for k in 0..b[col].len() {
                let s: f64 = (col + 1..n).map(|j| a[col][j] * b[j][k]).sum();
                b[col][k] = (b[col][k] - s) / a[col][col];
            }
        }
        b
    }

    #[test]
    fn weighted_rule_equals_batch_weighted_ridge() {
        for update in [RlsUpdate::Batch, RlsUpdate::Sequential] {
            let params = ElmParams {
                hidden: 40,
                forgetting: 1.0,
                update,
                ..ElmParams::default()
            };
            let mut model = elm(params.clone());
            let batches = data(11, 6, 10);
            for b in &batches {
                model.learn(b);
            }
            // Normal equations of (6) with the first sample's ε ridge:
            // (ε I + h1 h1ᵀ + Σ w h hᵀ) W = h1 y1ᵀ + Σ w h yᵀ.
            let h = params.hidden;
            let mut a = vec![vec![0.0; h]; h];
            let mut rhs = vec![vec![0.0; 3]; h];
            for (i, row) in a.iter_mut().enumerate() {
                row[i] = params.epsilon;
            }
            let mut hv = vec![0.0; h];
            let mut add = |x: &[f64], y: &[f64], w: f64, hv: &mut Vec<f64>| {
                model.hidden_into(x, hv);
                for i in 0..h {
                    for j in 0..h {
                        a[i][j] += w * hv[i] * hv[j];
                    }
                    for j in 0..3 {
                        rhs[i][j] += w * hv[i] * y[j];
                    }
                }
            };
            add(&[0.2, -0.3], &[0.1, 0.5, -0.2], 1.0, &mut hv);
            for b in &batches {
                for s in 0..b.len() {
                    add(b.input(s), b.output(s), b.weight(s), &mut hv);
                }
            }
            let expected = solve(a.clone(), rhs);
            let diff = rel_diff(&model.read_out(), &expected);
            assert!(
                diff < 1e-6,
                "{update:?}: W differs from the ridge solution by {diff:e} (relative)"
            );
            // P is the inverse of the information matrix: P A = I.
            let p = model.correlation_inverse();
            let mut worst = 0.0_f64;
            for i in 0..h {
                for j in 0..h {
                    let pa: f64 = (0..h).map(|k| p[i][k] * a[k][j]).sum();
                    worst = worst.max((pa - if i == j { 1.0 } else { 0.0 }).abs());
                }
            }
            assert!(worst < 1e-6, "{update:?}: |P A − I| = {worst:e}");
        }
    }

    #[test]
    fn batch_equals_sequential_for_both_rules() {
        for rule in [RlsRule::Weighted, RlsRule::PaperLiteral] {
            for forgetting in [1.0 - 1e-6, 0.99] {
                let params = ElmParams {
                    rule,
                    forgetting,
                    ..ElmParams::default()
                };
                let mut batch = elm(ElmParams {
                    update: RlsUpdate::Batch,
                    ..params.clone()
                });
                let mut seq = elm(ElmParams {
                    update: RlsUpdate::Sequential,
                    ..params
                });
                for b in data(5, 20, 10) {
                    batch.learn(&b);
                    seq.learn(&b);
                }
                let dw = rel_diff(&batch.read_out(), &seq.read_out());
                let dp = rel_diff(&batch.correlation_inverse(), &seq.correlation_inverse());
                assert!(dw < 1e-10, "{rule:?} λ={forgetting}: W differs by {dw:e}");
                assert!(dp < 1e-10, "{rule:?} λ={forgetting}: P differs by {dp:e}");
                assert!(
                    batch.is_symmetric() && seq.is_symmetric(),
                    "P lost its symmetry"
                );
            }
        }
    }

    /// The Appendix's equations on a dense `P`, as printed: the reference for both rules.
    #[test]
    fn sequential_matches_textbook_rls() {
        for rule in [RlsRule::Weighted, RlsRule::PaperLiteral] {
            let params = ElmParams {
                hidden: 25,
                rule,
                forgetting: 0.99,
                update: RlsUpdate::Sequential,
                ..ElmParams::default()
            };
            let mut model = elm(params.clone());
            let h = params.hidden;
            let mut p = model.correlation_inverse();
            let mut w = model.read_out();
            let mut hv = vec![0.0; h];
            for b in data(9, 5, 8) {
                model.learn(&b);
                for s in 0..b.len() {
                    model.hidden_into(b.input(s), &mut hv);
                    let ph: Vec<f64> = (0..h)
                        .map(|i| (0..h).map(|k| p[i][k] * hv[k]).sum())
                        .collect();
                    let q: f64 = hv.iter().zip(&ph).map(|(a, b)| a * b).sum();
                    let wt = b.weight(s);
                    let (kappa_scale, step) = match rule {
                        RlsRule::Weighted => (wt / (0.99 + wt * q), 1.0),
                        RlsRule::PaperLiteral => (1.0 / (0.99 + q), wt),
                    };
                    let kappa: Vec<f64> = ph.iter().map(|v| v * kappa_scale).collect();
                    for j in 0..3 {
                        let pred: f64 = (0..h).map(|k| w[k][j] * hv[k]).sum();
                        let e = b.output(s)[j] - pred;
                        for k in 0..h {
                            w[k][j] += step * kappa[k] * e;
                        }
                    }
                    for i in 0..h {
                        for k in 0..h {
                            p[i][k] = (p[i][k] - kappa[i] * ph[k]) / 0.99;
                        }
                    }
                }
            }
            assert!(rel_diff(&model.read_out(), &w) < 1e-10, "{rule:?}");
            assert!(
                rel_diff(&model.correlation_inverse(), &p) < 1e-10,
                "{rule:?}"
            );
        }
    }

    #[test]
    fn sigmoid_matches_the_library_exp() {
        let mut worst = 0.0_f64;
        let n = 200_001;
        let xs: Vec<f64> = (0..n)
            .map(|i| -40.0 + 80.0 * i as f64 / (n - 1) as f64)
            .collect();
        for &x in &xs {
            let rel = (exp_bounded(x) - x.exp()).abs() / x.exp();
            worst = worst.max(rel);
        }
        assert!(worst < 1e-15, "exp relative error {worst:e}");
        for x in [-700.0, -300.5, 300.5, 700.0, 0.0] {
            let rel = (exp_bounded(x) - f64::exp(x)).abs() / f64::exp(x);
            assert!(rel < 1e-15, "exp({x}) relative error {rel:e}");
        }
        let mut s = xs.clone();
        sigmoid_in_place(&mut s);
        for (a, x) in s.iter().zip(&xs) {
            let expected = 1.0 / (1.0 + (-x).exp());
            assert!(
                (a - expected).abs() <= 4.0 * f64::EPSILON * expected,
                "σ({x}) = {a}, expected {expected}"
            );
        }
        let mut plain = xs.clone();
        sigmoid_loop(&mut plain);
        assert!(
            plain
                .iter()
                .zip(&s)
                .all(|(a, b)| a.to_bits() == b.to_bits()),
            "vector widths disagree"
        );
        let mut extreme = [1e6, -1e6, f64::NAN, f64::INFINITY, f64::NEG_INFINITY];
        sigmoid_in_place(&mut extreme);
        assert_eq!(extreme[0], 1.0);
        assert!(extreme[1] < 1e-300);
        assert!(extreme[2].is_nan());
        assert_eq!(extreme[3], 1.0);
        assert!(extreme[4] < 1e-300);
    }

    #[test]
    fn first_sample_is_fitted() {
        let model = elm(ElmParams::default());
        let y = model.predict(&[0.2, -0.3]);
        // W1 = P1 h y1ᵀ reproduces y1 up to the ε ridge: y = y1 · hᵀh / (ε + hᵀh).
        for (a, b) in y.iter().zip([0.1, 0.5, -0.2]) {
            assert!((a - b).abs() < 1e-4 * b.abs(), "{y:?}");
        }
    }

    #[test]
    fn input_scaling_is_applied() {
        let scaled = ElmParams {
            input_scaling: Some(InputScaling {
                centre: vec![1.0, 2.0],
                half_width: vec![0.5, 0.25],
            }),
            ..ElmParams::default()
        };
        let a = elm(scaled);
        let b = elm(ElmParams::default());
        let (mut ha, mut hb) = (vec![0.0; 250], vec![0.0; 250]);
        a.hidden_into(&[1.25, 2.0], &mut ha);
        b.hidden_into(&[0.5, 0.0], &mut hb);
        assert_eq!(ha, hb);
    }

    #[test]
    fn rejects_bad_settings() {
        let bad = [
            ElmParams {
                hidden: 0,
                ..ElmParams::default()
            },
            ElmParams {
                epsilon: 0.0,
                ..ElmParams::default()
            },
            ElmParams {
                epsilon: -1.0,
                ..ElmParams::default()
            },
            ElmParams {
                forgetting: 0.0,
                ..ElmParams::default()
            },
            ElmParams {
                forgetting: 1.5,
                ..ElmParams::default()
            },
            ElmParams {
                forgetting: f64::NAN,
                ..ElmParams::default()
            },
            ElmParams {
                input_range: f64::INFINITY,
                ..ElmParams::default()
            },
        ];
        for p in bad {
            let err = p.check().unwrap_err().to_string();
            assert!(err.contains("elm."), "{err}");
        }
    }
}
