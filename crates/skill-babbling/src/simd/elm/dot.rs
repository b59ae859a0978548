//! [`all_finite`] and [`gram`] with AVX-512, and `gram`'s portable loop compiled with AVX2.

use crate::learners::elm::kernels::dot::all_finite_lanes;
use crate::learners::elm::kernels::gram::gram_loop;
#[cfg(target_arch = "x86_64")]
use crate::learners::elm::kernels::gram::{block_columns, finish_block, gram_by};

/// [`all_finite`](crate::learners::elm::kernels::dot::all_finite): AVX-512 where the CPU has
/// it, the portable loop elsewhere.
pub(crate) fn all_finite(v: &[f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F, checked just above.
        return unsafe { all_finite_avx512(v) };
    }
    all_finite_lanes(v)
}

/// [`all_finite`] with AVX-512: `x − x` is 0 for a finite `x` and NaN otherwise, and NaN
/// stays in a sum, so one subtraction and one addition per vector, on 4 sums. (The portable
/// loop, compiled with AVX-512, spent about 0.7 µs of a 10-joint episode shuffling.)
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn all_finite_avx512(v: &[f64]) -> bool {
    use std::arch::x86_64::*;
    let (chunks, tail) = v.as_chunks::<32>();
    let mut acc = [_mm512_setzero_pd(); 4];
    for c in chunks {
        for (q, a) in acc.iter_mut().enumerate() {
            // SAFETY: `c` holds 32 values, so 8 from 8 · q < 32.
            let x = unsafe { _mm512_loadu_pd(c.as_ptr().add(8 * q)) };
            *a = _mm512_add_pd(*a, _mm512_sub_pd(x, x));
        }
    }
    let sum = _mm512_add_pd(_mm512_add_pd(acc[0], acc[1]), _mm512_add_pd(acc[2], acc[3]));
    // Unordered "not equal": true where a lane is NaN.
    _mm512_cmp_pd_mask::<_CMP_NEQ_UQ>(sum, _mm512_setzero_pd()) == 0
        && tail.iter().all(|x| x.is_finite())
}

/// [`gram`](crate::learners::elm::kernels::gram::gram): AVX-512 intrinsics where the CPU has
/// them, the portable loop compiled with AVX2 or without.
pub(crate) fn gram(
    u: &[f64],
    hm: &[f64],
    n: usize,
    ri: usize,
    rk: usize,
    upper: bool,
    g: &mut [f64],
) {
    assert!(u.len() == n * ri && hm.len() == n * rk && g.len() == ri * rk);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { gram_avx512(u, hm, n, ri, rk, upper, g) };
        }
        if std::arch::is_x86_feature_detected!("avx2") {
            // SAFETY: the CPU supports AVX2, checked just above.
            return unsafe { gram_avx2(u, hm, n, ri, rk, upper, g) };
        }
    }
    gram_loop(u, hm, n, ri, rk, upper, g)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn gram_avx512(u: &[f64], hm: &[f64], n: usize, ri: usize, rk: usize, upper: bool, g: &mut [f64]) {
    // SAFETY: the CPU has AVX-512F (see `gram`), and every block's columns exist (`gram`
    // asserted the lengths, and `block_columns` takes them as slices of n values).
    unsafe { gram_by!(gram_block, u, hm, n, ri, rk, upper, g) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gram_avx2(u: &[f64], hm: &[f64], n: usize, ri: usize, rk: usize, upper: bool, g: &mut [f64]) {
    gram_loop(u, hm, n, ri, rk, upper, g)
}

/// See [`gram_avx512`]: `sums[a][b] = dot(u_{i0+a}, h_{k0+b})` for `a < I`, `b < K`, each
/// lane's sum a multiplication and an addition per step as in
/// [`dot`](crate::learners::elm::kernels::dot::dot).
///
/// # Safety
///
/// AVX-512F; `u` and `hm` hold columns `i0..i0 + I` and `k0..k0 + K` of `n` values.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
unsafe fn gram_block<const I: usize, const K: usize>(
    u: &[f64],
    hm: &[f64],
    n: usize,
    i0: usize,
    k0: usize,
    sums: &mut [[f64; 4]; 4],
) {
    use std::arch::x86_64::*;
    let (xs, ys) = block_columns::<I, K>(u, hm, n, i0, k0);
    let body = n - n % 8;
    let mut acc = [[_mm512_setzero_pd(); K]; I];
    // SAFETY: every load reads 8 values below `body ≤ n` of a column of n values.
    unsafe {
        let mut t = 0;
        while t < body {
            let mut y = [_mm512_setzero_pd(); K];
            for b in 0..K {
                y[b] = _mm512_loadu_pd(ys[b].as_ptr().add(t));
            }
            for a in 0..I {
                let x = _mm512_loadu_pd(xs[a].as_ptr().add(t));
                for b in 0..K {
                    acc[a][b] = _mm512_add_pd(acc[a][b], _mm512_mul_pd(x, y[b]));
                }
            }
            t += 8;
        }
    }
    let mut lanes = [[[0.0; 8]; K]; I];
    for a in 0..I {
        for b in 0..K {
            // SAFETY: `lanes[a][b]` holds 8 values.
            unsafe { _mm512_storeu_pd(lanes[a][b].as_mut_ptr(), acc[a][b]) };
        }
    }
    finish_block(&xs, &ys, body, &lanes, sums);
}
