//! The products of the ELM's updates and read-out: `U = α P X` over the symmetric `P`, the
//! small `Z = A X`, and `out = C B` row by row.

use super::LineMatrix;
use faer::linalg::matmul::matmul;
use faer::{Accum, MatMut, MatRef, Par};

/// `U = α P X` for the symmetric H × H matrix `P` and the H × R matrix `X` (all column-major),
/// the first pass of the batch RLS update over `P`.
///
/// Every entry is `α · (Σ_k P_ik X_kj)` with the sum a chain of fused multiply-adds in
/// ascending `k`: the same bits as faer's product at the default size, which this replaces
/// with AVX-512 only because it is faster there: at H = 250, R = 10, medians of 301 samples
/// on this project's AVX-512 machine, 18.6-19.0 µs against faer's 19.5-20.1 µs (faer is
/// then at the machine's measured multiply-add peak of about 52-62 GFLOP/s on one core).
pub(crate) fn symmetric_times(u: &mut [f64], p: &LineMatrix, x: &[f64], r: usize, alpha: f64) {
    let h = p.dim();
    crate::simd::elm::strided_times(u, p.as_slice(), p.ld(), x, h, h, r, alpha);
}

/// `U = α A X` for the column-major m × k matrix `A` with leading dimension `lda ≥ m` and the
/// k × n matrix `X` (`U` m × n) with faer: [`crate::simd::elm::strided_times`] where the CPU
/// lacks AVX-512.
#[allow(clippy::too_many_arguments)]
pub(crate) fn strided_times_faer(
    u: &mut [f64],
    a: &[f64],
    lda: usize,
    x: &[f64],
    m: usize,
    k: usize,
    n: usize,
    alpha: f64,
) {
    matmul(
        MatMut::from_column_major_slice_mut(u, m, n),
        Accum::Replace,
        MatRef::from_column_major_slice_with_stride(a, m, k, lda),
        MatRef::from_column_major_slice(x, k, n),
        alpha,
        Par::Seq,
    );
}

/// The operands of [`rows_times`]: the coefficients `c(t, k) = c[t · ct + k · ck]` of rows
/// `t` and the row-major `kdim × n` matrix `B`.
#[derive(Clone, Copy, Debug)]
pub(crate) struct Rows<'a> {
    /// The coefficients.
    pub(crate) c: &'a [f64],
    /// The distance in `c` between rows `t` and `t + 1`.
    pub(crate) ct: usize,
    /// The distance in `c` between the coefficients `k` and `k + 1` of a row.
    pub(crate) ck: usize,
    /// `B`, row after row.
    pub(crate) b: &'a [f64],
    /// The rows of `B`: the coefficients per row.
    pub(crate) kdim: usize,
    /// The columns of `B` and of the output.
    pub(crate) n: usize,
}

impl<'a> Rows<'a> {
    /// `c` holds one row of `kdim` coefficients after another (e.g. hidden activations).
    pub(crate) fn by_rows(c: &'a [f64], b: &'a [f64], kdim: usize, n: usize) -> Self {
        Rows {
            c,
            ct: kdim,
            ck: 1,
            b,
            kdim,
            n,
        }
    }

    /// `c` is the column-major `rows × kdim` matrix (e.g. the vectors `u_k` as its columns).
    pub(crate) fn by_columns(
        c: &'a [f64],
        rows: usize,
        b: &'a [f64],
        kdim: usize,
        n: usize,
    ) -> Self {
        Rows {
            c,
            ct: 1,
            ck: rows,
            b,
            kdim,
            n,
        }
    }
}

/// `out[t, :] = Σ_k c(t, k) B[k, :]` (or `out[t, :] + Σ_k …` with `add`) for the row-major
/// `rows × n` matrix `out` and the operands `op` (see [`Rows`]):
/// the read-out of the ELM (rows = targets, `c` = hidden activations, `B` = `W_out`) and its
/// RLS step (rows = neurons, `c` = the vectors `v_k`, `B` = the residuals).
///
/// Every entry's sum is a chain of fused multiply-adds in ascending `k` starting from zero,
/// then added to `out` when `add`; the AVX-512 kernel and the portable loop (also run with
/// AVX2 and FMA) give the same bits, and a row's result does not depend on how many rows are
/// computed together. With `W_out` kept row-major (each neuron's N weights together) the
/// kernel broadcasts one activation against whole vectors of outputs, so that 11 targets'
/// predictions read the weights once: at N = 50 the read-out of an episode's predictions
/// took about 17 µs of a 100 µs episode with dot products over column-major weights.
pub(crate) fn rows_times(out: &mut [f64], op: Rows<'_>, add: bool) {
    crate::simd::elm::rows_times(out, op, add)
}

/// [`rows_times`] in portable loops (8 outputs at a time), with the kernel's order; also
/// compiled inside [`crate::simd::elm`]'s AVX2 and FMA function.
#[inline(always)]
pub(crate) fn rows_times_lanes(out: &mut [f64], op: Rows<'_>, add: bool) {
    let Rows {
        c,
        ct,
        ck,
        b,
        kdim,
        n,
    } = op;
    for (t, row) in out.chunks_exact_mut(n).enumerate() {
        for o0 in (0..n).step_by(8) {
            let w = (n - o0).min(8);
            let mut acc = [0.0; 8];
            for k in 0..kdim {
                let ctk = c[t * ct + k * ck];
                let bk = &b[k * n + o0..k * n + o0 + w];
                for (a, bv) in acc.iter_mut().zip(bk) {
                    *a = bv.mul_add(ctk, *a);
                }
            }
            for (o, a) in row[o0..o0 + w].iter_mut().zip(&acc) {
                *o = if add { *o + a } else { *a };
            }
        }
    }
}

/// `Z = A X` for the column-major m × k matrix `A` and k × n matrix `X` (`Z` m × n,
/// column-major): the batch RLS update's `Z = U T D` (k = n = R).
///
/// Every entry is a chain of fused multiply-adds in ascending `k`, with AVX-512 in the kernel
/// of [`symmetric_times`] (faer's setup and packing outweigh 25 000 multiply-adds), elsewhere
/// with faer.
pub(crate) fn times(z: &mut [f64], a: &[f64], x: &[f64], m: usize, k: usize, n: usize) {
    assert_eq!(a.len(), m * k);
    crate::simd::elm::strided_times(z, a, m, x, m, k, n, 1.0);
}

#[cfg(test)]
mod tests {
    use super::*;

    /// [`rows_times`] gives its documented order's bits on every path this CPU can run, the
    /// same bits for a row whether computed alone or with others, and the plain sums to
    /// rounding.
    #[test]
    fn rows_times_follows_its_order_on_every_path() {
        let mut next = {
            let mut seed = 9u64;
            move || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            }
        };
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (rows, kdim, n) in [
            (1, 250, 10),
            (11, 250, 10),
            (11, 250, 50),
            (11, 250, 77),
            (250, 10, 77),
            (250, 10, 3),
            (7, 13, 65),
            (5, 7, 4),
            (9, 9, 12),
            (3, 1, 1),
            (9, 0, 4),
        ] {
            for (ct, ck) in [(kdim, 1), (1, rows)] {
                let c: Vec<f64> = (0..rows * kdim).map(|_| next()).collect();
                let b: Vec<f64> = (0..kdim * n).map(|_| next()).collect();
                let out0: Vec<f64> = (0..rows * n).map(|_| next()).collect();
                let op = if ct == kdim {
                    Rows::by_rows(&c, &b, kdim, n)
                } else {
                    Rows::by_columns(&c, rows, &b, kdim, n)
                };
                for add in [false, true] {
                    let mut want = out0.clone();
                    for t in 0..rows {
                        for o in 0..n {
                            let s = (0..kdim)
                                .fold(0.0, |s, k| b[k * n + o].mul_add(c[t * ct + k * ck], s));
                            let plain: f64 =
                                (0..kdim).map(|k| b[k * n + o] * c[t * ct + k * ck]).sum();
                            assert!((s - plain).abs() <= 1e-13 * (1.0 + plain.abs()));
                            want[t * n + o] = if add { out0[t * n + o] + s } else { s };
                        }
                    }
                    let mut got = out0.clone();
                    rows_times(&mut got, op, add);
                    assert_eq!(bits(&got), bits(&want), "{rows} × {kdim} × {n}, add {add}");
                    let mut lanes = out0.clone();
                    rows_times_lanes(&mut lanes, op, add);
                    assert_eq!(bits(&lanes), bits(&want), "portable, {rows} × {kdim} × {n}");
                    let mut v2 = out0.clone();
                    if crate::simd::elm::rows_times_avx2_fma(&mut v2, op, add) {
                        assert_eq!(bits(&v2), bits(&want), "AVX2, {rows} × {kdim} × {n}");
                    }
                    if ct == kdim && rows > 1 {
                        // Row by row, as single predictions are computed.
                        let mut one = out0.clone();
                        for (t, row) in one.chunks_exact_mut(n).enumerate() {
                            rows_times(row, Rows::by_rows(&c[t * ct..], &b, kdim, n), add);
                        }
                        assert_eq!(bits(&one), bits(&want), "row by row, {rows} × {kdim} × {n}");
                    }
                }
            }
        }
    }
}
