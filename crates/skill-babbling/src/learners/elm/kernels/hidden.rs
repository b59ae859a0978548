//! The hidden layer: the weighted sum of the inputs and the sigmoid, with its exponential.

/// The hidden layer `out = σ(b + Σ_m w_m x_m)`, with `w` the column-major `len(out) ×
/// len(x)` input weights and `σ(a) = 1 / (1 + e^{−a})`.
///
/// The weighted sum runs in the order written (`b`, then one multiplication and one addition
/// per input); it moved here from a plain loop, compiled without AVX, which took about 4 % of
/// a 10-joint episode. The sigmoid is hand-written because the sigmoids were 40 % of an
/// episode with the C library's `exp` (one call per neuron, never vectorised); this loop
/// vectorises and computes the same function to within a few ulp. On x86-64 it runs with
/// AVX-512, or AVX2 with FMA, where the CPU has them: only the vector width changes (the
/// exponential's fused multiply-adds are `f64::mul_add`, exact on every CPU), so every CPU
/// gives the same bits. NaN stays NaN.
pub(crate) fn hidden_layer(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
    crate::simd::elm::hidden_layer(out, bias, w, x)
}

/// [`hidden_layer`] in portable code, also compiled inside [`crate::simd::elm`]'s AVX2 and FMA
/// function; its AVX-512 kernel follows it operation for operation.
#[inline(always)]
pub(crate) fn hidden_loop(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
    let h = out.len();
    assert!(bias.len() == h && w.len() == h * x.len());
    out.copy_from_slice(bias);
    for (col, xi) in w.chunks_exact(h.max(1)).zip(x) {
        out.iter_mut().zip(col).for_each(|(o, wk)| *o += wk * xi);
    }
    sigmoid_loop(out);
}

/// `σ(a) = 1 / (1 + e^{−a})` in place ([`hidden_layer`] without inputs), for tests.
#[cfg(test)]
fn sigmoid_in_place(a: &mut [f64]) {
    let bias = a.to_vec();
    hidden_layer(a, &bias, &[], &[]);
}

#[inline(always)]
fn sigmoid_loop(a: &mut [f64]) {
    for v in a.iter_mut() {
        // e^{±700} stays finite, and σ is then 0 or 1 to double precision anyway.
        *v = 1.0 / (1.0 + exp_bounded((-*v).clamp(-700.0, 700.0)));
    }
}

/// `e^x` for |x| ≤ 700: `2^q · 2^(j/32) · e^r` with `n = 32 q + j = round(32 x / ln 2)`,
/// `|r| ≤ ln 2 / 64`, `2^(j/32)` from a table of 32 correctly rounded values, `e^r` by its
/// Taylor series to degree 6 (truncation below 4·10^-18) and `2^q` built in the exponent bits.
///
/// The table replaced a degree-13 series on `|r| ≤ ln 2 / 2` (the same error bound, a few
/// ulp): measured on this project's AVX-512 machine, 2500 sigmoids took 2.8 µs against 3.8-4.0
/// µs (medians of 201), and an episode computes about 5000 of them. Its range reduction and
/// series are fused multiply-adds (one rounding each instead of two, and half the
/// instructions): an ELM prediction (H = 250, 10 outputs) 0.61 µs instead of 0.69 µs. The
/// division of `1 / (1 + e^{−a})` stays: a linear estimate with four Newton steps on
/// `(1, 2]` (`σ` from `e^{−|a|}`) was no faster (0.64 µs) and less accurate.
#[inline(always)]
fn exp_bounded(x: f64) -> f64 {
    let t = x.mul_add(32.0 * std::f64::consts::LOG2_E, EXP_SHIFT);
    let n = t - EXP_SHIFT;
    let r = (-n).mul_add(EXP_LN2_LO, (-n).mul_add(EXP_LN2_HI, x));
    let mut p = EXP_INV_FACT[6];
    for c in EXP_INV_FACT[..6].iter().rev() {
        p = p.mul_add(r, *c);
    }
    // The low bits of t's pattern are n (two's complement): its low 5 bits are j, and the
    // next 12 give q, so that q + 1023 is the biased exponent of 2^q.
    let bits = t.to_bits();
    let fraction = f64::from_bits(EXP_TABLE[(bits & 31) as usize]);
    let scale = f64::from_bits((bits >> 5).wrapping_add(1023) << 52);
    p * fraction * scale
}

/// [`exp_bounded`]'s shift: adding 1.5·2^52 rounds to an integer held in the low mantissa
/// bits.
pub(crate) const EXP_SHIFT: f64 = 6_755_399_441_055_744.0;
/// ln 2 / 32 split so that n · LN2_HI is exact for |n| < 2^21 (as in fdlibm); the division by
/// 32 is exact.
pub(crate) const EXP_LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000) / 32.0;
/// The low part of ln 2 / 32.
pub(crate) const EXP_LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76) / 32.0;
/// 2^(j/32), j = 0..32, correctly rounded.
pub(crate) const EXP_TABLE: [u64; 32] = [
    0x3FF0000000000000,
    0x3FF059B0D3158574,
    0x3FF0B5586CF9890F,
    0x3FF11301D0125B51,
    0x3FF172B83C7D517B,
    0x3FF1D4873168B9AA,
    0x3FF2387A6E756238,
    0x3FF29E9DF51FDEE1,
    0x3FF306FE0A31B715,
    0x3FF371A7373AA9CB,
    0x3FF3DEA64C123422,
    0x3FF44E086061892D,
    0x3FF4BFDAD5362A27,
    0x3FF5342B569D4F82,
    0x3FF5AB07DD485429,
    0x3FF6247EB03A5585,
    0x3FF6A09E667F3BCD,
    0x3FF71F75E8EC5F74,
    0x3FF7A11473EB0187,
    0x3FF82589994CCE13,
    0x3FF8ACE5422AA0DB,
    0x3FF93737B0CDC5E5,
    0x3FF9C49182A3F090,
    0x3FFA5503B23E255D,
    0x3FFAE89F995AD3AD,
    0x3FFB7F76F2FB5E47,
    0x3FFC199BDD85529C,
    0x3FFCB720DCEF9069,
    0x3FFD5818DCFBA487,
    0x3FFDFC97337B9B5F,
    0x3FFEA4AFA2A490DA,
    0x3FFF50765B6E4540,
];
/// 1 / k!, k = 0..=6: the Taylor coefficients of `e^r`.
pub(crate) const EXP_INV_FACT: [f64; 7] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
];

#[cfg(test)]
mod tests {
    use super::*;

    /// The hidden layer's vector kernels give the portable loop's bits, with partial vectors
    /// and with several inputs.
    #[test]
    fn hidden_layer_kernels_equal_the_loop() {
        let mut seed = 5u64;
        let mut next = move || {
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            ((seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0) * 30.0
        };
        // Sizes below, at and past 4 vectors (the kernel's step), and more than 16 inputs.
        for (h, m) in [
            (1, 1),
            (7, 2),
            (8, 0),
            (13, 3),
            (32, 2),
            (41, 1),
            (250, 2),
            (250, 7),
            (40, 18),
        ] {
            let bias: Vec<f64> = (0..h).map(|_| next()).collect();
            let w: Vec<f64> = (0..h * m).map(|_| next() / 10.0).collect();
            let x: Vec<f64> = (0..m).map(|_| next() / 10.0).collect();
            let mut want = vec![f64::NAN; h];
            hidden_loop(&mut want, &bias, &w, &x);
            let mut got = vec![f64::NAN; h];
            hidden_layer(&mut got, &bias, &w, &x);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            assert_eq!(bits(&got), bits(&want), "h = {h}, {m} inputs");
        }
    }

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
