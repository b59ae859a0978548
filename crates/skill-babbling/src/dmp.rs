//! Dynamic movement primitives (Sect. 5.1, docs/design.md §4): the perturbed spring-damper
//! `τ ü = κ (g − u) − δ u̇ + p(c)` driven by a linear phase, and its least-squares fit (12)-(13).
//!
//! Time runs in steps (dt = 1) with semi-implicit Euler, 0-based step j:
//!
//! ```text
//! c_j     = max(0, 1 − j α / τ),  α = 1/(K+1)
//! a_j     = (κ (g − u_j) − δ v_j + p(c_j)) / τ,   p(c) = W φ(c), p = 0 once c ≤ 0
//! v_{j+1} = v_j + a_j,   u_{j+1} = u_j + v_{j+1},   v_0 = 0, u_0 = the demonstration's start
//! ```
//!
//! The fit uses exactly these differences on the demonstration, so a DMP whose perturbation met
//! its targets exactly would replay the demonstration sample for sample; what remains is only
//! the basis' approximation error. The dimensions are uncoupled: each has its own row of `W`,
//! its own goal and its own spring, which is what makes the motion linear in `(W, g)`.
//!
//! This module knows nothing of skill babbling: the via-point and bin-picking plants unroll
//! actions through it.

use crate::error::{Error, Result, check};
use serde::{Deserialize, Serialize};
use std::sync::Arc;

/// Settings of a DMP; the defaults are the paper's (Sect. 5.2.1: τ = 1, κ = 0.1, δ = 2√κ, G = 10).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields, default)]
pub struct DmpParams {
    /// τ, time constant (> 0): scales both the phase speed and the acceleration.
    pub tau: f64,
    /// κ, spring constant (> 0).
    pub kappa: f64,
    /// δ, damping (≥ 0); absent means 2√κ, the continuous system's critical damping.
    pub delta: Option<f64>,
    /// G, Gaussian basis functions per dimension (≥ 2, so that the centres span [0, 1]).
    pub basis: usize,
    /// ρ, width of every basis function (> 0); absent means 0.5/(G−1), half the centre spacing.
    /// With ρ = 1/(G−1) neighbours overlap so much that the fit is ill-conditioned: the weights
    /// alternate in sign and std(ω), which sets the exploration noise, doubles (docs/design.md §4).
    pub width: Option<f64>,
}

impl Default for DmpParams {
    fn default() -> Self {
        DmpParams {
            tau: 1.0,
            kappa: 0.1,
            delta: None,
            basis: 10,
            width: None,
        }
    }
}

impl DmpParams {
    /// Checks every setting against its allowed range.
    pub fn check(&self) -> Result<()> {
        check::positive("dmp.tau", self.tau)?;
        check::positive("dmp.kappa", self.kappa)?;
        if let Some(delta) = self.delta {
            check::non_negative("dmp.delta", delta)?;
        }
        check::at_least("dmp.basis", self.basis, 2)?;
        if let Some(width) = self.width {
            check::positive("dmp.width", width)?;
        }
        Ok(())
    }

    /// δ in effect: the given damping or 2√κ.
    pub fn damping(&self) -> f64 {
        self.delta.unwrap_or(2.0 * self.kappa.sqrt())
    }

    /// ρ in effect: the given width or 0.5/(G−1) (G < 2 is rejected by [`DmpParams::check`]).
    pub fn basis_width(&self) -> f64 {
        self.width
            .unwrap_or(0.5 / self.basis.saturating_sub(1).max(1) as f64)
    }
}

/// Steps of basis activations kept precomputed. A rollout reads one row per step instead of
/// evaluating G exponentials; phases longer than this (only with a huge τ or K) are evaluated
/// on the fly, so the table's size stays bounded whatever the settings.
const TABLE_STEPS: usize = 1 << 14;

/// A dynamic movement primitive in D dimensions with G basis functions; see the [module docs](self).
#[derive(Clone, Debug, PartialEq)]
pub struct Dmp {
    params: DmpParams,
    delta: f64,
    width: f64,
    dim: usize,
    /// K, the demonstration's length; fixes the phase rate α = 1/(K+1).
    len: usize,
    start: Vec<f64>,
    goal: Vec<f64>,
    /// D × G, row-major: one block of G weights per dimension.
    weights: Vec<f64>,
    centres: Vec<f64>,
    /// `φ(c_j)` for the first `table.len() / G` steps with `c_j > 0`, row-major. Shared, because
    /// [`Dmp::with_parameters`] makes a new DMP for every action and the table never changes.
    table: Arc<[f64]>,
}

impl Dmp {
    /// Fits a DMP to a demonstration of K samples of dimension D by least squares (12)-(13).
    ///
    /// `u_0` is the first sample and `g` the last. Row j = 0 … K−2 has the target
    /// `p*_j = τ a*_j − κ (g − u_j) + δ v*_j` with the demonstration's own differences
    /// `v*_j = u_j − u_{j−1}` (`v*_0 = 0`) and `a*_j = v*_{j+1} − v*_j`: solving the rollout's
    /// update for `p` at the demonstrated state. The G × G normal equations are shared by all
    /// dimensions and solved once by Cholesky.
    ///
    /// Fails on invalid settings, an empty or ragged demonstration, non-finite samples, fewer
    /// rows with a positive phase than basis functions (K − 1 < G for τ ≥ 1), or a basis so
    /// narrow or wide that the normal equations are numerically singular.
    pub fn fit(params: &DmpParams, demo: &[Vec<f64>]) -> Result<Dmp> {
        params.check()?;
        let k = demo.len();
        let dim = check::samples("demonstration", demo)?;
        let g = params.basis;
        let mut dmp = Dmp::blank(params, dim, k, demo[0].clone(), demo[k - 1].clone());
        // Rows whose phase is already 0 (only when τ < 1) have p = 0 in the rollout whatever W
        // is, so they carry no information about W and do not count.
        let rows = (0..k.saturating_sub(1))
            .filter(|&j| dmp.phase(j) > 0.0)
            .count();
        if rows < g {
            return Err(Error::setting(
                "demonstration length K",
                k,
                format!(
                    "long enough for {g} basis functions: at least {g} fit rows with a \
                     positive phase (K − 1 ≥ G for τ ≥ 1), got {rows}"
                ),
            ));
        }

        let (tau, kappa, delta) = (params.tau, params.kappa, dmp.delta);
        let mut gram = vec![0.0; g * g];
        let mut rhs = vec![0.0; dim * g];
        let mut phi = vec![0.0; g];
        for j in 0..k - 1 {
            if !dmp.basis_at(j, &mut phi) {
                continue;
            }
            for a in 0..g {
                for b in 0..g {
                    gram[a * g + b] += phi[a] * phi[b];
                }
            }
            for d in 0..dim {
                let target = fit_target(demo, &dmp.goal, (tau, kappa, delta), j, d);
                for i in 0..g {
                    rhs[d * g + i] += phi[i] * target;
                }
            }
        }
        // The rows' phases cover only [3/(K+1), 1] (τ = 1), so on a short demonstration the
        // lowest centres are barely active; the same happens with a very narrow width.
        let chol = cholesky(&mut gram, g).ok_or_else(|| {
            Error::setting(
                "dmp.basis",
                g,
                format!(
                    "few enough, or wide enough (dmp.width = {}), for the demonstration of \
                     K = {k} samples: the normal equations are singular to working precision \
                     because some basis functions are almost inactive on its phases",
                    dmp.width
                ),
            )
        })?;
        for d in 0..dim {
            let block = &mut rhs[d * g..(d + 1) * g];
            chol.solve(block);
        }
        dmp.weights = rhs;
        Ok(dmp)
    }

    /// A DMP with zero weights: the pure spring-damper from `start` to `goal`, with the phase
    /// rate of a demonstration of `len` samples. `params` must have passed [`DmpParams::check`].
    fn blank(params: &DmpParams, dim: usize, len: usize, start: Vec<f64>, goal: Vec<f64>) -> Dmp {
        let g = params.basis;
        let centres = (0..g).map(|i| i as f64 / (g - 1) as f64).collect();
        let mut dmp = Dmp {
            params: params.clone(),
            delta: params.damping(),
            width: params.basis_width(),
            dim,
            len,
            start,
            goal,
            weights: vec![0.0; dim * g],
            centres,
            table: Arc::from(Vec::new()),
        };
        let mut table = Vec::new();
        let mut phi = vec![0.0; g];
        for j in 0..TABLE_STEPS {
            if !dmp.basis_at(j, &mut phi) {
                break;
            }
            table.extend_from_slice(&phi);
        }
        dmp.table = Arc::from(table);
        dmp
    }

    /// The settings the DMP was made with.
    pub fn params(&self) -> &DmpParams {
        &self.params
    }

    /// D, dimension of a sample.
    pub fn dim(&self) -> usize {
        self.dim
    }

    /// G, basis functions per dimension.
    pub fn basis(&self) -> usize {
        self.params.basis
    }

    /// K, the length of the demonstration the DMP was fitted to.
    pub fn demo_len(&self) -> usize {
        self.len
    }

    /// α = 1/(K+1), the phase rate.
    pub fn alpha(&self) -> f64 {
        1.0 / (self.len + 1) as f64
    }

    /// δ in effect.
    pub fn damping(&self) -> f64 {
        self.delta
    }

    /// ρ in effect.
    pub fn width(&self) -> f64 {
        self.width
    }

    /// The basis centres `b_i`, evenly on [0, 1].
    pub fn centres(&self) -> &[f64] {
        &self.centres
    }

    /// u_0, the start of every rollout.
    pub fn start(&self) -> &[f64] {
        &self.start
    }

    /// g, the goal.
    pub fn goal(&self) -> &[f64] {
        &self.goal
    }

    /// W, D × G row-major (one block of G weights per dimension) = vec(W).
    pub fn weights(&self) -> &[f64] {
        &self.weights
    }

    /// `c_j = max(0, 1 − j α/τ)`.
    ///
    /// Evaluated as `1 − j / ((K+1) τ)`, the same number up to rounding, so that with τ = 1 the
    /// phase is exactly 0 from step K+1 on rather than a rounding error away from it.
    pub fn phase(&self, j: usize) -> f64 {
        (1.0 - j as f64 / ((self.len + 1) as f64 * self.params.tau)).max(0.0)
    }

    /// Writes `φ(c_j)` into `phi` (length G) and returns whether the phase is still positive;
    /// at `c_j ≤ 0` it returns false and leaves `phi` alone, because p is then 0 by definition.
    fn basis_at(&self, j: usize, phi: &mut [f64]) -> bool {
        let c = self.phase(j);
        if c <= 0.0 {
            return false;
        }
        let scale = -0.5 / (self.width * self.width);
        for (p, b) in phi.iter_mut().zip(&self.centres) {
            *p = (scale * (c - b) * (c - b)).exp();
        }
        true
    }

    /// `p(c_j) = W φ(c_j)`, one value per dimension; 0 once the phase is 0.
    pub fn perturbation(&self, j: usize) -> Vec<f64> {
        let g = self.basis();
        let mut phi = vec![0.0; g];
        if !self.basis_at(j, &mut phi) {
            return vec![0.0; self.dim];
        }
        self.weights
            .chunks_exact(g)
            .map(|w| w.iter().zip(&phi).map(|(a, b)| a * b).sum())
            .collect()
    }

    /// Length of the action vector: D·G, plus D with the goal.
    pub fn n_parameters(&self, with_goal: bool) -> usize {
        self.dim * self.basis() + if with_goal { self.dim } else { 0 }
    }

    /// The action vector ω: vec(W) row-major, then g if `with_goal`.
    pub fn parameters(&self, with_goal: bool) -> Vec<f64> {
        let mut theta = self.weights.clone();
        if with_goal {
            theta.extend_from_slice(&self.goal);
        }
        theta
    }

    /// This DMP with the weights (and goal, if `with_goal`) taken from `theta`, laid out as by
    /// [`Dmp::parameters`]. Fails on a wrong length or non-finite entries.
    pub fn with_parameters(&self, theta: &[f64], with_goal: bool) -> Result<Dmp> {
        self.check_theta(theta, with_goal)?;
        check::finite("DMP parameters", theta)?;
        let n = self.dim * self.basis();
        let mut dmp = self.clone();
        dmp.weights.copy_from_slice(&theta[..n]);
        if with_goal {
            dmp.goal.copy_from_slice(&theta[n..]);
        }
        Ok(dmp)
    }

    /// Population standard deviation (ddof 0) over all entries of vec(W); the via-point task's
    /// exploration noise is σ_act = 0.1 · this.
    pub fn std_of_weights(&self) -> f64 {
        let n = self.weights.len() as f64;
        let mean = self.weights.iter().sum::<f64>() / n;
        (self.weights.iter().map(|w| (w - mean).powi(2)).sum::<f64>() / n).sqrt()
    }

    /// The first `steps` samples `u_0 … u_{steps−1}` of the motion (the paper: K + 30 steps).
    pub fn rollout(&self, steps: usize) -> Vec<Vec<f64>> {
        let mut flat = vec![0.0; steps * self.dim];
        self.integrate(&self.weights, &self.goal, steps, &mut flat);
        flat.chunks_exact(self.dim).map(<[f64]>::to_vec).collect()
    }

    /// [`Dmp::rollout`] into `out`, `steps × D` row-major (sample j at `out[j·D .. (j+1)·D]`).
    /// Fails unless `out` has exactly that length.
    pub fn rollout_into(&self, steps: usize, out: &mut [f64]) -> Result<()> {
        self.check_out(steps, out)?;
        self.integrate(&self.weights, &self.goal, steps, out);
        Ok(())
    }

    /// The rollout of the DMP with parameters `theta` (as [`Dmp::with_parameters`]) into `out`,
    /// without building that DMP: the plant's hot path, free of allocation. Non-finite entries
    /// are not rejected (that would cost a pass per action); they give a non-finite motion.
    pub fn rollout_with(
        &self,
        theta: &[f64],
        with_goal: bool,
        steps: usize,
        out: &mut [f64],
    ) -> Result<()> {
        self.check_theta(theta, with_goal)?;
        self.check_out(steps, out)?;
        let n = self.dim * self.basis();
        let goal = if with_goal { &theta[n..] } else { &self.goal };
        self.integrate(&theta[..n], goal, steps, out);
        Ok(())
    }

    /// [`Dmp::rollout_with`] for several actions at once: `thetas` holds R parameter vectors
    /// row-major, `outs` R buffers of `steps × D` each. The same bits as R calls of
    /// [`Dmp::rollout_with`], faster for few dimensions: the integrator's lanes hold the
    /// dimensions of several actions.
    pub fn rollout_batch_with(
        &self,
        thetas: &[f64],
        with_goal: bool,
        steps: usize,
        outs: &mut [Vec<f64>],
    ) -> Result<()> {
        let n = self.n_parameters(with_goal);
        if thetas.len() != n * outs.len() {
            return Err(Error::dimension(
                "DMP parameters (R × parameters)",
                n * outs.len(),
                thetas.len(),
            ));
        }
        for out in outs.iter() {
            self.check_out(steps, out)?;
        }
        let w = self.dim * self.basis();
        // Blocks of a few actions keep the job list on the stack.
        const BATCH: usize = 16;
        for (thetas, outs) in thetas.chunks(n * BATCH).zip(outs.chunks_mut(BATCH)) {
            let mut jobs: [(&[f64], &[f64], &mut [f64]); BATCH] =
                std::array::from_fn(|_| (&[][..], &[][..], &mut [][..]));
            let count = outs.len();
            for ((job, theta), out) in jobs.iter_mut().zip(thetas.chunks_exact(n)).zip(outs) {
                let goal = if with_goal {
                    &theta[w..]
                } else {
                    &self.goal[..]
                };
                *job = (&theta[..w], goal, &mut out[..]);
            }
            self.integrate_many(&mut jobs[..count], steps);
        }
        Ok(())
    }

    fn check_theta(&self, theta: &[f64], with_goal: bool) -> Result<()> {
        let n = self.n_parameters(with_goal);
        if theta.len() != n {
            return Err(Error::dimension("DMP parameters", n, theta.len()));
        }
        Ok(())
    }

    fn check_out(&self, steps: usize, out: &[f64]) -> Result<()> {
        if out.len() != steps * self.dim {
            return Err(Error::dimension(
                "rollout buffer (steps × D)",
                steps * self.dim,
                out.len(),
            ));
        }
        Ok(())
    }

    /// The recurrence of the [module docs](self), in blocks of up to [`SINGLE_LANES`]
    /// dimensions.
    ///
    /// The dimensions are uncoupled, so a block's states live in registers and need no scratch
    /// memory. Each dimension's step is one long chain of dependent operations, so stepping a
    /// block's dimensions side by side lets the CPU overlap their chains. `/ τ` is a product
    /// with `1/τ`: the same bits for τ = 1, a rounding apart otherwise, and without a
    /// division's latency in the chain. Together 1.8× faster than one dimension after the
    /// other with a division (measured for D = 2, G = 10, 180 steps: 1.6 µs against 2.9 µs).
    /// For one action this stays faster than [`Dmp::integrate_many`] (1.7 µs against 3.0 µs
    /// for D = 2, whose 8 lanes would mostly idle).
    fn integrate(&self, weights: &[f64], goal: &[f64], steps: usize, out: &mut [f64]) {
        let (d, g) = (self.dim, self.basis());
        let (kappa, delta) = (self.params.kappa, self.delta);
        let inv_tau = 1.0 / self.params.tau;
        let table_steps = self.table.len() / g;
        let scale = -0.5 / (self.width * self.width);
        for first in (0..d).step_by(SINGLE_LANES) {
            let lanes = SINGLE_LANES.min(d - first);
            let (mut u, mut v) = ([0.0; SINGLE_LANES], [0.0; SINGLE_LANES]);
            u[..lanes].copy_from_slice(&self.start[first..first + lanes]);
            for j in 0..steps {
                let phase = if j < table_steps { 1.0 } else { self.phase(j) };
                for l in 0..lanes {
                    let dim = first + l;
                    let w = &weights[dim * g..(dim + 1) * g];
                    out[j * d + dim] = u[l];
                    let p = if j < table_steps {
                        dot(w, &self.table[j * g..(j + 1) * g])
                    } else if phase > 0.0 {
                        w.iter()
                            .zip(&self.centres)
                            .map(|(w, b)| w * (scale * (phase - b) * (phase - b)).exp())
                            .sum()
                    } else {
                        0.0
                    };
                    let a = (kappa * (goal[dim] - u[l]) - delta * v[l] + p) * inv_tau;
                    v[l] += a;
                    u[l] += v[l];
                }
            }
        }
    }

    /// The recurrence of the [module docs](self) for several actions `(weights, goal, out)`,
    /// their dimensions stepped side by side in blocks of [`LANES`].
    ///
    /// Every dimension of every action is an uncoupled chain of dependent operations. A block
    /// keeps its lanes' states, goals and weights (basis-major) in fixed arrays, so that each
    /// step is a few vector operations over all lanes: the perturbation `p = w · φ(c_j)` of
    /// every lane summed in the order of a dot product (the same bits), then the update. A
    /// batch fills the lanes with the dimensions of several actions (the 2-D via-point task:
    /// 4 actions a block); unused lanes step zeros. `/ τ` is a product with `1/τ`: the same
    /// bits for τ = 1, a rounding apart otherwise, and without a division's latency in the
    /// chain. Measured (one thread): a via-point episode (20 rollouts of 180 steps in 2
    /// dimensions) takes about 13 µs less than with one rollout at a time ([`Dmp::integrate`]).
    fn integrate_many(&self, jobs: &mut [(&[f64], &[f64], &mut [f64])], steps: usize) {
        let (d, g) = (self.dim, self.basis());
        let (kappa, delta) = (self.params.kappa, self.delta);
        let inv_tau = 1.0 / self.params.tau;
        let table_steps = self.table.len() / g;
        let scale = -0.5 / (self.width * self.width);
        // `dot`'s empty sum, the start of every perturbation's sum (−0.0 or 0.0 as `Sum` has it).
        let zero: f64 = std::iter::empty::<f64>().sum();
        let lanes_total = jobs.len() * d;
        for first in (0..lanes_total).step_by(LANES) {
            let lanes = LANES.min(lanes_total - first);
            // Lane l is dimension `l_dim[l]` of action `l_job[l]`.
            let l_job: [usize; LANES] = std::array::from_fn(|l| (first + l.min(lanes - 1)) / d);
            let l_dim: [usize; LANES] = std::array::from_fn(|l| (first + l.min(lanes - 1)) % d);
            let (mut u, mut v, mut goal) = ([0.0; LANES], [0.0; LANES], [0.0; LANES]);
            // Weights basis-major: wt[i][l] is lane l's weight of basis function i.
            let mut wt = [[0.0; LANES]; MAX_BASIS_LANES];
            let basis_major = g <= MAX_BASIS_LANES;
            for l in 0..lanes {
                let (weights, goals, _) = &jobs[l_job[l]];
                u[l] = self.start[l_dim[l]];
                goal[l] = goals[l_dim[l]];
                if basis_major {
                    for i in 0..g {
                        wt[i][l] = weights[l_dim[l] * g + i];
                    }
                }
            }
            for j in 0..steps {
                for l in 0..lanes {
                    jobs[l_job[l]].2[j * d + l_dim[l]] = u[l];
                }
                let mut p = [zero; LANES];
                if j < table_steps && basis_major {
                    for (f, w) in self.table[j * g..(j + 1) * g].iter().zip(&wt) {
                        for l in 0..LANES {
                            p[l] += w[l] * f;
                        }
                    }
                } else {
                    let phase = self.phase(j);
                    for l in 0..lanes {
                        let w = &jobs[l_job[l]].0[l_dim[l] * g..(l_dim[l] + 1) * g];
                        p[l] = if j < table_steps {
                            dot(w, &self.table[j * g..(j + 1) * g])
                        } else if phase > 0.0 {
                            w.iter()
                                .zip(&self.centres)
                                .map(|(w, b)| w * (scale * (phase - b) * (phase - b)).exp())
                                .sum()
                        } else {
                            0.0
                        };
                    }
                }
                for l in 0..LANES {
                    let a = (kappa * (goal[l] - u[l]) - delta * v[l] + p[l]) * inv_tau;
                    v[l] += a;
                    u[l] += v[l];
                }
            }
        }
    }
}

/// Basis functions up to which [`Dmp::integrate_many`] keeps a block's weights in a fixed
/// array (the paper: G = 10); more take the slower path of one dot product per lane.
const MAX_BASIS_LANES: usize = 32;

/// Dot product of two equally long slices.
fn dot(a: &[f64], b: &[f64]) -> f64 {
    a.iter().zip(b).map(|(x, y)| x * y).sum()
}

/// Dimensions of several actions a batch steps side by side (see [`Dmp::integrate_many`]): 4
/// actions of the 2-D via-point task in one block.
const LANES: usize = 8;

/// Dimensions one action's rollout steps side by side (see [`Dmp::integrate`]): the 2-D
/// via-point task in one block, the 7 joints of bin picking in two.
const SINGLE_LANES: usize = 4;

/// `p*_j = τ a*_j − κ (g − u_j) + δ v*_j` in dimension `d`: the perturbation that makes the
/// rollout's update from the demonstrated state `(u_j, v*_j)` land exactly on `u_{j+1}`
/// (`v*_j = u_j − u_{j−1}`, `v*_0 = 0` as the rollout's `v_0`, `a*_j = v*_{j+1} − v*_j`).
fn fit_target(
    demo: &[Vec<f64>],
    goal: &[f64],
    (tau, kappa, delta): (f64, f64, f64),
    j: usize,
    d: usize,
) -> f64 {
    let v = if j == 0 {
        0.0
    } else {
        demo[j][d] - demo[j - 1][d]
    };
    let v_next = demo[j + 1][d] - demo[j][d];
    tau * (v_next - v) - kappa * (goal[d] - demo[j][d]) + delta * v
}

/// Jerk `J = Σ_k ‖u_k − 3u_{k−1} + 3u_{k−2} − u_{k−3}‖` (the third difference Δ³u) over the
/// given samples; the via-point criterion (14) passes the first K samples of a rollout. Fewer
/// than four samples have no third difference and give 0.
pub fn jerk(traj: &[Vec<f64>]) -> f64 {
    traj.windows(4)
        .map(|s| {
            (0..s[3].len())
                .map(|d| (s[3][d] - 3.0 * s[2][d] + 3.0 * s[1][d] - s[0][d]).powi(2))
                .sum::<f64>()
                .sqrt()
        })
        .sum()
}

/// [`jerk`] of samples stored row-major, `dim` values per sample (as [`Dmp::rollout_into`]
/// writes them). `dim` must be at least 1.
///
/// The same operations in the same order as [`jerk`], so the same bits, but the norms of a
/// run of steps are taken first (their square roots overlap) and summed after, in order:
/// 0.39 µs instead of 0.42 µs for 150 samples in 2 dimensions (bench `via_points`, `jerk`).
pub fn jerk_flat(samples: &[f64], dim: usize) -> f64 {
    const RUN: usize = 64;
    let steps = samples.len() / dim;
    // The empty sum (−0.0 or 0.0 as `Sum` has it), where `jerk`'s sums start.
    let zero: f64 = std::iter::empty::<f64>().sum();
    let mut total = zero;
    let mut norms = [0.0; RUN];
    let mut k = 3;
    while k < steps {
        let end = steps.min(k + RUN);
        for (n, k) in norms.iter_mut().zip(k..end) {
            let s = &samples[(k - 3) * dim..(k + 1) * dim];
            let (s0, rest) = s.split_at(dim);
            let (s1, rest) = rest.split_at(dim);
            let (s2, s3) = rest.split_at(dim);
            let mut sq = zero;
            for d in 0..dim {
                sq += (s3[d] - 3.0 * s2[d] + 3.0 * s1[d] - s0[d]).powi(2);
            }
            *n = sq.sqrt();
        }
        for n in &norms[..end - k] {
            total += n;
        }
        k = end;
    }
    total
}

/// A Cholesky factor `L` (lower triangle, row-major, n × n) of a symmetric positive definite matrix.
struct Cholesky<'a> {
    l: &'a [f64],
    n: usize,
}

impl Cholesky<'_> {
    /// Solves `L Lᵀ x = b` in place.
    fn solve(&self, b: &mut [f64]) {
        let (l, n) = (self.l, self.n);
        for i in 0..n {
            let s: f64 = (0..i).map(|k| l[i * n + k] * b[k]).sum();
            b[i] = (b[i] - s) / l[i * n + i];
        }
        for i in (0..n).rev() {
            let s: f64 = (i + 1..n).map(|k| l[k * n + i] * b[k]).sum();
            b[i] = (b[i] - s) / l[i * n + i];
        }
    }
}

/// Factors the symmetric `a` (n × n, row-major) in place; None if a pivot falls below 10⁻¹² of
/// the largest diagonal entry, i.e. the matrix is singular to working precision. The normal
/// equations are only G × G (G ≈ 10), so a plain unblocked factorisation is all they need.
fn cholesky(a: &mut [f64], n: usize) -> Option<Cholesky<'_>> {
    let max_diag = (0..n).map(|i| a[i * n + i]).fold(0.0, f64::max);
    let tol = 1e-12 * max_diag;
    for j in 0..n {
        let s: f64 = (0..j).map(|k| a[j * n + k] * a[j * n + k]).sum();
        let pivot = a[j * n + j] - s;
        // NaN, from a non-finite entry, fails too.
        if pivot.is_nan() || pivot <= tol {
            return None;
        }
        let ljj = pivot.sqrt();
        a[j * n + j] = ljj;
        for i in j + 1..n {
            let s: f64 = (0..j).map(|k| a[i * n + k] * a[j * n + k]).sum();
            a[i * n + j] = (a[i * n + j] - s) / ljj;
        }
    }
    Some(Cholesky { l: a, n })
}

#[cfg(test)]
mod tests {
    use super::*;

    const K: usize = 150;

    /// `s(τ) = 10τ³ − 15τ⁴ + 6τ⁵`, the rest-to-rest minimum-jerk timing.
    fn min_jerk(t: f64) -> f64 {
        t * t * t * (10.0 + t * (-15.0 + 6.0 * t))
    }

    /// A 2-D half circle from (−1, 0) over (−0.5, 0.5) to (0, 0), K samples, minimum-jerk timing.
    fn arc_demo() -> Vec<Vec<f64>> {
        (0..K)
            .map(|k| {
                let s = std::f64::consts::PI * min_jerk(k as f64 / (K - 1) as f64);
                vec![-0.5 - 0.5 * s.cos(), 0.5 * s.sin()]
            })
            .collect()
    }

    fn params(basis: usize) -> DmpParams {
        DmpParams {
            basis,
            ..DmpParams::default()
        }
    }

    fn max_error(a: &[Vec<f64>], b: &[Vec<f64>]) -> f64 {
        a.iter()
            .zip(b)
            .map(|(x, y)| {
                x.iter()
                    .zip(y)
                    .map(|(p, q)| (p - q).powi(2))
                    .sum::<f64>()
                    .sqrt()
            })
            .fold(0.0, f64::max)
    }

    #[test]
    fn fitted_rollout_follows_the_demonstration_better_with_more_basis_functions() {
        let demo = arc_demo();
        let errors: Vec<f64> = [5, 10, 20]
            .iter()
            .map(|&g| {
                let dmp = Dmp::fit(&params(g), &demo).unwrap();
                max_error(&dmp.rollout(K), &demo)
            })
            .collect();
        println!("max fit error for G = 5, 10, 20: {errors:?}");
        // Measured 0.066, 0.0109, 0.0051 on this half circle of radius 0.5, worst in the
        // first 30 steps. The error shrinks only about as 1/G: at the start p* = −κ (g − u_0)
        // is far from 0 in x at c = 1, the edge of the centres, and the Gaussians fit that with
        // a ringing of a few per cent that looks the same in units of the centre spacing for
        // every G (as does the ~1 % ripple of Gaussians of width half their spacing); more
        // basis functions only confine it to fewer steps. The soft spring (κ = 0.1) then
        // turns a residual r in p into a position offset of up to about r/κ.
        assert!(errors[1] < 0.015, "G = 10: {}", errors[1]);
        assert!(errors[2] < 0.007, "G = 20: {}", errors[2]);
        assert!(errors[0] > errors[1] && errors[1] > errors[2], "{errors:?}");
    }

    #[test]
    fn fit_targets_recover_the_perturbation_of_a_dmp_motion() {
        // On a motion that a DMP generated, the targets are that DMP's own perturbation: the
        // fit inverts the rollout's update exactly, with no discretisation error.
        let dmp = Dmp::fit(&DmpParams::default(), &arc_demo()).unwrap();
        let theta: Vec<f64> = (0..22).map(|i| (i as f64 * 0.7).cos()).collect();
        let other = dmp.with_parameters(&theta, true).unwrap();
        let motion = other.rollout(K + 5);
        let coefficients = (1.0, 0.1, 2.0 * 0.1f64.sqrt());
        for j in 0..K + 4 {
            let p = other.perturbation(j);
            for d in 0..2 {
                let target = fit_target(&motion, other.goal(), coefficients, j, d);
                assert!(
                    (target - p[d]).abs() < 1e-12,
                    "step {j}: {target} vs {}",
                    p[d]
                );
            }
        }
    }

    #[test]
    fn perturbation_vanishes_once_the_phase_is_zero_and_the_spring_damper_takes_over() {
        let dmp = Dmp::fit(&DmpParams::default(), &arc_demo()).unwrap();
        assert!(dmp.phase(K) > 0.0);
        assert!(dmp.perturbation(K).iter().any(|p| *p != 0.0));
        for j in K + 1..K + 40 {
            assert_eq!(dmp.phase(j), 0.0, "phase at step {j}");
            assert!(dmp.perturbation(j).iter().all(|p| *p == 0.0), "p at {j}");
        }
        // From step K+1 on, the rollout is the pure spring-damper recurrence.
        let traj = dmp.rollout(K + 40);
        let (kappa, delta) = (0.1, 2.0 * 0.1f64.sqrt());
        for j in K + 1..K + 39 {
            for d in 0..2 {
                let v = traj[j][d] - traj[j - 1][d];
                let a = kappa * (dmp.goal()[d] - traj[j][d]) - delta * v;
                let next = traj[j][d] + v + a;
                assert!((traj[j + 1][d] - next).abs() < 1e-14, "step {j}");
            }
        }
    }

    #[test]
    fn the_motion_settles_at_the_goal() {
        let demo = arc_demo();
        let dmp = Dmp::fit(&DmpParams::default(), &demo).unwrap();
        assert_eq!(dmp.goal(), &demo[K - 1][..]);
        let traj = dmp.rollout(600);
        let dist = |u: &[f64]| max_error(&[u.to_vec()], &[dmp.goal().to_vec()]);
        println!(
            "distance to the goal after K + 30 steps: {:e}",
            dist(&traj[K + 29])
        );
        // Measured 3.6e-6 at the end of the paper's K + 30 steps; the spring-damper's slower
        // discrete eigenvalue is about 0.82 per step, so it keeps shrinking geometrically.
        assert!(dist(&traj[K + 29]) < 1e-4, "{}", dist(&traj[K + 29]));
        assert!(dist(&traj[599]) < 1e-12, "{}", dist(&traj[599]));
    }

    #[test]
    fn parameters_round_trip() {
        let dmp = Dmp::fit(&DmpParams::default(), &arc_demo()).unwrap();
        for with_goal in [false, true] {
            let theta = dmp.parameters(with_goal);
            assert_eq!(theta.len(), dmp.n_parameters(with_goal));
            assert_eq!(&theta[..20], dmp.weights());
            let copy = dmp.with_parameters(&theta, with_goal).unwrap();
            assert_eq!(copy, dmp);
            let mut flat = vec![0.0; (K + 30) * 2];
            dmp.rollout_with(&theta, with_goal, K + 30, &mut flat)
                .unwrap();
            let nested: Vec<f64> = dmp.rollout(K + 30).concat();
            assert_eq!(flat, nested);
        }
        let theta = dmp.parameters(true);
        assert!(dmp.with_parameters(&theta[..21], true).is_err());
        assert!(dmp.with_parameters(&theta, false).is_err());
        let mut nan = theta.clone();
        nan[3] = f64::NAN;
        assert!(dmp.with_parameters(&nan, true).is_err());
        assert!(dmp.rollout_with(&theta, true, 10, &mut [0.0; 19]).is_err());
        // Weights and goal land where `parameters` put them.
        let mut changed = theta.clone();
        changed[12] = 7.0;
        changed[21] = -3.0;
        let other = dmp.with_parameters(&changed, true).unwrap();
        assert_eq!(other.weights()[12], 7.0);
        assert_eq!(other.goal()[1], -3.0);
    }

    #[test]
    fn the_motion_is_affine_in_weights_and_goal() {
        let dmp = Dmp::fit(&DmpParams::default(), &arc_demo()).unwrap();
        let steps = K + 30;
        for with_goal in [false, true] {
            let n = dmp.n_parameters(with_goal);
            let t1: Vec<f64> = (0..n).map(|i| ((i * 7 + 3) % 11) as f64 - 5.0).collect();
            let t2: Vec<f64> = (0..n).map(|i| (i as f64 * 0.37).sin()).collect();
            let sum: Vec<f64> = t1.iter().zip(&t2).map(|(a, b)| a + b).collect();
            let run = |theta: &[f64]| {
                let mut out = vec![0.0; steps * 2];
                dmp.rollout_with(theta, with_goal, steps, &mut out).unwrap();
                out
            };
            let (r0, r1, r2, r12) = (run(&vec![0.0; n]), run(&t1), run(&t2), run(&sum));
            for i in 0..steps * 2 {
                let lhs = r12[i] - r0[i];
                let rhs = (r1[i] - r0[i]) + (r2[i] - r0[i]);
                assert!((lhs - rhs).abs() < 1e-9 * (1.0 + rhs.abs()), "entry {i}");
            }
        }
    }

    /// The recurrence written out plainly: fresh exponentials every step, division by τ.
    fn reference_rollout(dmp: &Dmp, theta: &[f64], steps: usize) -> Vec<f64> {
        let (d, g) = (dmp.dim(), dmp.basis());
        let p = dmp.params();
        let mut out = vec![0.0; steps * d];
        for dim in 0..d {
            let (mut u, mut v) = (dmp.start()[dim], 0.0);
            for j in 0..steps {
                out[j * d + dim] = u;
                let c = dmp.phase(j);
                let pert: f64 = if c > 0.0 {
                    (0..g)
                        .map(|i| {
                            let b = dmp.centres()[i];
                            theta[dim * g + i]
                                * (-(c - b).powi(2) / (2.0 * dmp.width().powi(2))).exp()
                        })
                        .sum()
                } else {
                    0.0
                };
                let a = (p.kappa * (dmp.goal()[dim] - u) - dmp.damping() * v + pert) / p.tau;
                v += a;
                u += v;
            }
        }
        out
    }

    #[test]
    fn rollouts_match_the_plain_recurrence_also_past_the_precomputed_phases() {
        // τ = 200 keeps the phase positive for 151·200 steps, beyond the table of basis
        // activations, so the last part of the rollout evaluates them on the fly.
        let slow = DmpParams {
            tau: 200.0,
            ..DmpParams::default()
        };
        for params in [DmpParams::default(), slow] {
            // A slow phase covers too little of the demonstration to fit it, so no fit here.
            let dmp = Dmp::blank(&params, 2, K, vec![-1.0, 0.0], vec![0.0, 0.0]);
            let steps = if params.tau > 1.0 { 20_000 } else { K + 30 };
            assert_eq!(dmp.phase(steps) > 0.0, params.tau > 1.0);
            let theta: Vec<f64> = (0..20).map(|i| 0.05 * (i as f64 * 1.3).sin()).collect();
            let mut fast = vec![0.0; steps * 2];
            dmp.rollout_with(&theta, false, steps, &mut fast).unwrap();
            let plain = reference_rollout(&dmp, &theta, steps);
            let worst = fast
                .iter()
                .zip(&plain)
                .map(|(a, b)| (a - b).abs())
                .fold(0.0, f64::max);
            assert!(worst < 1e-9, "τ = {}: {worst:e}", params.tau);
        }
    }

    /// The rollout of the first version, four dimensions side by side, each perturbation a
    /// `dot` of the step's row of activations.
    fn previous_rollout(dmp: &Dmp, weights: &[f64], goal: &[f64], steps: usize) -> Vec<f64> {
        const LANES: usize = 4;
        let (d, g) = (dmp.dim, dmp.basis());
        let mut out = vec![0.0; steps * d];
        let (kappa, delta) = (dmp.params.kappa, dmp.delta);
        let inv_tau = 1.0 / dmp.params.tau;
        let table_steps = dmp.table.len() / g;
        let scale = -0.5 / (dmp.width * dmp.width);
        for first in (0..d).step_by(LANES) {
            let lanes = LANES.min(d - first);
            let (mut u, mut v) = ([0.0; LANES], [0.0; LANES]);
            u[..lanes].copy_from_slice(&dmp.start[first..first + lanes]);
            for j in 0..steps {
                let phase = if j < table_steps { 1.0 } else { dmp.phase(j) };
                for l in 0..lanes {
                    let dim = first + l;
                    let w = &weights[dim * g..(dim + 1) * g];
                    out[j * d + dim] = u[l];
                    let p = if j < table_steps {
                        dot(w, &dmp.table[j * g..(j + 1) * g])
                    } else if phase > 0.0 {
                        w.iter()
                            .zip(&dmp.centres)
                            .map(|(w, b)| w * (scale * (phase - b) * (phase - b)).exp())
                            .sum()
                    } else {
                        0.0
                    };
                    let a = (kappa * (goal[dim] - u[l]) - delta * v[l] + p) * inv_tau;
                    v[l] += a;
                    u[l] += v[l];
                }
            }
        }
        out
    }

    /// Lanes stepped as vectors, and batches of actions, give bit for bit the rollouts of the first version (1, 2 and 7 dimensions, also past the table).
    #[test]
    fn rollouts_and_batches_are_bitwise_those_of_the_first_version() {
        let slow = DmpParams {
            tau: 200.0,
            ..DmpParams::default()
        };
        for (params, steps) in [(DmpParams::default(), K + 30), (slow, 17_000)] {
            for d in [1, 2, 7] {
                let start: Vec<f64> = (0..d).map(|i| 0.3 * i as f64 - 1.0).collect();
                let goal: Vec<f64> = (0..d).map(|i| 0.1 * i as f64).collect();
                let dmp = Dmp::blank(&params, d, K, start, goal);
                let n = dmp.n_parameters(true);
                let thetas: Vec<f64> = (0..5 * n).map(|i| 0.05 * (i as f64 * 1.3).sin()).collect();
                let mut outs = vec![vec![0.0; steps * d]; 5];
                dmp.rollout_batch_with(&thetas, true, steps, &mut outs)
                    .unwrap();
                for (theta, batched) in thetas.chunks_exact(n).zip(&outs) {
                    let w = d * dmp.basis();
                    let old = previous_rollout(&dmp, &theta[..w], &theta[w..], steps);
                    let mut single = vec![0.0; steps * d];
                    dmp.rollout_with(theta, true, steps, &mut single).unwrap();
                    let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
                    assert_eq!(bits(&single), bits(&old), "D = {d}, τ = {}", params.tau);
                    assert_eq!(bits(batched), bits(&old), "D = {d}, τ = {}", params.tau);
                }
                assert!(
                    dmp.rollout_batch_with(&thetas[1..], true, steps, &mut outs)
                        .is_err()
                );
            }
        }
    }

    #[test]
    fn dimensions_are_fitted_and_rolled_out_independently() {
        // Seven dimensions (two blocks of side-by-side lanes) give bit for bit what seven
        // one-dimensional DMPs give.
        let demo: Vec<Vec<f64>> = (0..K)
            .map(|k| {
                let t = k as f64 / (K - 1) as f64;
                (0..7)
                    .map(|d| (d as f64 + 1.0) * (t * (d as f64 + 0.5)).sin() + 0.1 * d as f64)
                    .collect()
            })
            .collect();
        let p = DmpParams::default();
        let joint = Dmp::fit(&p, &demo).unwrap();
        let traj = joint.rollout(K + 30);
        for d in 0..7 {
            let single: Vec<Vec<f64>> = demo.iter().map(|u| vec![u[d]]).collect();
            let alone = Dmp::fit(&p, &single).unwrap();
            assert_eq!(alone.weights(), &joint.weights()[d * 10..(d + 1) * 10]);
            let own = alone.rollout(K + 30);
            for j in 0..K + 30 {
                assert_eq!(own[j][0], traj[j][d], "dimension {d}, step {j}");
            }
        }
    }

    #[test]
    fn jerk_sums_third_differences() {
        // u_k = (k³, 2k³): Δ³u = (6, 12) at every step from k = 3 on.
        let traj: Vec<Vec<f64>> = (0..10)
            .map(|k| {
                let c = (k * k * k) as f64;
                vec![c, 2.0 * c]
            })
            .collect();
        let expected = 7.0 * (36.0f64 + 144.0).sqrt();
        assert!((jerk(&traj) - expected).abs() < 1e-9);
        assert!((jerk_flat(&traj.concat(), 2) - expected).abs() < 1e-9);
        assert_eq!(jerk(&traj[..3]), 0.0);
        // A straight line at constant speed has no jerk.
        let line: Vec<Vec<f64>> = (0..20).map(|k| vec![k as f64, -0.5 * k as f64]).collect();
        assert_eq!(jerk(&line), 0.0);
        // The flat version gives the nested one's bits, also over more than one run of norms.
        for (dim, steps) in [(1, 2), (1, 200), (2, 150), (2, 180), (3, 67), (7, 130)] {
            let traj: Vec<Vec<f64>> = (0..steps)
                .map(|k| {
                    (0..dim)
                        .map(|d| ((k * dim + d) as f64 * 0.37).sin())
                        .collect()
                })
                .collect();
            let (nested, flat) = (jerk(&traj), jerk_flat(&traj.concat(), dim));
            assert_eq!(nested.to_bits(), flat.to_bits(), "D = {dim}, {steps} steps");
        }
    }

    #[test]
    fn std_of_weights_is_the_population_std() {
        let dmp = Dmp::fit(&params(2), &arc_demo()).unwrap();
        let other = dmp.with_parameters(&[1.0, 3.0, 1.0, 3.0], false).unwrap();
        assert_eq!(other.std_of_weights(), 1.0);
        let fitted = Dmp::fit(&DmpParams::default(), &arc_demo()).unwrap();
        assert!(fitted.std_of_weights() > 0.0);
    }

    #[test]
    fn bad_settings_and_demonstrations_are_rejected() {
        let bad = |p: DmpParams, name: &str| {
            let err = p.check().unwrap_err().to_string();
            assert!(err.contains(name), "{err}");
        };
        bad(params(1), "dmp.basis");
        bad(
            DmpParams {
                tau: 0.0,
                ..DmpParams::default()
            },
            "dmp.tau",
        );
        bad(
            DmpParams {
                kappa: f64::NAN,
                ..DmpParams::default()
            },
            "dmp.kappa",
        );
        bad(
            DmpParams {
                delta: Some(-1.0),
                ..DmpParams::default()
            },
            "dmp.delta",
        );
        bad(
            DmpParams {
                width: Some(0.0),
                ..DmpParams::default()
            },
            "dmp.width",
        );
        assert!(Dmp::fit(&params(1), &arc_demo()).is_err());

        let p = DmpParams::default();
        // K − 1 = 9 rows for G = 10 basis functions: too short; 11 samples are enough.
        let err = Dmp::fit(&p, &arc_demo()[..10]).unwrap_err().to_string();
        assert!(err.contains("demonstration length K"), "{err}");
        assert!(Dmp::fit(&p, &arc_demo()[..40]).is_ok());
        // Enough rows, but the phases of 11 samples stay above 0.25 where the lowest centres
        // are almost inactive: numerically singular, and said so.
        let err = Dmp::fit(&p, &arc_demo()[..11]).unwrap_err().to_string();
        assert!(err.contains("singular"), "{err}");
        let narrow = DmpParams {
            width: Some(1e-4),
            ..DmpParams::default()
        };
        assert!(Dmp::fit(&narrow, &arc_demo()).is_err());
        assert!(Dmp::fit(&p, &[]).is_err());
        assert!(Dmp::fit(&p, &[vec![], vec![]]).is_err());
        let mut ragged = arc_demo();
        ragged[40].push(1.0);
        let err = Dmp::fit(&p, &ragged).unwrap_err().to_string();
        assert!(err.contains("sample 40"), "{err}");
        let mut nan = arc_demo();
        nan[7][1] = f64::INFINITY;
        let err = Dmp::fit(&p, &nan).unwrap_err().to_string();
        assert!(err.contains("sample 7"), "{err}");
    }

    #[test]
    fn params_deserialise_with_defaults_and_reject_unknown_fields() {
        let p: DmpParams = serde_json::from_str(r#"{"basis": 20}"#).unwrap();
        assert_eq!(p.basis, 20);
        assert_eq!(p.damping(), 2.0 * 0.1f64.sqrt());
        assert_eq!(p.basis_width(), 0.5 / 19.0);
        assert!(serde_json::from_str::<DmpParams>(r#"{"gain": 1}"#).is_err());
    }
}
