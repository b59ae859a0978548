//! The weighted recursive least-squares update of the ELM's read-out (Appendix of the paper):
//! per sample or for all samples of an episode at once. `P` is stored as `c · P̂`; see the
//! [module docs](super).

use super::kernels::{Rows, dot, gram, rows_times, symmetric_downdate, symmetric_times, times};
use super::{DEFERRED_RANK, Elm, RlsRule, Scratch};
use crate::core::Samples;

impl Elm {
    /// The per-sample update: u = P̂ h, then rank-one downdates of `P̂` and `W_out`.
    pub(super) fn learn_sequential(&mut self, samples: &Samples) {
        let (h, n) = (self.params.hidden, self.output_dim);
        let lambda = self.forgetting_now();
        self.apply_pending();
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
            rows_times(resid, Rows::by_rows(hv, &self.w_out, h, n), false);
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
        scratch.lambda = lambda;
        *self.scratch = scratch;
    }

    /// All samples of an episode at once, equal to the sequential rule up to rounding.
    ///
    /// With `v_k = P_k h_k`, `P_k = λ^{-k} P_0 − Σ_{j<k} λ^{-(k-j)} β_j v_j v_jᵀ`, so every `v_k`
    /// is a combination `Σ_i T_ik u_i` of the columns of `U = P_0 H`: the recursion runs on
    /// the R × R coefficients `T` and the products `G = Uᵀ H` (`v_jᵀ h_k = Σ_i T_ij G_ik`),
    /// O(R³), and `H`-long vectors are touched only by `U`, `G`, `Y = U T D` and the read-out
    /// step `W += U (T diag(ω β) E)`. `P` is read by one product and written by one symmetric
    /// rank-R downdate (of one triangle, mirrored), which an episode of fewer than
    /// [`DEFERRED_RANK`] samples leaves to the next. Nothing is allocated once the work buffers
    /// have their sizes. (The same recursion on the H-long vectors `v_k` themselves, R(R−1)/2
    /// dot products and as many vector updates, took about 3.6 µs of a 10-joint episode.)
    pub(super) fn learn_batch(&mut self, samples: &Samples) {
        let (h, nout, r) = (self.params.hidden, self.output_dim, samples.len());
        let lambda = self.forgetting_now();
        let c = self.p_scale;
        // Taken out of its box (which keeps its allocation) so that `self` stays borrowable.
        let mut scratch = std::mem::take(&mut *self.scratch);
        let Scratch {
            hm,
            u_mat: u,
            e,
            beta,
            step,
            dots,
            gains,
            g,
            t,
            m,
            yh,
            leverage,
            ..
        } = &mut scratch;
        leverage.clear();
        // Every buffer is overwritten before it is read, so stale values do not matter.
        hm.resize(h * r, 0.0);
        u.resize(h * r, 0.0);
        e.resize(r * nout, 0.0);
        m.resize(r * nout, 0.0);
        g.resize(r * r, 0.0);
        t.resize(r * r, 0.0);
        beta.resize(r, 0.0);
        step.resize(r, 0.0); // ω_k β_k: the read-out step of sample k
        dots.resize(r, 0.0);
        gains.resize(r, 0.0);

        // Column-major H × R buffers: hidden activations and U = P_0 H.
        for (s, col) in hm.chunks_exact_mut(h).enumerate() {
            self.hidden_into(samples.input(s), col);
        }
        symmetric_times(u, &self.p, hm, r, c);
        let pending = self.pending.len() / h;
        if pending > 0 {
            // The previous episode's downdate, not yet in `p`: U −= c Y (Yᵀ H), as
            // Uᵀ += (−c Yᵀ H)ᵀ Yᵀ on the rows of Uᵀ (U's columns).
            yh.resize(pending * r, 0.0);
            gram(&self.pending, hm, h, pending, r, false, yh);
            yh.iter_mut().for_each(|v| *v *= -c);
            rows_times(u, Rows::by_rows(yh, &self.pending, pending, h), true);
        }
        // Residuals of the model before this episode, E = Y − Hᵀ W_0 (R × N, row-major);
        // row k becomes r_k, the residual sample k meets in the sequential rule.
        rows_times(e, Rows::by_rows(hm, &self.w_out, h, nout), false);
        for (k, ek) in e.chunks_exact_mut(nout).enumerate() {
            for (ek, y) in ek.iter_mut().zip(samples.output(k)) {
                *ek = y - *ek;
            }
        }
        // Only G's upper triangle (i ≤ k) is used; G is symmetric up to rounding anyway
        // (G = c Hᵀ P̂ H).
        gram(u, hm, h, r, r, true, g);

        t.fill(0.0);
        let mut inv_lam = 1.0; // λ^{-k}
        for k in 0..r {
            // v_jᵀ h_k for every earlier j, then v_k = λ^{-k} u_k − Σ_j λ^{-(k-j)} β_j (v_jᵀ h_k) v_j.
            for j in 0..k {
                dots[j] = (0..=j).map(|i| t[i + j * r] * g[i + k * r]).sum();
            }
            let mut lam_j = inv_lam; // λ^{-(k-j)}, from j = 0
            // Row k of E apart from the earlier rows, so that the loop runs on whole vectors
            // (indexed, every step reloaded the factor: about 0.7 µs of a 10-joint episode).
            let (earlier, rest) = e.split_at_mut(k * nout);
            let ek = &mut rest[..nout];
            for j in 0..k {
                gains[j] = lam_j * beta[j] * dots[j];
                let f = step[j] * dots[j];
                for (a, b) in ek.iter_mut().zip(&earlier[j * nout..(j + 1) * nout]) {
                    *a -= f * b;
                }
                lam_j *= lambda;
            }
            for i in 0..k {
                t[i + k * r] = -(i..k).map(|j| gains[j] * t[i + j * r]).sum::<f64>();
            }
            t[k + k * r] = inv_lam;
            let q: f64 = (0..=k).map(|i| t[i + k * r] * g[i + k * r]).sum();
            leverage.push(q);
            let w = samples.weight(k);
            (beta[k], step[k]) = match self.params.rule {
                RlsRule::Weighted => (w / (lambda + w * q), w / (lambda + w * q)),
                RlsRule::PaperLiteral => (1.0 / (lambda + q), w / (lambda + q)),
            };
            inv_lam /= lambda;
        }

        // W_R = W_0 + V diag(ω β) E = W_0 + U (T diag(ω β) E); G's buffer takes T diag(ω β).
        for k in 0..r {
            for i in 0..r {
                g[i + k * r] = t[i + k * r] * step[k];
            }
        }
        rows_times(m, Rows::by_columns(g, r, e, r, nout), false);
        rows_times(&mut self.w_out, Rows::by_columns(u, h, m, r, nout), true);
        // P_R = c λ^{-R} (P̂_0 − Y Yᵀ) with Y = V diag(√(λ^k β_k / c)) = U T diag(√(λ^k β_k / c))
        // (dividing by c here lets the columns of episodes with other c join one downdate),
        // written after the columns still pending.
        let mut lam_k = 1.0;
        for k in 0..r {
            let f = (beta[k] * lam_k / c).sqrt();
            t[k * r..(k + 1) * r].iter_mut().for_each(|v| *v *= f);
            lam_k *= lambda;
        }
        self.pending.resize((pending + r) * h, 0.0);
        times(&mut self.pending[pending * h..], u, t, h, r, r);
        if pending + r >= DEFERRED_RANK {
            self.apply_pending();
        }
        self.p_scale = c * inv_lam;
        scratch.lambda = lambda;
        *self.scratch = scratch;
        self.renormalise();
    }

    /// Applies the deferred downdate `P̂ ← P̂ − Y Yᵀ`, if any.
    pub(super) fn apply_pending(&mut self) {
        let h = self.params.hidden;
        if !self.pending.is_empty() {
            symmetric_downdate(&mut self.p, &self.pending, self.pending.len() / h);
            self.pending.clear();
        }
    }

    /// Folds an extreme scale factor back into `P̂` (needed only after ~10^8 samples with λ < 1).
    fn renormalise(&mut self) {
        if !(1e-100..=1e100).contains(&self.p_scale) {
            self.apply_pending();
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

    /// Two models with `params`, one with the batch update and one with the sequential one.
    fn batch_and_sequential(params: ElmParams) -> (super::super::Elm, super::super::Elm) {
        let with = |update| {
            elm(ElmParams {
                update,
                ..params.clone()
            })
        };
        (with(RlsUpdate::Batch), with(RlsUpdate::Sequential))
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
                let (mut batch, mut seq) = batch_and_sequential(ElmParams {
                    rule,
                    forgetting,
                    ..ElmParams::default()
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

    /// Episodes of fewer than [`DEFERRED_RANK`] samples leave their downdate pending: after an
    /// odd number of them a pending one is there, `P` (with it) is the sequential rule's to
    /// rounding, a model saved and read back with it pending goes on with the same bits as
    /// one never saved, and the model's check refuses a pending downdate of the wrong size.
    #[test]
    fn deferred_downdate_is_saved_and_equals_the_sequential_rule() {
        use super::super::DEFERRED_RANK;
        let (mut batch, mut seq) = batch_and_sequential(ElmParams {
            forgetting: 0.9999,
            ..ElmParams::default()
        });
        let h = batch.params.hidden;
        let batches = data(8, 14, 10);
        const { assert!(10 < DEFERRED_RANK && 20 >= DEFERRED_RANK) };
        for b in &batches[..7] {
            batch.learn(b);
            seq.learn(b);
        }
        assert_eq!(
            batch.pending.len(),
            h * 10,
            "the 7th episode's downdate is pending"
        );
        let dp = rel_diff(&batch.correlation_inverse(), &seq.correlation_inverse());
        assert!(dp < 1e-10, "P differs by {dp:e}");
        assert!(batch.is_symmetric());

        let json = serde_json::to_string(&batch).unwrap();
        let mut resumed: super::super::Elm = serde_json::from_str(&json).unwrap();
        resumed.check().unwrap();
        for b in &batches[7..] {
            batch.learn(b);
            resumed.learn(b);
        }
        let bits = |m: &super::super::Elm| {
            let w = m.read_out().into_iter().flatten();
            let p = m.correlation_inverse().into_iter().flatten();
            w.chain(p).map(f64::to_bits).collect::<Vec<_>>()
        };
        assert!(
            bits(&batch) == bits(&resumed),
            "the resumed model went another way"
        );

        let mut bad = resumed.clone();
        bad.pending = vec![0.0; h * 10 + 1];
        let err = bad.check().unwrap_err().to_string();
        assert!(err.contains("deferred downdate"), "{err}");
    }

    /// Forgetting pauses once `P`'s scale reaches [`super::super::P_GROWTH_CAP`] / ε: samples
    /// from a small region (most directions never excited) with the strongest forgetting
    /// allowed, 10⁵ of them, would grow it by e¹⁰; it stops at the cap, and the model stays
    /// finite with non-negative leverages.
    #[test]
    fn forgetting_pauses_at_the_cap() {
        use super::super::P_GROWTH_CAP;
        for update in [RlsUpdate::Batch, RlsUpdate::Sequential] {
            let params = ElmParams {
                hidden: 20,
                forgetting: 1.0 - 1e-4,
                update,
                ..ElmParams::default()
            };
            let mut model = elm(params.clone());
            let mut rng = BabbleRng::seed_from_u64(4);
            for _ in 0..10_000 {
                let mut b = Samples::new(2, 3);
                for _ in 0..10 {
                    let x = [rng.random_range(0.1..0.12), rng.random_range(-0.1..-0.08)];
                    b.push(&x, &[x[0], x[1], 0.5], 1.0);
                }
                model.learn(&b);
                assert!(model.leverages().iter().all(|&q| q >= 0.0), "{update:?}");
            }
            let growth = model.p_scale * params.epsilon;
            let limit = P_GROWTH_CAP / params.forgetting.powi(10);
            assert!(
                (P_GROWTH_CAP..=limit).contains(&growth),
                "{update:?}: c ε = {growth:e}"
            );
            assert!(model.is_finite());
            assert_eq!(model.last_forgetting(), 1.0);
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
