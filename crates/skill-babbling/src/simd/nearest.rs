//! The nearest-prototype search of [`Prototypes`](crate::core::Prototypes) in 2-D and 3-D
//! ([`nearest_squared`](crate::core::workspace::nearest_squared)) compiled with AVX-512.

use crate::core::workspace;

/// The smallest squared distance from `x` to the `centres` (infinite when there are none): the
/// portable loop, compiled with AVX-512 where the CPU has it.
pub(crate) fn nearest_squared<const D: usize>(centres: &[[f64; D]], x: &[f64; D]) -> f64 {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F, checked just above.
        return unsafe { nearest_squared_avx512(centres, x) };
    }
    workspace::nearest_squared(centres, x)
}

/// [`workspace::nearest_squared`] compiled with AVX-512: 8 prototypes' distances per vector.
/// Paired runs, 10 searches among 123 prototypes: 0.41-0.42 of the time of the baseline (SSE2)
/// build in 2-D, 0.46-0.49 in 3-D.
#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn nearest_squared_avx512<const D: usize>(centres: &[[f64; D]], x: &[f64; D]) -> f64 {
    workspace::nearest_squared(centres, x)
}
