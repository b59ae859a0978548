//! `U = α A X` and the read-out's row products in AVX-512 intrinsics, and the latter's portable
//! loop compiled with AVX2 and FMA.

use super::span;
use crate::learners::elm::kernels::products::{Rows, rows_times_lanes, strided_times_faer};

/// `U = α A X` for the column-major m × k matrix `A` with leading dimension `lda ≥ m` and the
/// k × n matrix `X` (`U` m × n): AVX-512's panel kernel where the CPU has it, faer elsewhere.
#[allow(clippy::too_many_arguments)]
pub(crate) fn strided_times(
    u: &mut [f64],
    a: &[f64],
    lda: usize,
    x: &[f64],
    m: usize,
    k: usize,
    n: usize,
    alpha: f64,
) {
    assert!(span(&[(k, n)]) == Some(x.len()) && span(&[(m, n)]) == Some(u.len()) && lda >= m);
    assert!(k == 0 || span(&[(lda, k - 1), (m, 1)]).is_some_and(|e| a.len() >= e));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
    {
        // SAFETY: the CPU supports AVX-512F and VL (checked just above) and the slices have
        // the lengths the kernel reads and writes (asserted above).
        return unsafe { avx512::product(u, a, lda, x, m, k, n, alpha) };
    }
    strided_times_faer(u, a, lda, x, m, k, n, alpha)
}

/// [`rows_times`](crate::learners::elm::kernels::products::rows_times): AVX-512 intrinsics
/// where the CPU has them, the portable loop compiled with AVX2 and FMA or without.
pub(crate) fn rows_times(out: &mut [f64], op: Rows<'_>, add: bool) {
    let n = op.n;
    let rows = out.len() / n.max(1);
    assert!(out.len() == rows * n && span(&[(op.kdim, n)]).is_some_and(|e| op.b.len() >= e));
    if rows == 0 || n == 0 {
        return;
    }
    assert!(
        op.kdim == 0
            || span(&[(rows - 1, op.ct), (op.kdim - 1, op.ck)]).is_some_and(|e| op.c.len() > e)
    );
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            // SAFETY: the CPU supports AVX-512F and VL (checked just above); the lengths are
            // asserted.
            return unsafe { avx512::rows_times(out, op, add) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { rows_times_avx2(out, op, add) };
        }
    }
    rows_times_lanes(out, op, add)
}

/// The portable loop of [`rows_times`] compiled with AVX2 and FMA, if the CPU has them (whether
/// it ran): for the test that every path this CPU can run gives the same bits.
#[cfg(test)]
pub(crate) fn rows_times_avx2_fma(out: &mut [f64], op: Rows<'_>, add: bool) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma") {
        // SAFETY: the CPU supports AVX2 and FMA, checked just above.
        unsafe { rows_times_avx2(out, op, add) };
        return true;
    }
    #[cfg(not(target_arch = "x86_64"))]
    let _ = (out, op, add);
    false
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn rows_times_avx2(out: &mut [f64], op: Rows<'_>, add: bool) {
    rows_times_lanes(out, op, add)
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::super::lanes;
    use std::arch::x86_64::*;

    /// `_mm512_set1_pd(*p)` as one load that broadcasts (`vbroadcastsd` from memory), for
    /// values that feed a 512-bit and a 256-bit multiply-add. Given the intrinsic, the
    /// compiler broadcasts such a value to 256 bits from memory and then to 512 bits in a
    /// register: a shuffle on the multiply-adds' ports for every row and k of `rows_times`,
    /// where the read-out's 10 outputs take a 512-bit and a 256-bit vector (the predictions
    /// of 11 targets and the read-out step of 250 rows, paired runs in one process: 0.86 of
    /// the time). A single row waits on its sums' latency instead, and keeps the intrinsic.
    ///
    /// # Safety
    ///
    /// AVX-512F; `p` is valid for reading one f64.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn broadcast(p: *const f64) -> __m512d {
        let b;
        // SAFETY: the caller guarantees that `p` can be read; the instruction reads 8 bytes
        // there and writes only `b`.
        unsafe {
            std::arch::asm!(
                "vbroadcastsd {b}, qword ptr [{p}]",
                b = out(zmm_reg) b,
                p = in(reg) p,
                options(pure, readonly, nostack, preserves_flags)
            );
        }
        b
    }

    /// Row tiles of 16 (two vectors) by column panels of at most `PANEL` columns: 2 · PANEL
    /// accumulators stay in registers (32 on AVX-512) and every element of `P` is loaded once
    /// per panel.
    const PANEL: usize = 12;

    /// The operands of one column panel of [`product`]: `U` (m × NC, column-major), the
    /// m × k matrix `A` with leading dimension `lda`, and `X` (k × NC, column-major).
    #[derive(Clone, Copy)]
    struct Panel {
        u: *mut f64,
        a: *const f64,
        lda: usize,
        m: usize,
        k: usize,
        x: *const f64,
    }

    /// `U = α A X` for the panel `op`, by row tiles of 16.
    ///
    /// # Safety
    ///
    /// AVX-512F and VL; `op.a` points at k columns of `lda ≥ m` values, `op.x` at NC columns
    /// of k values, `op.u` at NC columns of m values.
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn panel<const NC: usize>(op: Panel, alpha: f64) {
        // SAFETY: as the caller's, with i0 < m (and m − i0 ≤ 12 for the half tile).
        #[allow(unused_unsafe)]
        unsafe {
            let va = _mm512_set1_pd(alpha);
            let mut i0 = 0;
            while i0 < op.m {
                if op.m - i0 <= 12 {
                    // The last 12 or fewer rows: a 256-bit second vector, which costs half a
                    // 512-bit one on this project's machine (AMD Zen 4), as in `rows_times`.
                    panel_rows::<NC, true>(op, va, i0);
                    break;
                }
                panel_rows::<NC, false>(op, va, i0);
                i0 += 16;
            }
        }
    }

    /// Rows `i0..i0 + 16` (masked at m) of [`panel`]'s `U`; with `HALF`, rows `i0 + 8..` are
    /// at most 4 and take a 256-bit vector.
    ///
    /// # Safety
    ///
    /// As [`panel`], with `i0 < m` (and `m − i0 ≤ 12` with `HALF`).
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn panel_rows<const NC: usize, const HALF: bool>(op: Panel, va: __m512d, i0: usize) {
        let Panel { u, a, lda, m, k, x } = op;
        // SAFETY (whole body): every access of `a` and `u` is a masked load or store whose
        // enabled lanes are rows < m of a column < k (of `a`) or < NC (of `u`), and `x` is
        // read at rows < k of columns < NC; disabled lanes touch no memory, and their
        // addresses are formed with `wrapping_add` so that none is computed out of bounds.
        #[allow(unused_unsafe)]
        unsafe {
            let m0 = lanes(m - i0);
            let m1 = lanes((m - i0).saturating_sub(8));
            let mh = m1 & 0x0F;
            let mut acc0 = [_mm512_setzero_pd(); NC];
            let mut acc1 = [_mm512_setzero_pd(); NC];
            let mut acch = [_mm256_setzero_pd(); NC];
            for kk in 0..k {
                let col = a.wrapping_add(i0 + kk * lda);
                let a0 = _mm512_maskz_loadu_pd(m0, col);
                let (a1, ah) = if HALF {
                    (
                        _mm512_setzero_pd(),
                        _mm256_maskz_loadu_pd(mh, col.wrapping_add(8)),
                    )
                } else {
                    (
                        _mm512_maskz_loadu_pd(m1, col.wrapping_add(8)),
                        _mm256_setzero_pd(),
                    )
                };
                for c in 0..NC {
                    let b = if HALF {
                        broadcast(x.add(kk + c * k))
                    } else {
                        _mm512_set1_pd(*x.add(kk + c * k))
                    };
                    acc0[c] = _mm512_fmadd_pd(a0, b, acc0[c]);
                    if HALF {
                        acch[c] = _mm256_fmadd_pd(ah, _mm512_castpd512_pd256(b), acch[c]);
                    } else {
                        acc1[c] = _mm512_fmadd_pd(a1, b, acc1[c]);
                    }
                }
            }
            for c in 0..NC {
                let out = u.wrapping_add(i0 + c * m);
                _mm512_mask_storeu_pd(out, m0, _mm512_mul_pd(va, acc0[c]));
                if HALF {
                    let r1 = _mm256_mul_pd(_mm512_castpd512_pd256(va), acch[c]);
                    _mm256_mask_storeu_pd(out.wrapping_add(8), mh, r1);
                } else {
                    _mm512_mask_storeu_pd(out.wrapping_add(8), m1, _mm512_mul_pd(va, acc1[c]));
                }
            }
        }
    }

    /// `U = α A X` (column-major, `U` m × n with leading dimension m, `A` m × k
    /// with leading dimension `lda`, `X` k × n) by panels of at most `PANEL` columns.
    ///
    /// # Safety
    ///
    /// AVX-512F and VL; `u.len() == m · n`, `lda ≥ m`, `a.len() ≥ lda · (k − 1) + m`,
    /// `x.len() == k · n`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f,avx512vl")]
    pub(super) unsafe fn product(
        u: &mut [f64],
        a: &[f64],
        lda: usize,
        x: &[f64],
        m: usize,
        k: usize,
        n: usize,
        alpha: f64,
    ) {
        let mut c0 = 0;
        while c0 < n {
            let nc = (n - c0).min(PANEL);
            let op = Panel {
                u: u[c0 * m..].as_mut_ptr(),
                a: a.as_ptr(),
                lda,
                m,
                k,
                x: x[c0 * k..].as_ptr(),
            };
            // SAFETY: columns c0..c0 + nc of `u` and `x` exist (nc ≤ n − c0), and the caller
            // guarantees the CPU feature and the lengths.
            unsafe {
                match nc {
                    1 => panel::<1>(op, alpha),
                    2 => panel::<2>(op, alpha),
                    3 => panel::<3>(op, alpha),
                    4 => panel::<4>(op, alpha),
                    5 => panel::<5>(op, alpha),
                    6 => panel::<6>(op, alpha),
                    7 => panel::<7>(op, alpha),
                    8 => panel::<8>(op, alpha),
                    9 => panel::<9>(op, alpha),
                    10 => panel::<10>(op, alpha),
                    11 => panel::<11>(op, alpha),
                    _ => panel::<PANEL>(op, alpha),
                }
            }
            c0 += nc;
        }
    }

    /// See [`rows_times`](crate::learners::elm::kernels::products::rows_times): blocks of up
    /// to 8 vectors (64 outputs) by groups of rows, as many as keep 24 accumulators or fewer in
    /// registers. A last vector of at most 4 outputs is a 256-bit one: this project's AVX-512
    /// machine (AMD Zen 4) runs every 512-bit operation as two 256-bit halves whatever its mask,
    /// so the planar arm's 10 outputs cost 1.5 vectors instead of 2 (same bits: each lane's
    /// chain is the same).
    ///
    /// # Safety
    ///
    /// The CPU must support AVX-512F and AVX-512VL; `out.len() = rows · n`,
    /// `b.len() ≥ kdim · n`, and `c` holds index `(rows − 1) · ct + (kdim − 1) · ck`.
    #[target_feature(enable = "avx512f,avx512vl")]
    pub(super) unsafe fn rows_times(out: &mut [f64], op: super::Rows<'_>, add: bool) {
        let n = op.n;
        let rows = out.len() / n;
        let out = out.as_mut_ptr();
        let mut o0 = 0;
        while o0 < n {
            let left_out = n - o0;
            let vb = left_out.div_ceil(8).min(8);
            // Whether the block's last vector holds at most 4 outputs.
            let half = left_out <= 64 && left_out - 8 * (vb - 1) <= 4;
            let mut t0 = 0;
            while t0 < rows {
                let left = rows - t0;
                // SAFETY: rows t0.. and outputs o0.. exist; the caller guarantees the rest.
                let done = unsafe {
                    // Groups of T rows while at least T are left; then, for one or two
                    // vectors of outputs, groups of 4 (their 4 · V sums still fill the
                    // pipeline, and a group of 8 for the last 3 of 11 rows did twice the
                    // work); then single rows. `$f` full vectors, `$h` a half one after them.
                    macro_rules! call {
                        ($f:literal, $h:literal, $t:literal) => {{
                            let v = $f + $h as usize;
                            let g = if left >= $t || (v > 2 && left > 1) {
                                $t
                            } else if left > 1 {
                                4
                            } else {
                                1
                            };
                            let count = left.min(g);
                            match g {
                                1 => rows_block::<$f, $h, 1>(out, &op, o0, t0, 1, add),
                                4 if $t != 4 => {
                                    rows_block::<$f, $h, 4>(out, &op, o0, t0, count, add)
                                }
                                _ => rows_block::<$f, $h, $t>(out, &op, o0, t0, count, add),
                            }
                            count
                        }};
                    }
                    match (vb, half) {
                        (1, true) => call!(0, true, 8),
                        (1, false) => call!(1, false, 8),
                        (2, true) => call!(1, true, 8),
                        (2, false) => call!(2, false, 8),
                        (3, true) => call!(2, true, 6),
                        (3, false) => call!(3, false, 6),
                        (4, true) => call!(3, true, 5),
                        (4, false) => call!(4, false, 5),
                        (5, true) => call!(4, true, 4),
                        (5, false) => call!(5, false, 4),
                        (6, true) => call!(5, true, 3),
                        (6, false) => call!(6, false, 3),
                        (7, true) => call!(6, true, 3),
                        (7, false) => call!(7, false, 3),
                        (_, true) => call!(7, true, 3),
                        _ => call!(8, false, 3),
                    }
                };
                t0 += done;
            }
            o0 += 8 * vb;
        }
    }

    /// Rows `t0..t0 + count` (count ≤ T; rows past them repeat the last one and are not
    /// stored), outputs `o0..o0 + 8 F` in 512-bit vectors (masked at n) and, with `HALF`,
    /// the next at most 4 in a 256-bit one.
    ///
    /// # Safety
    ///
    /// AVX-512F and AVX-512VL; as [`rows_times`], with `t0 + count ≤ rows` and `o0 < n`.
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn rows_block<const F: usize, const HALF: bool, const T: usize>(
        out: *mut f64,
        op: &super::Rows<'_>,
        o0: usize,
        t0: usize,
        count: usize,
        add: bool,
    ) {
        // SAFETY (whole body): loads of `b` and stores of `out` are masked to outputs < n of
        // rows < kdim (`b`) or < t0 + count (`out`); `c` is read at rows clamped below
        // t0 + count and k < kdim. Disabled lanes touch no memory; addresses use
        // `wrapping_add`.
        let (c, b) = (op.c.as_ptr(), op.b.as_ptr());
        let (ct, ck, kdim, n) = (op.ct, op.ck, op.kdim, op.n);
        #[allow(unused_unsafe)]
        unsafe {
            let m: [__mmask8; F] = std::array::from_fn(|v| lanes((n - o0).saturating_sub(8 * v)));
            let mh = lanes((n - o0).saturating_sub(8 * F)) & 0x0F;
            let rows: [usize; T] = std::array::from_fn(|t| t0 + t.min(count - 1));
            let mut acc = [[_mm512_setzero_pd(); F]; T];
            let mut acch = [_mm256_setzero_pd(); T];
            for k in 0..kdim {
                let bk = b.wrapping_add(k * n + o0);
                let mut bv = [_mm512_setzero_pd(); F];
                for v in 0..F {
                    bv[v] = _mm512_maskz_loadu_pd(m[v], bk.wrapping_add(8 * v));
                }
                let bh = if HALF {
                    _mm256_maskz_loadu_pd(mh, bk.wrapping_add(8 * F))
                } else {
                    _mm256_setzero_pd()
                };
                for t in 0..T {
                    let s = if HALF && T > 1 {
                        broadcast(c.add(rows[t] * ct + k * ck))
                    } else {
                        _mm512_set1_pd(*c.add(rows[t] * ct + k * ck))
                    };
                    for v in 0..F {
                        acc[t][v] = _mm512_fmadd_pd(bv[v], s, acc[t][v]);
                    }
                    if HALF {
                        acch[t] = _mm256_fmadd_pd(bh, _mm512_castpd512_pd256(s), acch[t]);
                    }
                }
            }
            // With `add`, every row is read before any is written: a row's masked store
            // overlaps the next row's first vector when n is not a multiple of 8, and a load
            // after such a store waits until the store has left the core (the read-out step's
            // 250 rows of 10 outputs spent most of their time there).
            if add {
                for t in 0..count {
                    let row = out.wrapping_add((t0 + t) * n + o0);
                    for v in 0..F {
                        let at = row.wrapping_add(8 * v);
                        acc[t][v] = _mm512_add_pd(_mm512_maskz_loadu_pd(m[v], at), acc[t][v]);
                    }
                    if HALF {
                        let at = row.wrapping_add(8 * F);
                        acch[t] = _mm256_add_pd(_mm256_maskz_loadu_pd(mh, at), acch[t]);
                    }
                }
            }
            for t in 0..count {
                let row = out.wrapping_add((t0 + t) * n + o0);
                for v in 0..F {
                    _mm512_mask_storeu_pd(row.wrapping_add(8 * v), m[v], acc[t][v]);
                }
                if HALF {
                    _mm256_mask_storeu_pd(row.wrapping_add(8 * F), mh, acch[t]);
                }
            }
        }
    }
}
