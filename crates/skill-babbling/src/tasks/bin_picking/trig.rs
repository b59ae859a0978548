//! Sines and cosines of a posture's joint angles, eight lanes at a time.
//!
//! Hand-written because the C library's `sincos` (one call per angle, never vectorised) was
//! the largest single part of bin picking's forward kinematics: 11 % of a bin-picking episode
//! (`perf`, 130 postures × 7 joints per rollout). Here the seven angles of a posture take one
//! AVX-512 vector (or two AVX2 ones): a range reduction by π/2 in two fused multiply-adds, then
//! fdlibm's polynomials of `sin` and `cos` on [−π/4, π/4] (the public-domain kernels
//! `__kernel_sin` and `__kernel_cos`, whose error is below one ulp), and the quadrant's swap
//! and signs as bit operations. Every path runs the same operations (`f64::mul_add` is exact
//! everywhere), so every CPU gives the same bits; they differ from the C library's in the last
//! bit for some angles (a test bounds the difference by 1 ulp over a million angles).

/// Lanes of one call: a posture's seven angles and one unused lane.
pub(crate) const LANES: usize = 8;

/// Largest |x| reduced here; beyond it (or for a NaN lane) the whole call goes to the C
/// library, since the two-part π/2 loses digits for large multiples. Joint angles stay within
/// ±π.
const REDUCED_UP_TO: f64 = 1e5;

/// `1.5 · 2^52`: adding it rounds to an integer held in the low mantissa bits.
const SHIFT: f64 = 6_755_399_441_055_744.0;
/// π/2 rounded to f64, and the rest `π/2 − PIO2_HI` rounded.
const PIO2_HI: f64 = std::f64::consts::FRAC_PI_2;
const PIO2_LO: f64 = 6.123_233_995_736_766e-17;

/// fdlibm `__kernel_sin`: `sin r ≈ r + r³ (S1 + r² (S2 + …))` for |r| ≤ π/4 (its bit patterns).
const S: [f64; 6] = [
    f64::from_bits(0xBFC5_5555_5555_5549),
    f64::from_bits(0x3F81_1111_1110_F8A6),
    f64::from_bits(0xBF2A_01A0_19C1_61D5),
    f64::from_bits(0x3EC7_1DE3_57B1_FE7D),
    f64::from_bits(0xBE5A_E5E6_8A2B_9CEB),
    f64::from_bits(0x3DE5_D93A_5ACF_D57C),
];
/// fdlibm `__kernel_cos`: `cos r ≈ 1 − r²/2 + r⁴ (C1 + r² (C2 + …))` for |r| ≤ π/4.
const C: [f64; 6] = [
    f64::from_bits(0x3FA5_5555_5555_554C),
    f64::from_bits(0xBF56_C16C_16C1_5177),
    f64::from_bits(0x3EFA_01A0_19CB_1590),
    f64::from_bits(0xBE92_7E4F_809C_52AD),
    f64::from_bits(0x3E21_EE9E_BDB4_B1C4),
    f64::from_bits(0xBDA8_FAE9_BE88_38D4),
];

/// `(sin x, cos x)` for |x| ≤ [`REDUCED_UP_TO`], without branches so that lanes vectorise.
#[inline(always)]
fn sin_cos_reduced(x: f64) -> (f64, f64) {
    let t = x.mul_add(std::f64::consts::FRAC_2_PI, SHIFT);
    let n = t - SHIFT;
    // The low bits of t's pattern are n in two's complement: n mod 4 is the quadrant.
    let q = t.to_bits();
    let r = (-n).mul_add(PIO2_LO, (-n).mul_add(PIO2_HI, x));
    let z = r * r;
    let s = {
        let p = z.mul_add(
            z.mul_add(z.mul_add(z.mul_add(S[5], S[4]), S[3]), S[2]),
            S[1],
        );
        (z * r).mul_add(z.mul_add(p, S[0]), r)
    };
    let c = {
        let w = z * z;
        let p = z * z.mul_add(z.mul_add(C[2], C[1]), C[0])
            + w * w * z.mul_add(z.mul_add(C[5], C[4]), C[3]);
        let hz = 0.5 * z;
        let one_minus = 1.0 - hz;
        one_minus + (((1.0 - one_minus) - hz) + z * p)
    };
    // Quadrants 1 and 3 swap the two; sin is negated in quadrants 2 and 3, cos in 1 and 2.
    let swap = (q & 1).wrapping_neg();
    let (sb, cb) = (s.to_bits(), c.to_bits());
    let sin_bits = (sb & !swap) | (cb & swap);
    let cos_bits = (cb & !swap) | (sb & swap);
    let sin_sign = (q & 2) << 62;
    let cos_sign = (q.wrapping_add(1) & 2) << 62;
    (
        f64::from_bits(sin_bits ^ sin_sign),
        f64::from_bits(cos_bits ^ cos_sign),
    )
}

/// [`sin_cos_reduced`] on every lane; [`crate::simd::trig`] compiles it for wider vectors too.
#[inline(always)]
pub(crate) fn sin_cos_loop(x: &[f64; LANES], s: &mut [f64; LANES], c: &mut [f64; LANES]) {
    for l in 0..LANES {
        (s[l], c[l]) = sin_cos_reduced(x[l]);
    }
}

/// `(sin xₗ, cos xₗ)` for every lane of `x`, into `s` and `c`.
pub(super) fn sin_cos(x: &[f64; LANES], s: &mut [f64; LANES], c: &mut [f64; LANES]) {
    if !x.iter().all(|v| v.abs() <= REDUCED_UP_TO) {
        for l in 0..LANES {
            (s[l], c[l]) = x[l].sin_cos();
        }
        return;
    }
    crate::simd::trig::sin_cos(x, s, c)
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::core::BabbleRng;
    use rand::{RngExt, SeedableRng};

    /// Distance in units in the last place (of the larger magnitude).
    fn ulps(a: f64, b: f64) -> f64 {
        let scale = a.abs().max(b.abs()).max(f64::MIN_POSITIVE);
        (a - b).abs() / (scale * f64::EPSILON)
    }

    /// Within 1 ulp of the C library on a million angles in [−4, 4], at multiples of π/2 and
    /// their neighbours, and at ±0; the vector and portable paths agree bit for bit; large or
    /// non-finite angles go to the C library.
    #[test]
    fn sin_cos_is_within_one_ulp_of_the_c_library() {
        let mut rng = BabbleRng::seed_from_u64(7);
        let mut angles: Vec<f64> = (0..1_000_000)
            .map(|_| rng.random_range(-4.0..4.0))
            .collect();
        for k in -6..=6 {
            let m = k as f64 * std::f64::consts::FRAC_PI_2;
            angles.extend([m, m.next_up(), m.next_down(), m + 1e-9, m - 1e-12]);
        }
        angles.extend([0.0, -0.0, 1e-300, -1e-300, 3.0, -3.0]);
        let mut worst = 0.0_f64;
        for chunk in angles.chunks(LANES) {
            let mut x = [0.5; LANES];
            x[..chunk.len()].copy_from_slice(chunk);
            let (mut s, mut c) = ([0.0; LANES], [0.0; LANES]);
            sin_cos(&x, &mut s, &mut c);
            let (mut sp, mut cp) = ([0.0; LANES], [0.0; LANES]);
            sin_cos_loop(&x, &mut sp, &mut cp);
            for l in 0..LANES {
                assert_eq!(s[l].to_bits(), sp[l].to_bits(), "sin({}) paths", x[l]);
                assert_eq!(c[l].to_bits(), cp[l].to_bits(), "cos({}) paths", x[l]);
                let (ws, wc) = x[l].sin_cos();
                let (err_s, err_c) = (ulps(s[l], ws), ulps(c[l], wc));
                worst = worst.max(err_s).max(err_c);
                assert!(
                    err_s <= 1.0,
                    "sin({:e}) = {:e}, C library {:e}",
                    x[l],
                    s[l],
                    ws
                );
                assert!(
                    err_c <= 1.0,
                    "cos({:e}) = {:e}, C library {:e}",
                    x[l],
                    c[l],
                    wc
                );
            }
        }
        eprintln!("largest difference from the C library: {worst} ulp");
        let mut x = [0.25; LANES];
        for big in [1e6, -3e7, f64::INFINITY, f64::NAN] {
            x[3] = big;
            let (mut s, mut c) = ([0.0; LANES], [0.0; LANES]);
            sin_cos(&x, &mut s, &mut c);
            let (ws, wc) = big.sin_cos();
            assert!(s[3].to_bits() == ws.to_bits() && c[3].to_bits() == wc.to_bits());
            assert_eq!(s[0].to_bits(), 0.25f64.sin().to_bits());
        }
    }
}
