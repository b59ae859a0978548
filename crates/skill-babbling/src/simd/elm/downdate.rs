//! The symmetric rank-R downdate in AVX-512 intrinsics: tiles of the lower triangle, each
//! stored with its mirror.

use super::span;
use crate::learners::elm::kernels::LineMatrix;
use crate::learners::elm::kernels::downdate::symmetric_downdate_faer;

/// [`symmetric_downdate`](crate::learners::elm::kernels::downdate::symmetric_downdate):
/// AVX-512 tiles where the CPU has them, faer's lower-triangular product and a mirror
/// elsewhere.
pub(crate) fn symmetric_downdate(p: &mut LineMatrix, z: &[f64], r: usize) {
    let h = p.dim();
    assert!(span(&[(h, r)]) == Some(z.len()));
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        let ld = p.ld();
        let pm = p.as_mut_slice();
        assert!(ld >= h && span(&[(h, ld)]) == Some(pm.len()));
        // SAFETY: the CPU supports AVX-512F (checked just above) and the slices have the
        // lengths the kernel reads and writes (asserted above: `P` holds H columns of `ld`).
        return unsafe { avx512::symmetric_downdate(pm, ld, z, h, r) };
    }
    symmetric_downdate_faer(p, z, r)
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use super::super::lanes;
    use std::arch::x86_64::*;

    /// See [`symmetric_downdate`](crate::learners::elm::kernels::downdate::symmetric_downdate).
    ///
    /// Tiles of 16 rows by 8 columns (8 where no more are left), each of the 16 accumulators
    /// a chain of R dependent fused multiply-adds (the order that gives faer's bits); two
    /// 8 × 8 tiles share the broadcasts of `Z`'s rows. The kernel is bound by the
    /// multiply-adds, the `P + α · sum` and the transposes' shuffles, which share two
    /// execution ports: 8 × 8 tiles alone took the same time (19.7 µs at H = 250, R = 10).
    ///
    /// # Safety
    ///
    /// The CPU must support AVX-512F; `ld ≥ h`, `p.len() ≥ ld · (h − 1) + h`, `z.len() == h · r`.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn symmetric_downdate(
        p: &mut [f64],
        ld: usize,
        z: &[f64],
        h: usize,
        r: usize,
    ) {
        let (pp, zp) = (p.as_mut_ptr(), z.as_ptr());
        // SAFETY (whole body): loads of `z` are masked to rows < h (or read row
        // min(j, h − 1) < h) of columns < r; loads and stores of `p` are masked to rows and
        // columns < h. Disabled lanes touch no memory; their addresses use `wrapping_add`.
        #[allow(unused_unsafe)]
        unsafe {
            let mut j0 = 0;
            while j0 < h {
                // Columns past the matrix repeat its last one: their sums are computed but
                // never stored, and the inner loop needs no branch.
                let jc: [usize; 8] = std::array::from_fn(|c| (j0 + c).min(h - 1));
                let mut i0 = j0;
                while i0 < h {
                    if h - i0 <= 8 {
                        // The last 8 or fewer rows: one tile (half the column blocks end so).
                        rank_tiles::<false>(pp, ld, zp, h, r, i0, j0, &jc);
                        break;
                    }
                    rank_tiles::<true>(pp, ld, zp, h, r, i0, j0, &jc);
                    i0 += 16;
                }
                j0 += 8;
            }
        }
    }

    /// The 8 × 8 tile at rows `i0..`, columns `j0..` of the lower triangle (clipped at h) and,
    /// with `TWO`, the one below it: computed, updated and stored with their mirrors. `jc`
    /// holds the columns `j0..j0 + 8`, clamped below h.
    ///
    /// # Safety
    ///
    /// As [`symmetric_downdate`], with `j0 ≤ i0 < h` (and `h − i0 > 8` with `TWO`).
    #[allow(clippy::too_many_arguments)]
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn rank_tiles<const TWO: bool>(
        pp: *mut f64,
        ld: usize,
        zp: *const f64,
        h: usize,
        r: usize,
        i0: usize,
        j0: usize,
        jc: &[usize; 8],
    ) {
        // SAFETY (whole body): as in `symmetric_downdate`.
        #[allow(unused_unsafe)]
        unsafe {
            let wj = (h - j0).min(8);
            let mj = lanes(wj);
            let wi0 = (h - i0).min(8);
            let wi1 = (h - i0).saturating_sub(8).min(8);
            let (m0, m1) = (lanes(wi0), lanes(wi1));
            let mut acc0 = [_mm512_setzero_pd(); 8];
            let mut acc1 = [_mm512_setzero_pd(); 8];
            for k in 0..r {
                let zk = zp.add(k * h);
                let a0 = _mm512_maskz_loadu_pd(m0, zk.wrapping_add(i0));
                let a1 = if TWO {
                    _mm512_maskz_loadu_pd(m1, zk.wrapping_add(i0 + 8))
                } else {
                    _mm512_setzero_pd()
                };
                for c in 0..8 {
                    let b = _mm512_set1_pd(*zk.add(jc[c]));
                    acc0[c] = _mm512_fmadd_pd(a0, b, acc0[c]);
                    if TWO {
                        acc1[c] = _mm512_fmadd_pd(a1, b, acc1[c]);
                    }
                }
            }
            store_tile(pp, ld, i0, j0, wi0, wj, m0, mj, &acc0);
            if TWO {
                store_tile(pp, ld, i0 + 8, j0, wi1, wj, m1, mj, &acc1);
            }
        }
    }

    /// Stores `P − acc` into the 8 × 8 tile at rows `i0..i0 + wi`, columns `j0..j0 + wj`
    /// of the lower triangle, and its transpose into the mirrored tile of the upper one.
    ///
    /// # Safety
    ///
    /// AVX-512F; `pp` points at the h columns of `P`, `ld` apart, `i0 ≥ j0`, `i0 + wi ≤ h`,
    /// `j0 + wj ≤ h`,
    /// and `mi`, `mj` are the first `wi`, `wj` lanes.
    #[allow(clippy::too_many_arguments)]
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn store_tile(
        pp: *mut f64,
        ld: usize,
        i0: usize,
        j0: usize,
        wi: usize,
        wj: usize,
        mi: __mmask8,
        mj: __mmask8,
        acc: &[__m512d; 8],
    ) {
        // SAFETY (whole body): every load and store is masked to rows and columns < h (by the
        // caller's bounds); addresses use `wrapping_add`.
        #[allow(unused_unsafe)]
        unsafe {
            // t[c]: rows i0.. of column j0 + c, updated (as faer: P + (−1) · sum).
            let mut t = [_mm512_setzero_pd(); 8];
            for c in 0..wj {
                let at = pp.wrapping_add(i0 + (j0 + c) * ld);
                let old = _mm512_maskz_loadu_pd(mi, at);
                t[c] = _mm512_sub_pd(old, acc[c]);
                _mm512_mask_storeu_pd(at, mi, t[c]);
            }
            // Transpose: s[q] holds row i0 + q of the tile, i.e. (by symmetry) rows j0.. of
            // column i0 + q. (Storing the first stage's 128-bit lanes directly, without the
            // two further shuffle stages, was measured slower: 21.8 µs against 19.7 µs.)
            // Index vectors of the second and third stages:
            let pairs_lo = _mm512_set_epi64(13, 12, 5, 4, 9, 8, 1, 0);
            let pairs_hi = _mm512_set_epi64(15, 14, 7, 6, 11, 10, 3, 2);
            let quads_lo = _mm512_set_epi64(11, 10, 9, 8, 3, 2, 1, 0);
            let quads_hi = _mm512_set_epi64(15, 14, 13, 12, 7, 6, 5, 4);
            let u0 = _mm512_unpacklo_pd(t[0], t[1]);
            let u1 = _mm512_unpackhi_pd(t[0], t[1]);
            let u2 = _mm512_unpacklo_pd(t[2], t[3]);
            let u3 = _mm512_unpackhi_pd(t[2], t[3]);
            let u4 = _mm512_unpacklo_pd(t[4], t[5]);
            let u5 = _mm512_unpackhi_pd(t[4], t[5]);
            let u6 = _mm512_unpacklo_pd(t[6], t[7]);
            let u7 = _mm512_unpackhi_pd(t[6], t[7]);
            let v0 = _mm512_permutex2var_pd(u0, pairs_lo, u2);
            let v1 = _mm512_permutex2var_pd(u1, pairs_lo, u3);
            let v2 = _mm512_permutex2var_pd(u0, pairs_hi, u2);
            let v3 = _mm512_permutex2var_pd(u1, pairs_hi, u3);
            let v4 = _mm512_permutex2var_pd(u4, pairs_lo, u6);
            let v5 = _mm512_permutex2var_pd(u5, pairs_lo, u7);
            let v6 = _mm512_permutex2var_pd(u4, pairs_hi, u6);
            let v7 = _mm512_permutex2var_pd(u5, pairs_hi, u7);
            let s = [
                _mm512_permutex2var_pd(v0, quads_lo, v4),
                _mm512_permutex2var_pd(v1, quads_lo, v5),
                _mm512_permutex2var_pd(v2, quads_lo, v6),
                _mm512_permutex2var_pd(v3, quads_lo, v7),
                _mm512_permutex2var_pd(v0, quads_hi, v4),
                _mm512_permutex2var_pd(v1, quads_hi, v5),
                _mm512_permutex2var_pd(v2, quads_hi, v6),
                _mm512_permutex2var_pd(v3, quads_hi, v7),
            ];
            for (q, sq) in s.iter().enumerate().take(wi) {
                // On the diagonal tile only the strict upper part is the mirror; its lower
                // part was stored above.
                let m = if i0 == j0 { mj & lanes(q) } else { mj };
                _mm512_mask_storeu_pd(pp.wrapping_add(j0 + (i0 + q) * ld), m, *sq);
            }
        }
    }
}
