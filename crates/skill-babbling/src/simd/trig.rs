//! The bin-picking arm's sines and cosines ([`crate::tasks::bin_picking::trig`]): the portable
//! lanes compiled with AVX-512, or AVX2 and FMA, where the CPU has them.

use crate::tasks::bin_picking::trig::{LANES, sin_cos_loop};

/// `(sin xₗ, cos xₗ)` for every lane of `x` (all within the reduced range), into `s` and `c`,
/// on the widest vectors the CPU has: only the vector width changes, so every CPU gives the same
/// bits.
pub(crate) fn sin_cos(x: &[f64; LANES], s: &mut [f64; LANES], c: &mut [f64; LANES]) {
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f") {
            // SAFETY: the CPU supports AVX-512F, checked just above.
            return unsafe { sin_cos_avx512(x, s, c) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { sin_cos_avx2(x, s, c) };
        }
    }
    sin_cos_loop(x, s, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn sin_cos_avx512(x: &[f64; LANES], s: &mut [f64; LANES], c: &mut [f64; LANES]) {
    sin_cos_loop(x, s, c)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn sin_cos_avx2(x: &[f64; LANES], s: &mut [f64; LANES], c: &mut [f64; LANES]) {
    sin_cos_loop(x, s, c)
}
