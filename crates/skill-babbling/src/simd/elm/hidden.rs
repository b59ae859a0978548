//! The hidden layer in AVX-512 intrinsics, and its portable loop compiled with AVX2 and FMA.

use crate::learners::elm::kernels::hidden::hidden_loop;
#[cfg(target_arch = "x86_64")]
use crate::learners::elm::kernels::hidden::{
    EXP_INV_FACT, EXP_LN2_HI, EXP_LN2_LO, EXP_SHIFT, EXP_TABLE,
};

/// [`hidden_layer`](crate::learners::elm::kernels::hidden::hidden_layer) on the widest vectors
/// the CPU has; every path gives the portable loop's bits.
pub(crate) fn hidden_layer(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { hidden_avx512(out, bias, w, x) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { hidden_avx2(out, bias, w, x) };
        }
    }
    hidden_loop(out, bias, w, x)
}

/// [`hidden_loop`] in AVX-512 intrinsics, operation for operation (the same bits), with two
/// changes the compiler does not make: the weighted sum stays in registers instead of passing
/// over `out` once per input, and the table of `2^(j/32)` lives in four registers, read by
/// two-register permutes instead of a gather (gathers are slow on this project's machine).
/// (Four vectors per step, their sigmoids interleaved, ran faster in a loop of hidden layers
/// alone but slower in the episode: 10th percentiles of 10 alternating runs, 74.9 against
/// 73.4 µs, and a single layer took 1.4× as long.)
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn hidden_avx512(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
    use std::arch::x86_64::*;
    let h = out.len();
    assert!(bias.len() == h && w.len() == h * x.len());
    let table: [f64; 32] = std::array::from_fn(|j| f64::from_bits(EXP_TABLE[j]));
    // SAFETY (whole block): loads and stores are masked to indices < h of `out`, `bias` and
    // each input's column of `w` (asserted above); disabled lanes touch no memory, and
    // their addresses are formed with `wrapping_add`. `table` holds 32 values.
    unsafe {
        let tp = table.as_ptr();
        let (t0, t1, t2, t3) = (
            _mm512_loadu_pd(tp),
            _mm512_loadu_pd(tp.add(8)),
            _mm512_loadu_pd(tp.add(16)),
            _mm512_loadu_pd(tp.add(24)),
        );
        let lo = _mm512_set1_pd(-700.0);
        let hi = _mm512_set1_pd(700.0);
        let shift = _mm512_set1_pd(EXP_SHIFT);
        let log2e32 = _mm512_set1_pd(32.0 * std::f64::consts::LOG2_E);
        let ln2_hi = _mm512_set1_pd(EXP_LN2_HI);
        let ln2_lo = _mm512_set1_pd(EXP_LN2_LO);
        let one = _mm512_set1_pd(1.0);
        let sign = _mm512_castpd_si512(_mm512_set1_pd(-0.0));
        // (A loop, not `from_fn`: a closure does not inherit this function's target features.)
        let mut fact = [_mm512_setzero_pd(); 7];
        for (f, c) in fact.iter_mut().zip(EXP_INV_FACT) {
            *f = _mm512_set1_pd(c);
        }
        let mut i = 0;
        while i < h {
            let m = if h - i >= 8 {
                0xFF
            } else {
                ((1u16 << (h - i)) - 1) as __mmask8
            };
            let mut a = _mm512_maskz_loadu_pd(m, bias.as_ptr().wrapping_add(i));
            for (col, &xi) in w.chunks_exact(h.max(1)).zip(x) {
                let wk = _mm512_maskz_loadu_pd(m, col.as_ptr().wrapping_add(i));
                a = _mm512_add_pd(a, _mm512_mul_pd(wk, _mm512_set1_pd(xi)));
            }
            // exp_bounded(clamp(−a)), as written there; max/min return their second operand
            // when either is NaN, as `clamp` keeps NaN.
            let v = _mm512_min_pd(
                hi,
                _mm512_max_pd(
                    lo,
                    _mm512_castsi512_pd(_mm512_xor_si512(_mm512_castpd_si512(a), sign)),
                ),
            );
            let t = _mm512_fmadd_pd(v, log2e32, shift);
            let n = _mm512_sub_pd(t, shift);
            let r = _mm512_fnmadd_pd(n, ln2_lo, _mm512_fnmadd_pd(n, ln2_hi, v));
            let mut p = fact[6];
            for c in fact[..6].iter().rev() {
                p = _mm512_fmadd_pd(p, r, *c);
            }
            let bits = _mm512_castpd_si512(t);
            let j = _mm512_and_si512(bits, _mm512_set1_epi64(31));
            let low = _mm512_permutex2var_pd(t0, j, t1);
            let high = _mm512_permutex2var_pd(t2, j, t3);
            let upper = _mm512_test_epi64_mask(j, _mm512_set1_epi64(16));
            let fraction = _mm512_mask_blend_pd(upper, low, high);
            let q = _mm512_add_epi64(_mm512_srli_epi64::<5>(bits), _mm512_set1_epi64(1023));
            let scale = _mm512_castsi512_pd(_mm512_slli_epi64::<52>(q));
            let e = _mm512_mul_pd(_mm512_mul_pd(p, fraction), scale);
            let sig = _mm512_div_pd(one, _mm512_add_pd(one, e));
            _mm512_mask_storeu_pd(out.as_mut_ptr().wrapping_add(i), m, sig);
            i += 8;
        }
    }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn hidden_avx2(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
    hidden_loop(out, bias, w, x)
}
