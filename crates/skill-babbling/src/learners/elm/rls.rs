//! The weighted recursive least-squares update of the ELM's read-out (Appendix of the paper):
//! per sample or for all samples of an episode at once. `P` is stored as `c · P̂`; see the
//! [module docs](super).

use super::kernels::{
    dot, multi_dot, rows_times, scale_sub_columns, symmetric_rank_update, symmetric_times,
};
use super::{Elm, RlsRule, Scratch};
use crate::core::Samples;

impl Elm {
    /// The per-sample update: u = P̂ h, then rank-one downdates of `P̂` and `W_out`.
    pub(super) fn learn_sequential(&mut self, samples: &Samples) {
        let (h, n) = (self.params.hidden, self.output_dim);
        let lambda = self.params.forgetting;
        // Taken out of its box (which keeps its allocation) so that `self` stays borrowable.
        let mut scratch = std::mem::take(&mut *self.scratch);
        let Scratch {
            hv,
            u,
            resid,
            leverage,
            ..
        } = &mut scratch;
        leverage.clear();
        hv.resize(h, 0.0);
        u.resize(h, 0.0);
        resid.resize(n, 0.0);
        for s in 0..samples.len() {
            let w = samples.weight(s);
            self.hidden_into(samples.input(s), hv);
            // u = P̂ h; P̂ is symmetric, so column i is row i.
            for (i, ui) in u.iter_mut().enumerate() {
                *ui = dot(self.p.col(i), hv);
            }
            let c = self.p_scale;
            let q = c * dot(hv, u);
            leverage.push(q);
            let (beta, omega) = match self.params.rule {
                RlsRule::Weighted => (w / (lambda + w * q), 1.0),
                RlsRule::PaperLiteral => (1.0 / (lambda + q), w),
            };
            rows_times(resid, hv, h, 1, &self.w_out, h, n, false);
            for (r, y) in resid.iter_mut().zip(samples.output(s)) {
                *r = y - *r;
            }
            // W += ω β (P h) rᵀ with P h = c u.
            for (row, uk) in self.w_out.chunks_exact_mut(n).zip(u.iter()) {
                for (wkj, r) in row.iter_mut().zip(resid.iter()) {
                    *wkj += (omega * beta * c * r) * uk;
                }
            }
            // P_new = (P − β (Ph)(Ph)ᵀ) / λ = (c/λ) (P̂ − s sᵀ) with s = √(β c) u.
            let f = (beta * c).sqrt();
            u.iter_mut().for_each(|v| *v *= f);
            for (j, &uj) in u.iter().enumerate() {
                self.p
                    .col_mut(j)
                    .iter_mut()
                    .zip(u.iter())
                    .for_each(|(pij, ui)| *pij -= ui * uj);
            }
            self.p_scale = c / lambda;
            self.renormalise();
        }
        *self.scratch = scratch;
    }

    /// All samples of an episode at once, equal to the sequential rule up to rounding.
    ///
    /// With `v_k = P_k h_k`, `P_k = λ^{-k} P_0 − Σ_{j<k} λ^{-(k-j)} β_j v_j v_jᵀ`, so every `v_k`
    /// follows from `U = P_0 H` and the earlier `v_j`: `P` is read by one product and written
    /// by one symmetric rank-R downdate (of one triangle, mirrored), and the recursion costs
    /// only O(R² H). Nothing is allocated once the work buffers have their sizes.
    pub(super) fn learn_batch(&mut self, samples: &Samples) {
        let (h, nout, r) = (self.params.hidden, self.output_dim, samples.len());
        let lambda = self.params.forgetting;
        let c = self.p_scale;
        // Taken out of its box (which keeps its allocation) so that `self` stays borrowable.
        let mut scratch = std::mem::take(&mut *self.scratch);
        let Scratch {
            hm,
            v,
            e,
            beta,
            step,
            dots,
            gains,
            leverage,
            ..
        } = &mut scratch;
        leverage.clear();
        // Every buffer is overwritten before it is read, so stale values do not matter.
        hm.resize(h * r, 0.0);
        v.resize(h * r, 0.0);
        e.resize(r * nout, 0.0);
        beta.resize(r, 0.0);
        step.resize(r, 0.0); // ω_k β_k: the read-out step of sample k
        dots.resize(r, 0.0);
        gains.resize(r, 0.0);

        // Column-major H × R buffers: hidden activations and, in place of U, the vectors v_k.
        for (s, col) in hm.chunks_exact_mut(h).enumerate() {
            self.hidden_into(samples.input(s), col);
        }
        symmetric_times(v, &self.p, hm, r, c);
        // Residuals of the model before this episode, E = Y − Hᵀ W_0 (R × N, row-major);
        // row k becomes r_k, the residual sample k meets in the sequential rule.
        rows_times(e, hm, h, 1, &self.w_out, h, nout, false);
        for (k, ek) in e.chunks_exact_mut(nout).enumerate() {
            for (ek, y) in ek.iter_mut().zip(samples.output(k)) {
                *ek = y - *ek;
            }
        }

        let mut inv_lam = 1.0; // λ^{-k}
        for k in 0..r {
            let (done, rest) = v.split_at_mut(k * h);
            let vk = &mut rest[..h];
            let hk = &hm[k * h..(k + 1) * h];
            // v_jᵀ h_k for every earlier j, then v_k = λ^{-k} u_k − Σ_j λ^{-(k-j)} β_j (v_jᵀ h_k) v_j.
            let vh = &mut dots[..k];
            multi_dot(done, hk, vh);
            let mut lam_j = inv_lam; // λ^{-(k-j)}, from j = 0
            for j in 0..k {
                gains[j] = lam_j * beta[j] * vh[j];
                for o in 0..nout {
                    e[k * nout + o] -= step[j] * vh[j] * e[j * nout + o];
                }
                lam_j *= lambda;
            }
            // For k = 0 the scale is λ^0 = 1, which changes no bit.
            scale_sub_columns(vk, inv_lam, done, &gains[..k]);
            let q = dot(hk, vk);
            leverage.push(q);
            let w = samples.weight(k);
            (beta[k], step[k]) = match self.params.rule {
                RlsRule::Weighted => (w / (lambda + w * q), w / (lambda + w * q)),
                RlsRule::PaperLiteral => (1.0 / (lambda + q), w / (lambda + q)),
            };
            inv_lam /= lambda;
        }

        // W_R = W_0 + V diag(ω β) R.
        for (ek, s) in e.chunks_exact_mut(nout).zip(step.iter()) {
            ek.iter_mut().for_each(|v| *v *= s);
        }
        rows_times(&mut self.w_out, v, 1, h, e, r, nout, true);
        // P_R = λ^{-R} (P_0 − Z Zᵀ), Z = V diag(√(λ^k β_k)).
        let mut lam_k = 1.0;
        for (k, vk) in v.chunks_exact_mut(h).enumerate() {
            let f = (beta[k] * lam_k).sqrt();
            scale_sub_columns(vk, f, &[], &[]);
            lam_k *= lambda;
        }
        symmetric_rank_update(&mut self.p, v, r, -1.0 / c);
        self.p_scale = c * inv_lam;
        *self.scratch = scratch;
        self.renormalise();
    }

    /// Folds an extreme scale factor back into `P̂` (needed only after ~10^8 samples with λ < 1).
    fn renormalise(&mut self) {
        if !(1e-100..=1e100).contains(&self.p_scale) {
            let c = self.p_scale;
            self.p.as_mut_slice().iter_mut().for_each(|v| *v *= c);
            self.p_scale = 1.0;
        }
    }
}

#[cfg(test)]
mod tests {
    use super::super::tests::elm;
    use super::super::{ElmParams, RlsRule, RlsUpdate};
    use crate::core::{BabbleRng, InverseModel, Samples};
    use rand::{RngExt, SeedableRng};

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
            for forgetting in [1.0 - 1e-6, 0.9999] {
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
        const LAMBDA: f64 = 0.9999;
        for rule in [RlsRule::Weighted, RlsRule::PaperLiteral] {
            let params = ElmParams {
                hidden: 25,
                rule,
                forgetting: LAMBDA,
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
                        RlsRule::Weighted => (wt / (LAMBDA + wt * q), 1.0),
                        RlsRule::PaperLiteral => (1.0 / (LAMBDA + q), wt),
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
                            p[i][k] = (p[i][k] - kappa[i] * ph[k]) / LAMBDA;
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
}
