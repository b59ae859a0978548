//! The ELM's numeric kernels: a dot product, the sigmoid of the hidden layer (with its
//! exponential), and the clearing of the vector registers' upper halves after faer's kernels.
//!
//! All of the learner's `unsafe` code is here: calls of functions compiled for AVX-512, AVX2 or
//! AVX, each behind a run-time check that the CPU has the feature.

/// Dot product with four independent sums: a single running sum is bound by the latency of
/// the additions (about 4× slower at H = 250).
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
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
pub(super) fn sigmoid_in_place(a: &mut [f64]) {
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

/// Clears the upper halves of the vector registers after faer's wide kernels.
///
/// Measured on this project's AVX-512 machine: after an RLS update, ordinary (SSE-encoded)
/// code such as a bin-picking rollout ran 10-17× slower (22 µs → 360-390 µs) until some AVX
/// code happened to clear the state, because every SSE instruction then pays the AVX–SSE
/// transition penalty. One `vzeroupper` here costs nothing measurable.
pub(super) fn clear_upper_simd_state() {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx") {
        // SAFETY: the CPU supports AVX (checked just above).
        unsafe { zero_upper() }
    }
}

/// `vzeroupper`.
///
/// # Safety
///
/// The CPU must support AVX.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx")]
unsafe fn zero_upper() {
    // The intrinsic is safe inside an AVX function on newer compilers, unsafe on older ones.
    // SAFETY: this function is compiled with AVX enabled and only called where the CPU has it
    // (see `clear_upper_simd_state`); `vzeroupper` touches no memory.
    #[allow(unused_unsafe)]
    unsafe {
        std::arch::x86_64::_mm256_zeroupper()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
