//! The vector paths of the ELM's kernels ([`crate::learners::elm::kernels`]), one file per
//! topic as there. Each function here is safe: it checks the lengths that its kernel's pointer
//! arithmetic relies on and the CPU, then runs the AVX-512 kernel, the portable loop compiled
//! for AVX2 (with FMA where the loop has multiply-adds), or the portable code.

mod dot;
mod downdate;
mod hidden;
mod products;

pub(crate) use dot::{all_finite, gram};
pub(crate) use downdate::symmetric_downdate;
pub(crate) use hidden::hidden_layer;
#[cfg(test)]
pub(crate) use products::rows_times_avx2_fma;
pub(crate) use products::{rows_times, strided_times};

/// The first `n` (≤ 8) lanes.
#[cfg(target_arch = "x86_64")]
#[inline]
fn lanes(n: usize) -> std::arch::x86_64::__mmask8 {
    if n >= 8 {
        0xFF
    } else {
        ((1u16 << n) - 1) as std::arch::x86_64::__mmask8
    }
}

/// `Σ aᵢ · bᵢ`, or `None` if it does not fit in a `usize`: the lengths the safe functions check
/// before running a kernel on raw pointers (a product that wrapped around could pass for the
/// length of a short slice).
fn span(terms: &[(usize, usize)]) -> Option<usize> {
    terms
        .iter()
        .try_fold(0usize, |sum, &(a, b)| sum.checked_add(a.checked_mul(b)?))
}
