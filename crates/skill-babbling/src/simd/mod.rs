//! The crate's only place for `unsafe` and architecture-specific code: functions compiled for
//! AVX-512, AVX2 or AVX (`#[target_feature]`), `std::arch` intrinsics and inline assembly, the
//! pointer arithmetic of the AVX-512 kernels, and the run-time checks of the CPU
//! (`is_x86_feature_detected!`) that choose a path. The crate root denies `unsafe_code`
//! everywhere else, so that the code whose soundness needs a reviewer's proof stays in one
//! place.
//!
//! It exists for speed, measured by the benches (`benches/episode.rs`, `rls_flops.rs`,
//! `bin_picking.rs`) and recorded at each kernel: for instance the nearest-prototype search
//! compiled with AVX-512 takes 0.41-0.49 of the baseline (SSE2) build's time, and the Gram
//! products in AVX-512 intrinsics about 2 % of a 10-joint episode against 9 % for the portable
//! loop compiled with AVX-512. The CPU is only known at run time, so every function offered to
//! the rest of the crate is safe: it checks what its unsafe code relies on (the CPU's
//! features, slice lengths), then runs the widest path the CPU has. The portable algorithms
//! stay with their callers; where a vector path is a portable loop compiled for wider
//! registers, the `#[target_feature]` function here calls that `#[inline(always)]` loop, which
//! is then compiled inside it (a closure would not inherit the target features, which is why
//! some kernels are macros). Where a caller documents that its paths give the same bits, its
//! tests compare them.
//!
//! The next planned step is a portable SIMD abstraction such as `pulp`, dispatching to
//! AVX-512, AVX2 with FMA and NEON, so that each kernel is written once rather than in x86-64
//! intrinsics beside a portable loop.

pub(crate) mod elm;
pub(crate) mod nearest;
#[cfg(feature = "bin-picking")]
pub(crate) mod trig;

/// Clears the upper halves of the vector registers after faer's wide kernels.
///
/// Measured on this project's AVX-512 machine: after an RLS update, ordinary (SSE-encoded)
/// code such as a bin-picking rollout ran 10-17× slower (22 µs → 360-390 µs) until some AVX
/// code happened to clear the state, because every SSE instruction then pays the AVX–SSE
/// transition penalty. One `vzeroupper` here costs nothing measurable.
pub(crate) fn clear_upper_simd_state() {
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

/// Whether the CPU has AVX-512F, for tests whose expected bits depend on it.
#[cfg(all(test, target_arch = "x86_64"))]
pub(crate) fn has_avx512f() -> bool {
    std::arch::is_x86_feature_detected!("avx512f")
}

/// Whether the CPU has AVX-512F: never off x86-64.
#[cfg(all(test, not(target_arch = "x86_64")))]
pub(crate) fn has_avx512f() -> bool {
    false
}
