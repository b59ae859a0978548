//! Extreme learning machine with weighted recursive least squares (Appendix of the paper).
//!
//! `y(x) = W_outᵀ σ(W_inp s(x) + b)`: random fixed input weights, a sigmoid hidden layer of H
//! neurons and a linear read-out learned by RLS. The inverse correlation matrix `P` is stored
//! as `c · P̂`: the scalar absorbs the forgetting factor without a pass over the matrix. `P̂` is
//! stored in full, so that `P H` is one ordinary product (a triangle-only storage was measured
//! 2.5× slower, because `P H` then needs two triangular products), but the batch update's
//! rank-R downdate computes only the lower triangle and writes each of its tiles mirrored in
//! the same pass, so `P` stays exactly symmetric whatever the rounding. An episode of fewer
//! than [`DEFERRED_RANK`] samples leaves its downdate pending (`P̂ = p − Y Yᵀ`, `Y` H × R) and
//! the next episode applies both at once: the pass over `P` and its mirror then serve twice
//! the columns, and the next `P H` adds `Y (Yᵀ H)`, a product of R × H × R.

pub(crate) mod kernels;
mod rls;

use crate::core::{BabbleRng, Check, Demonstration, InverseModel, Learner, Samples, Valid};
use crate::error::{Error, Result, check};
use kernels::{LineMatrix, Rows, all_finite, clear_upper_simd_state, hidden_layer, rows_times};
use rand::RngExt;
use serde::{Deserialize, Serialize};

/// Which recursive least-squares rule updates the read-out (Appendix, docs/design.md §2).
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
    /// All samples at once: one H×H×R product, an R×R recurrence and a symmetric rank-R
    /// downdate of one triangle of `P` (faster).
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

impl InputScaling {
    /// The map of `region` (a box in the input's unit) onto [−1, 1]: its centre and half its
    /// extent per dimension.
    pub fn of_box(region: &crate::core::ActionBounds) -> InputScaling {
        let (lo, hi) = (region.lower(), region.upper());
        InputScaling {
            centre: lo.iter().zip(hi).map(|(l, h)| 0.5 * (l + h)).collect(),
            half_width: lo.iter().zip(hi).map(|(l, h)| 0.5 * (h - l)).collect(),
        }
    }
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
    /// λ, forgetting factor in (0, 1]; 1 forgets nothing. It applies while `P`'s scale stays
    /// within [`P_GROWTH_CAP`] times the prior's `1/ε`, and pauses beyond (see there).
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

/// The largest hidden layer the ELM accepts: `P` then takes 3.2 GB.
pub const MAX_HIDDEN: usize = 20_000;

impl Check for ElmParams {
    fn check_ref(&self) -> Result<()> {
        if !(1..=MAX_HIDDEN).contains(&self.hidden) {
            return Err(Error::setting(
                "elm.hidden",
                self.hidden,
                format!("an integer in [1, {MAX_HIDDEN}] (P alone takes 8·H² bytes)"),
            ));
        }
        check::scale("elm.input_range", self.input_range)?;
        check::level("elm.bias_range", self.bias_range)?;
        // Measured on the 10-joint arm: ε = 1e-11 makes P1 = (h hᵀ + ε I)⁻¹ overflow within
        // 300 episodes, 1e-10 still learns (3000 episodes).
        check::in_range("elm.epsilon", self.epsilon, 1e-10, 1e10)?;
        // Forgetting inflates P by 1/λ per sample in directions that no sample excites: with
        // λ = 0.999 the 10-joint arm's P overflows within 3000 episodes; the paper uses 1 − 1e-6.
        check::in_range("elm.forgetting", self.forgetting, 1.0 - 1e-4, 1.0)?;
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
#[serde(into = "ElmFile", try_from = "ElmFile")]
pub struct Elm {
    params: ElmParams,
    input_dim: usize,
    output_dim: usize,
    /// H × M, column-major: column m holds every neuron's weight of input m.
    w_inp: Vec<f64>,
    bias: Vec<f64>,
    /// H × N, row-major: row k holds neuron k's weights of every output (saved column-major,
    /// as before; see [`ElmFile`]).
    w_out: Vec<f64>,
    /// H × H column-major, symmetric, columns on cache lines. `P = p_scale · (p − Y Yᵀ)`.
    p: LineMatrix,
    /// `Y`: H × R' column-major, R' < [`DEFERRED_RANK`], the downdate of `p` that the next
    /// batch update applies together with its own (empty when none is pending).
    pending: Vec<f64>,
    p_scale: f64,
    samples_seen: u64,
    /// Work buffers of the updates; not part of the model's state, so neither saved nor read
    /// back (a resumed model grows them again in its first episode). Boxed to keep the model
    /// (and the enum of models) small.
    scratch: Box<Scratch>,
}

/// The saved form of an [`Elm`]: its state with `W_out` column-major (H × N, column j the
/// read-out of output j), the layout of the files written before the model kept it
/// row-major, so that saved skills and checkpoints stay readable both ways.
#[derive(Serialize, Deserialize)]
struct ElmFile {
    params: ElmParams,
    input_dim: usize,
    output_dim: usize,
    w_inp: Vec<f64>,
    bias: Vec<f64>,
    w_out: Vec<f64>,
    p: LineMatrix,
    /// Absent in files written before the downdate could be deferred.
    #[serde(default, skip_serializing_if = "Vec::is_empty")]
    pending: Vec<f64>,
    p_scale: f64,
    samples_seen: u64,
}

/// `W` (rows × cols, row-major) as column-major, or back with the two swapped.
fn transposed(w: &[f64], rows: usize, cols: usize) -> Vec<f64> {
    (0..cols)
        .flat_map(|j| (0..rows).map(move |i| w[i * cols + j]))
        .collect()
}

impl From<Elm> for ElmFile {
    fn from(m: Elm) -> ElmFile {
        ElmFile {
            w_out: transposed(&m.w_out, m.params.hidden, m.output_dim),
            params: m.params,
            input_dim: m.input_dim,
            output_dim: m.output_dim,
            w_inp: m.w_inp,
            bias: m.bias,
            p: m.p,
            pending: m.pending,
            p_scale: m.p_scale,
            samples_seen: m.samples_seen,
        }
    }
}

impl TryFrom<ElmFile> for Elm {
    type Error = String;

    fn try_from(f: ElmFile) -> std::result::Result<Elm, String> {
        let (h, n) = (f.params.hidden, f.output_dim);
        if f.w_out.len() != h * n {
            return Err(format!(
                "ELM read-out weights: {} values, expected {h} × {n}",
                f.w_out.len()
            ));
        }
        Ok(Elm {
            w_out: transposed(&f.w_out, n, h),
            params: f.params,
            input_dim: f.input_dim,
            output_dim: f.output_dim,
            w_inp: f.w_inp,
            bias: f.bias,
            p: f.p,
            pending: f.pending,
            p_scale: f.p_scale,
            samples_seen: f.samples_seen,
            scratch: Box::default(),
        })
    }
}

/// The updates' work buffers, kept between episodes so that learning allocates nothing once
/// the first episode has sized them.
#[derive(Clone, Debug, Default)]
struct Scratch {
    /// H × R, column-major: the hidden activations of an episode's samples.
    hm: Vec<f64>,
    /// H × R, column-major: `U = P H` (the vectors `v_k` are its combinations, see `t`).
    u_mat: Vec<f64>,
    /// R × N: the residuals.
    e: Vec<f64>,
    /// R: the gains `β_k`.
    beta: Vec<f64>,
    /// R: the read-out steps `ω_k β_k`.
    step: Vec<f64>,
    /// R: one step's `v_jᵀ h_k`.
    dots: Vec<f64>,
    /// R: one step's `λ^{-(k-j)} β_j v_jᵀ h_k`.
    gains: Vec<f64>,
    /// R × R, column-major: `G = Uᵀ H` (`G_ik = u_iᵀ h_k`, upper triangle), then `T diag(ω β)`.
    g: Vec<f64>,
    /// R × R, column-major, upper triangular: `v_k = Σ_i T_ik u_i`; then scaled by columns.
    t: Vec<f64>,
    /// R × N, row-major: `T diag(ω β) E`, the read-out step's coefficients of `U`.
    m: Vec<f64>,
    /// R' × R, column-major: `−c Yᵀ H` for a pending downdate `Y` (H × R').
    yh: Vec<f64>,
    /// H: one sample's hidden activations (sequential rule).
    hv: Vec<f64>,
    /// H: `P̂ h` (sequential rule).
    u: Vec<f64>,
    /// N: one sample's residual (sequential rule).
    resid: Vec<f64>,
    /// R: `hᵀ P h` of each sample of the latest update, with `P` as that sample met it.
    leverage: Vec<f64>,
    /// λ of the latest update ([`Elm::forgetting_now`] when it began).
    lambda: f64,
}

/// How far `P`'s scale `c` may grow above the prior's `1/ε` (the variance of directions no
/// sample has excited, which forgetting multiplies by `1/λ` per sample) before forgetting
/// pauses. Not in the paper, whose runs stay far below it (5000 episodes of 10 samples with
/// λ = 1 − 10⁻⁶ grow `c` by 5 %): with forgetting throughout, `P` lost its positive
/// definiteness after about 1.1 · 10⁷ samples (`c ε` ≈ 5 · 10⁴; measured on the 10-joint arm:
/// negative `hᵀ P h`, then non-finite weights, at episode 1 155 669 with the ELM and 1 089 070
/// with the hybrid). With λ = 1 − 10⁻⁶ the cap is reached after about 6.9 · 10⁶ samples.
pub const P_GROWTH_CAP: f64 = 1e3;

/// The fewest columns a batch update's downdate of `P` applies at once: an episode of fewer
/// samples leaves its downdate to the next (see the [module docs](self)). At H = 250 the
/// rank-update kernel took 20.2 µs for R = 10 and 31.7 µs for R = 20 (least of 15 × 200
/// calls), so the planar arm's episodes of 10 samples each save about 4 µs of it, less the
/// 1-2 µs of `Y (Yᵀ H)`. The rounding differs from an immediate downdate, not the algorithm.
pub const DEFERRED_RANK: usize = 20;

/// Unchecked settings are checked when the babbler starts.
impl Learner for ElmParams {
    type Model = Elm;
    fn init(&self, demo: &Demonstration, rng: &mut BabbleRng) -> Result<Elm> {
        self.clone().check()?.init(demo, rng)
    }
}

impl Learner for Valid<ElmParams> {
    type Model = Elm;

    fn init(&self, demo: &Demonstration, rng: &mut BabbleRng) -> Result<Elm> {
        let (x_ini, y_ini) = (&demo.outcome[..], &demo.action[..]);
        Elm::new(self.clone(), x_ini, y_ini, rng)
    }
}

impl Elm {
    /// An ELM with random hidden layer drawn from `rng`, initialised on the pair `(x1, y1)`:
    /// `P1 = (h hᵀ + ε I)⁻¹`, `W1 = P1 h y1ᵀ`.
    pub fn new(
        params: Valid<ElmParams>,
        x1: &[f64],
        y1: &[f64],
        rng: &mut BabbleRng,
    ) -> Result<Self> {
        let params = params.into_inner();
        let (m, n, h) = (x1.len(), y1.len(), params.hidden);
        check::at_least("input dimension", m, 1)?;
        check::at_least("output dimension", n, 1)?;
        check::finite("initial outcome", x1)?;
        check::finite("initial action", y1)?;
        if let Some(s) = &params.input_scaling
            && s.centre.len() != m
        {
            return Err(Error::dimension(
                "elm.input_scaling.centre",
                m,
                s.centre.len(),
            ));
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
            p: LineMatrix::zeros(h),
            pending: Vec::new(),
            p_scale: 1.0,
            samples_seen: 1,
            scratch: Box::default(),
        };
        let mut hv = vec![0.0; h];
        elm.hidden_into(x1, &mut hv);
        // Sherman-Morrison: (h hᵀ + εI)⁻¹ = (I − h hᵀ / (ε + hᵀh)) / ε, and then P1 h = h / (ε + hᵀh).
        let eps = elm.params.epsilon;
        let denom = eps + hv.iter().map(|v| v * v).sum::<f64>();
        elm.p_scale = 1.0 / eps;
        for j in 0..h {
            for (i, pij) in elm.p.col_mut(j).iter_mut().enumerate() {
                *pij = if i == j { 1.0 } else { 0.0 }
                    - (hv[i] / denom.sqrt()) * (hv[j] / denom.sqrt());
            }
        }
        for (j, yj) in y1.iter().enumerate() {
            for k in 0..h {
                elm.w_out[k * n + j] = hv[k] * yj / denom;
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
        hidden_layer(out, &self.bias, &self.w_inp, xs);
    }

    /// `y_t = W_outᵀ h_t` for the hidden activations `hs` (K × H, one row per input) into
    /// `ys` (K × N, row-major).
    fn read_out_into(&self, hs: &[f64], ys: &mut [f64]) {
        let h = self.params.hidden;
        rows_times(
            ys,
            Rows::by_rows(hs, &self.w_out, h, self.output_dim),
            false,
        );
    }

    /// `q_k = h_kᵀ P_k h_k` of each sample of the latest [`InverseModel::learn`] call, in order,
    /// with `P_k` as sample k met it (empty before the first call, also after a resume): the
    /// weighted rule removes the share `w q / (λ + w q)` of a sample's error, so
    /// `λ / (λ + w q)` is the share it leaves to a residual model.
    pub fn leverages(&self) -> &[f64] {
        &self.scratch.leverage
    }

    /// λ of the next update: the settings' forgetting factor while `P`'s scale is below
    /// [`P_GROWTH_CAP`]` / ε`, 1 from there on.
    pub fn forgetting_now(&self) -> f64 {
        if self.p_scale * self.params.epsilon < P_GROWTH_CAP {
            self.params.forgetting
        } else {
            1.0
        }
    }

    /// λ of the latest [`InverseModel::learn`] call (0 before the first call, also after a
    /// resume): what the update divided `P` by, for a residual model's gate.
    pub fn last_forgetting(&self) -> f64 {
        self.scratch.lambda
    }

    /// `g(x_k)` into `y` for the input `x_k = samples.input(k)` of the latest
    /// [`InverseModel::learn`] call, which must have been given `samples`: the same bits as
    /// [`InverseModel::predict_into`], but the batch update's hidden activations are reused
    /// instead of computed again (a sigmoid layer per sample).
    pub fn predict_learned_into(&self, samples: &Samples, k: usize, y: &mut [f64]) {
        let h = self.params.hidden;
        let hm = &self.scratch.hm;
        if self.params.update == RlsUpdate::Batch && hm.len() == h * samples.len() {
            self.read_out_into(&hm[k * h..(k + 1) * h], y);
        } else {
            self.predict_into(samples.input(k), y);
        }
    }

    /// [`Elm::predict_learned_into`] for every sample of the latest [`InverseModel::learn`]
    /// call at once: row k of `ys` (R × N, row-major) is `g(x_k)`, the same bits, with the
    /// read-out weights read once for all rows (as [`InverseModel::predict_rows_into`] does).
    pub fn predict_learned_rows_into(&self, samples: &Samples, ys: &mut [f64]) {
        let h = self.params.hidden;
        let hm = &self.scratch.hm;
        if self.params.update == RlsUpdate::Batch && hm.len() == h * samples.len() {
            self.read_out_into(hm, ys);
        } else {
            for (k, y) in ys.chunks_exact_mut(self.output_dim).enumerate() {
                self.predict_learned_into(samples, k, y);
            }
        }
    }

    /// Whether `P` is exactly (bitwise) symmetric, for tests. (A pending downdate `Y Yᵀ` is
    /// symmetric by construction: entry (i, j) sums the same products as (j, i).)
    pub fn is_symmetric(&self) -> bool {
        let h = self.params.hidden;
        (0..h).all(|j| (j + 1..h).all(|i| self.p.get(i, j) == self.p.get(j, i)))
    }

    /// The inverse correlation matrix `P` (full, symmetric), for inspection and tests.
    pub fn correlation_inverse(&self) -> Vec<Vec<f64>> {
        let h = self.params.hidden;
        let y = |i: usize, k: usize| self.pending[i + k * h];
        let deferred = |i: usize, j: usize| -> f64 {
            (0..self.pending.len() / h).map(|k| y(i, k) * y(j, k)).sum()
        };
        (0..h)
            .map(|i| {
                (0..h)
                    .map(|j| self.p_scale * (self.p.get(i, j) - deferred(i, j)))
                    .collect()
            })
            .collect()
    }

    /// Read-out weights `W_out` as H rows of N values, for inspection and tests.
    pub fn read_out(&self) -> Vec<Vec<f64>> {
        let h = self.params.hidden;
        (0..h)
            .map(|k| {
                (0..self.output_dim)
                    .map(|j| self.w_out[k * self.output_dim + j])
                    .collect()
            })
            .collect()
    }
}

/// Runs `f` on this thread's work buffer of `len` values, so that predictions never allocate
/// after a thread's first (`&self` cannot reach the learner's own buffers).
fn with_hidden_buffer(len: usize, f: impl FnOnce(&mut [f64])) {
    thread_local! {
        static HIDDEN: std::cell::RefCell<Vec<f64>> = const { std::cell::RefCell::new(Vec::new()) };
    }
    HIDDEN.with_borrow_mut(|buf| {
        buf.resize(len, 0.0);
        f(buf)
    });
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
        if h <= buf.len() {
            self.hidden_into(x, &mut buf[..h]);
            self.read_out_into(&buf[..h], y);
        } else {
            with_hidden_buffer(h, |hv| {
                self.hidden_into(x, hv);
                self.read_out_into(hv, y);
            });
        }
    }

    /// The hidden layers of all rows, then one pass over the read-out weights for all of them
    /// (8 outputs' weights at a time, kept in the first-level cache): the same bits as
    /// [`InverseModel::predict_into`] row by row. With 77 outputs (bin picking) the weights
    /// take 154 KB and one prediction's read-out streamed them from the second-level cache.
    fn predict_rows_into(&self, xs: &[f64], ys: &mut [f64]) {
        let (h, m) = (self.params.hidden, self.input_dim);
        let k = xs.len() / m;
        with_hidden_buffer(h * k, |hs| {
            for (x, hv) in xs.chunks_exact(m).zip(hs.chunks_exact_mut(h)) {
                self.hidden_into(x, hv);
            }
            self.read_out_into(hs, ys);
        });
    }

    fn is_finite(&self) -> bool {
        let h = self.params.hidden;
        all_finite(&self.w_out)
            && all_finite(&self.pending)
            && (0..h).all(|k| self.p.get(k, k).is_finite())
    }

    fn check(&self) -> Result<()> {
        self.params.check_ref()?;
        let (m, n, h) = (self.input_dim, self.output_dim, self.params.hidden);
        let sizes = [
            ("input weights", self.w_inp.len(), h * m),
            ("biases", self.bias.len(), h),
            ("read-out weights", self.w_out.len(), h * n),
            ("P", self.p.dim() * self.p.dim(), h * h),
        ];
        for (what, got, expected) in sizes {
            if got != expected {
                return Err(Error::IncompatibleState(format!(
                    "ELM {what}: {got} values, expected {expected}"
                )));
            }
        }
        if !self.pending.len().is_multiple_of(h) || self.pending.len() >= h * DEFERRED_RANK {
            return Err(Error::IncompatibleState(format!(
                "ELM deferred downdate: {} values, expected whole columns of H = {h} values, \
                 fewer than {DEFERRED_RANK} of them",
                self.pending.len()
            )));
        }
        if m == 0 || n == 0 || !(self.p_scale.is_finite() && self.p_scale > 0.0) {
            return Err(Error::IncompatibleState(
                "ELM dimensions or P scale out of range".into(),
            ));
        }
        if let Some(s) = &self.params.input_scaling
            && s.centre.len() != m
        {
            return Err(Error::dimension(
                "elm.input_scaling.centre",
                m,
                s.centre.len(),
            ));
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

#[cfg(test)]
mod tests {
    use super::*;
    use rand::SeedableRng;

    /// The model every test starts from (also the RLS tests'): H from `params`, first sample
    /// `x = (0.2, −0.3)`, `y = (0.1, 0.5, −0.2)`.
    pub(super) fn elm(params: ElmParams) -> Elm {
        let mut rng = BabbleRng::seed_from_u64(3);
        Elm::new(
            params.check().unwrap(),
            &[0.2, -0.3],
            &[0.1, 0.5, -0.2],
            &mut rng,
        )
        .unwrap()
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

    /// Predictions of several targets at once have the bits of one at a time.
    #[test]
    fn predictions_of_rows_equal_single_predictions() {
        for hidden in [250, 600] {
            let model = elm(ElmParams {
                hidden,
                ..ElmParams::default()
            });
            let xs = [0.1, 0.2, -0.4, 0.3, 0.0, 0.0, 0.7, -0.1];
            let mut rows = vec![f64::NAN; 4 * 3];
            model.predict_rows_into(&xs, &mut rows);
            for (x, row) in xs.chunks_exact(2).zip(rows.chunks_exact(3)) {
                let one = model.predict(x);
                assert!(
                    row.iter()
                        .zip(&one)
                        .all(|(a, b)| a.to_bits() == b.to_bits())
                );
            }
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
