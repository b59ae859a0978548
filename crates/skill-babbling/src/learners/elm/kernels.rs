//! The ELM's numeric kernels: dot products (one pair of vectors, or many pairs at once), the
//! hidden layer (weighted sum and sigmoid, with its exponential), the matrix `P` with
//! cache-line-aligned columns and the two passes of the batch RLS update over it (`U = α P X`
//! and the symmetric rank-R downdate of `P`), and the clearing of the vector registers' upper
//! halves after wide kernels.
//!
//! All of the learner's `unsafe` code is here: calls of functions compiled for AVX-512, AVX2 or
//! AVX, each behind a run-time check that the CPU has the feature, and the AVX-512 kernels'
//! pointer arithmetic.

use faer::linalg::matmul::matmul;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::{Accum, MatMut, MatRef, Par};

/// Partial sums of [`dot`]: as many as an AVX-512 vector has lanes, so that [`gram`]
/// needs one multiplication and one addition per pair and 8 values (four sums took twice the
/// instructions with AVX-512; the predictions' read-out was about 5 % of a 10-joint episode).
const SUMS: usize = 8;

/// Dot product with eight independent sums: a single running sum is bound by the latency of
/// the additions (about 4× slower at H = 250).
#[inline]
pub(super) fn dot(a: &[f64], b: &[f64]) -> f64 {
    let mut acc = [0.0; SUMS];
    let (ca, cb) = (a.chunks_exact(SUMS), b.chunks_exact(SUMS));
    let tail: f64 = ca
        .remainder()
        .iter()
        .zip(cb.remainder())
        .map(|(x, y)| x * y)
        .sum();
    for (x, y) in ca.zip(cb) {
        for i in 0..SUMS {
            acc[i] += x[i] * y[i];
        }
    }
    combine(&acc) + tail
}

/// `((a0 + a1) + (a2 + a3)) + ((a4 + a5) + (a6 + a7))`: the partial sums of [`dot`] added
/// pairwise.
#[inline(always)]
fn combine(a: &[f64; SUMS]) -> f64 {
    ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
}

/// Whether every value is finite, without stopping at the first that is not: the
/// short-circuiting `iter().all(f64::is_finite)` compiles to a scalar loop with a branch per
/// value, which took about 1.8 µs of a 10-joint episode (2500 read-out weights, checked after
/// every update; 19 250 in bin picking), this loop runs on whole vectors, with AVX-512 where
/// the CPU has it.
pub(super) fn all_finite(v: &[f64]) -> bool {
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F, checked just above.
        return unsafe { all_finite_avx512(v) };
    }
    all_finite_lanes(v)
}

/// [`all_finite`] with AVX-512: `x − x` is 0 for a finite `x` and NaN otherwise, and NaN
/// stays in a sum, so one subtraction and one addition per vector, on 4 sums. (The portable
/// loop below, compiled with AVX-512, spent about 0.7 µs of a 10-joint episode shuffling.)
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

/// [`all_finite`]'s portable loop: a flag per lane.
#[inline(always)]
fn all_finite_lanes(v: &[f64]) -> bool {
    let (chunks, tail) = v.as_chunks::<8>();
    let mut bad = [false; 8];
    for c in chunks {
        for (b, x) in bad.iter_mut().zip(c) {
            *b |= !x.is_finite();
        }
    }
    !bad.contains(&true) && tail.iter().all(|x| x.is_finite())
}

/// `g[i + k · ri] = dot(u_i, h_k)` for `i < ri`, `k < rk` (with `upper`, only `i ≤ k`), with
/// `u_i` and `h_k` the columns of the column-major `n × ri` and `n × rk` matrices `u` and `hm`:
/// the batch RLS update's `G = Uᵀ H` (its upper triangle) and the deferred downdate's
/// `Yᵀ H`, each entry with the bits of [`dot`] (entries left out are left as they are).
///
/// The pairs are summed by blocks of up to 4 × 4, their sums interleaved: one [`dot`] waits
/// on its additions' latency, and one load per column per pair (mostly across cache lines
/// since columns of H = 250 values start anywhere) took about 2.4 µs of a 10-joint episode.
pub(super) fn gram(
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

/// Calls `kernel::<BI, BK>(args…)` for the block size `(bi, bk)`, each at most 4.
macro_rules! gram_block_sized {
    ($kernel:ident, $bi:expr, $bk:expr, $args:tt) => {
        gram_block_sized!(@arms $kernel, $bi, $bk, $args;
            1, 1; 1, 2; 1, 3; 1, 4; 2, 1; 2, 2; 2, 3; 2, 4;
            3, 1; 3, 2; 3, 3; 3, 4; 4, 1; 4, 2; 4, 3; 4, 4)
    };
    (@arms $kernel:ident, $bi:expr, $bk:expr, $args:tt; $($i:literal, $k:literal);*) => {
        match ($bi, $bk) {
            $(($i, $k) => gram_block_sized!(@call $kernel, $i, $k, $args),)*
            _ => unreachable!("blocks are at most 4 × 4"),
        }
    };
    (@call $kernel:ident, $i:literal, $k:literal, ($($arg:expr),*)) => {
        $kernel::<$i, $k>($($arg),*)
    };
}

/// [`gram`] with `kernel::<BI, BK>(u, hm, n, i0, k0, sums)` summing the pairs
/// `(i0 + a, k0 + b)`, `a < BI`, `b < BK`: the blocks of up to 4 × 4 pairs (with `upper`, those
/// that hold some `i ≤ k`, whose upper pairs are kept); each step of a block loads its 4 + 4
/// columns once for its 16 sums. A macro, not a function taking a closure: a closure does not
/// inherit its caller's target features (intrinsics called in one were not inlined). The
/// AVX-512 kernel is written in intrinsics because the portable one, compiled with AVX-512,
/// took 9 % of a 10-joint episode against about 2 %.
macro_rules! gram_by {
    ($kernel:ident, $u:expr, $hm:expr, $n:expr, $ri:expr, $rk:expr, $upper:expr, $g:expr) => {{
        let (u, hm, n, ri, rk, upper, g): (&[f64], &[f64], usize, usize, usize, bool, &mut [f64]) =
            ($u, $hm, $n, $ri, $rk, $upper, $g);
        for i0 in (0..ri).step_by(4) {
            let bi = (ri - i0).min(4);
            for k0 in (if upper { i0 } else { 0 }..rk).step_by(4) {
                let bk = (rk - k0).min(4);
                let mut sums = [[0.0; 4]; 4];
                gram_block_sized!($kernel, bi, bk, (u, hm, n, i0, k0, &mut sums));
                for (a, row) in sums.iter().enumerate().take(bi) {
                    for (b, sum) in row.iter().enumerate().take(bk) {
                        if !upper || i0 + a <= k0 + b {
                            g[i0 + a + (k0 + b) * ri] = *sum;
                        }
                    }
                }
            }
        }
    }};
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx512f")]
fn gram_avx512(u: &[f64], hm: &[f64], n: usize, ri: usize, rk: usize, upper: bool, g: &mut [f64]) {
    use avx512::gram_block;
    // SAFETY: the CPU has AVX-512F (see `gram`), and every block's columns exist (`gram`
    // asserted the lengths).
    unsafe { gram_by!(gram_block, u, hm, n, ri, rk, upper, g) }
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2")]
fn gram_avx2(u: &[f64], hm: &[f64], n: usize, ri: usize, rk: usize, upper: bool, g: &mut [f64]) {
    gram_loop(u, hm, n, ri, rk, upper, g)
}

#[inline(always)]
fn gram_loop(u: &[f64], hm: &[f64], n: usize, ri: usize, rk: usize, upper: bool, g: &mut [f64]) {
    gram_by!(gram_block_loop, u, hm, n, ri, rk, upper, g)
}

/// `sums[a][b] = dot(u_{i0+a}, h_{k0+b})` for `a < I`, `b < K`, summed together in portable
/// code: the bits of [`dot`].
#[inline(always)]
fn gram_block_loop<const I: usize, const K: usize>(
    u: &[f64],
    hm: &[f64],
    n: usize,
    i0: usize,
    k0: usize,
    sums: &mut [[f64; 4]; 4],
) {
    let (xs, ys) = block_columns::<I, K>(u, hm, n, i0, k0);
    let mut acc = [[[0.0; SUMS]; K]; I];
    let body = n - n % SUMS;
    for t in (0..body).step_by(SUMS) {
        for (accs, x) in acc.iter_mut().zip(&xs) {
            let xt: &[f64; SUMS] = x[t..t + SUMS].try_into().expect("SUMS values");
            for (a, y) in accs.iter_mut().zip(&ys) {
                let yt: &[f64; SUMS] = y[t..t + SUMS].try_into().expect("SUMS values");
                for l in 0..SUMS {
                    a[l] += xt[l] * yt[l];
                }
            }
        }
    }
    finish_block(&xs, &ys, body, &acc, sums);
}

/// The columns `u_{i0..i0+I}` and `h_{k0..k0+K}` of a block of [`gram`]'s pairs.
#[inline(always)]
fn block_columns<'a, const I: usize, const K: usize>(
    u: &'a [f64],
    hm: &'a [f64],
    n: usize,
    i0: usize,
    k0: usize,
) -> ([&'a [f64]; I], [&'a [f64]; K]) {
    (
        std::array::from_fn(|a| &u[(i0 + a) * n..(i0 + a + 1) * n]),
        std::array::from_fn(|b| &hm[(k0 + b) * n..(k0 + b + 1) * n]),
    )
}

/// `sums[a][b]` from a block's partial sums over the first `body` rows: [`combine`], then the
/// products of the rows past `body`, as [`dot`] ends.
#[inline(always)]
fn finish_block<const I: usize, const K: usize>(
    xs: &[&[f64]; I],
    ys: &[&[f64]; K],
    body: usize,
    acc: &[[[f64; SUMS]; K]; I],
    sums: &mut [[f64; 4]; 4],
) {
    for (a, x) in xs.iter().enumerate() {
        for (b, y) in ys.iter().enumerate() {
            let tail: f64 = x[body..].iter().zip(&y[body..]).map(|(x, y)| x * y).sum();
            sums[a][b] = combine(&acc[a][b]) + tail;
        }
    }
}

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
pub(super) fn hidden_layer(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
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

#[inline(always)]
fn hidden_loop(out: &mut [f64], bias: &[f64], w: &[f64], x: &[f64]) {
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
const EXP_SHIFT: f64 = 6_755_399_441_055_744.0;
/// ln 2 / 32 split so that n · LN2_HI is exact for |n| < 2^21 (as in fdlibm); the division by
/// 32 is exact.
const EXP_LN2_HI: f64 = f64::from_bits(0x3FE6_2E42_FEE0_0000) / 32.0;
/// The low part of ln 2 / 32.
const EXP_LN2_LO: f64 = f64::from_bits(0x3DEA_39EF_3579_3C76) / 32.0;
/// 2^(j/32), j = 0..32, correctly rounded.
const EXP_TABLE: [u64; 32] = [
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
const EXP_INV_FACT: [f64; 7] = [
    1.0,
    1.0,
    1.0 / 2.0,
    1.0 / 6.0,
    1.0 / 24.0,
    1.0 / 120.0,
    1.0 / 720.0,
];

/// An n × n column-major matrix whose columns start on 64-byte boundaries (a cache line, one
/// AVX-512 vector): column j begins at `j · ld` with `ld` = n rounded up to 8, so that the
/// kernels' loads and stores of 8 rows never straddle two lines. For `P` (H = 250, R = 10,
/// AVX-512, medians of 301 on this project's machine) `P X` took 17.2 µs and the rank update
/// 17.9 µs against 18.8 µs and 19.8 µs with `ld = H` in an ordinary `Vec`. Saved as the n²
/// values without the padding.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
#[serde(into = "Vec<f64>", try_from = "Vec<f64>")]
pub(super) struct LineMatrix {
    n: usize,
    ld: usize,
    /// Where the first column starts in `data` (its first 64-byte boundary).
    offset: usize,
    data: Vec<f64>,
}

impl LineMatrix {
    /// The n × n zero matrix.
    pub(super) fn zeros(n: usize) -> Self {
        let ld = n.next_multiple_of(8);
        let data = vec![0.0; n * ld + 7];
        // An f64 buffer is 8-byte aligned, so a boundary lies within its first 8 values.
        let offset = match data.as_ptr().align_offset(64) {
            o if o < 8 => o,
            _ => 0,
        };
        LineMatrix {
            n,
            ld,
            offset,
            data,
        }
    }

    /// n.
    pub(super) fn dim(&self) -> usize {
        self.n
    }

    /// The distance between the starts of two columns.
    pub(super) fn ld(&self) -> usize {
        self.ld
    }

    /// All columns with their padding: `n · ld` values.
    pub(super) fn as_slice(&self) -> &[f64] {
        &self.data[self.offset..self.offset + self.n * self.ld]
    }

    /// All columns with their padding, mutable.
    pub(super) fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data[self.offset..self.offset + self.n * self.ld]
    }

    /// Column j (n values).
    pub(super) fn col(&self, j: usize) -> &[f64] {
        &self.as_slice()[j * self.ld..j * self.ld + self.n]
    }

    /// Column j (n values), mutable.
    pub(super) fn col_mut(&mut self, j: usize) -> &mut [f64] {
        let (ld, n) = (self.ld, self.n);
        &mut self.as_mut_slice()[j * ld..j * ld + n]
    }

    /// The entry at row i, column j.
    pub(super) fn get(&self, i: usize, j: usize) -> f64 {
        self.as_slice()[i + j * self.ld]
    }
}

/// A copy keeps the alignment (a derived one would copy the offset of another allocation).
impl Clone for LineMatrix {
    fn clone(&self) -> Self {
        let mut m = LineMatrix::zeros(self.n);
        m.as_mut_slice().copy_from_slice(self.as_slice());
        m
    }
}

impl From<LineMatrix> for Vec<f64> {
    fn from(m: LineMatrix) -> Vec<f64> {
        (0..m.n).flat_map(|j| m.col(j).to_vec()).collect()
    }
}

impl TryFrom<Vec<f64>> for LineMatrix {
    type Error = String;

    fn try_from(values: Vec<f64>) -> Result<Self, String> {
        let n = values.len().isqrt();
        if n * n != values.len() {
            return Err(format!(
                "a square matrix needs n² values, got {}",
                values.len()
            ));
        }
        let mut m = LineMatrix::zeros(n);
        for (j, col) in values.chunks_exact(n.max(1)).enumerate() {
            m.col_mut(j).copy_from_slice(col);
        }
        Ok(m)
    }
}

/// `U = α P X` for the symmetric H × H matrix `P` and the H × R matrix `X` (all column-major),
/// the first pass of the batch RLS update over `P`.
///
/// Every entry is `α · (Σ_k P_ik X_kj)` with the sum a chain of fused multiply-adds in
/// ascending `k`: the same bits as faer's product at the default size, which this replaces
/// with AVX-512 only because it is faster there: at H = 250, R = 10, medians of 301 samples
/// on this project's AVX-512 machine, 18.6-19.0 µs against faer's 19.5-20.1 µs (faer is
/// then at the machine's measured multiply-add peak of about 52-62 GFLOP/s on one core).
pub(super) fn symmetric_times(u: &mut [f64], p: &LineMatrix, x: &[f64], r: usize, alpha: f64) {
    let h = p.dim();
    strided_times(u, p.as_slice(), p.ld(), x, h, h, r, alpha);
}

/// `U = α A X` for the column-major m × k matrix `A` with leading dimension `lda ≥ m` and the
/// k × n matrix `X` (`U` m × n): AVX-512's panel kernel where the CPU has it, faer elsewhere.
#[allow(clippy::too_many_arguments)]
fn strided_times(
    u: &mut [f64],
    a: &[f64],
    lda: usize,
    x: &[f64],
    m: usize,
    k: usize,
    n: usize,
    alpha: f64,
) {
    assert!(x.len() == k * n && u.len() == m * n && lda >= m);
    assert!(k == 0 || a.len() >= lda * (k - 1) + m);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f")
        && std::arch::is_x86_feature_detected!("avx512vl")
    {
        // SAFETY: the CPU supports AVX-512F and VL (checked just above) and the slices have
        // the lengths the kernel reads and writes (asserted above).
        return unsafe { avx512::product(u, a, lda, x, m, k, n, alpha) };
    }
    matmul(
        MatMut::from_column_major_slice_mut(u, m, n),
        Accum::Replace,
        MatRef::from_column_major_slice_with_stride(a, m, k, lda),
        MatRef::from_column_major_slice(x, k, n),
        alpha,
        Par::Seq,
    );
}

/// The operands of [`rows_times`]: the coefficients `c(t, k) = c[t · ct + k · ck]` of rows
/// `t` and the row-major `kdim × n` matrix `B`.
#[derive(Clone, Copy, Debug)]
pub(super) struct Rows<'a> {
    c: &'a [f64],
    ct: usize,
    ck: usize,
    b: &'a [f64],
    kdim: usize,
    n: usize,
}

impl<'a> Rows<'a> {
    /// `c` holds one row of `kdim` coefficients after another (e.g. hidden activations).
    pub(super) fn by_rows(c: &'a [f64], b: &'a [f64], kdim: usize, n: usize) -> Self {
        Rows {
            c,
            ct: kdim,
            ck: 1,
            b,
            kdim,
            n,
        }
    }

    /// `c` is the column-major `rows × kdim` matrix (e.g. the vectors `u_k` as its columns).
    pub(super) fn by_columns(
        c: &'a [f64],
        rows: usize,
        b: &'a [f64],
        kdim: usize,
        n: usize,
    ) -> Self {
        Rows {
            c,
            ct: 1,
            ck: rows,
            b,
            kdim,
            n,
        }
    }
}

/// `out[t, :] = Σ_k c(t, k) B[k, :]` (or `out[t, :] + Σ_k …` with `add`) for the row-major
/// `rows × n` matrix `out` and the operands `op` (see [`Rows`]):
/// the read-out of the ELM (rows = targets, `c` = hidden activations, `B` = `W_out`) and its
/// RLS step (rows = neurons, `c` = the vectors `v_k`, `B` = the residuals).
///
/// Every entry's sum is a chain of fused multiply-adds in ascending `k` starting from zero,
/// then added to `out` when `add`; the AVX-512 kernel and the portable loop (also run with
/// AVX2 and FMA) give the same bits, and a row's result does not depend on how many rows are
/// computed together. With `W_out` kept row-major (each neuron's N weights together) the
/// kernel broadcasts one activation against whole vectors of outputs, so that 11 targets'
/// predictions read the weights once: at N = 50 the read-out of an episode's predictions
/// took about 17 µs of a 100 µs episode with dot products over column-major weights.
pub(super) fn rows_times(out: &mut [f64], op: Rows<'_>, add: bool) {
    let n = op.n;
    let rows = out.len() / n.max(1);
    assert!(out.len() == rows * n && op.b.len() >= op.kdim * n);
    if rows == 0 || n == 0 {
        return;
    }
    assert!(op.kdim == 0 || op.c.len() > (rows - 1) * op.ct + (op.kdim - 1) * op.ck);
    #[cfg(target_arch = "x86_64")]
    {
        if std::arch::is_x86_feature_detected!("avx512f")
            && std::arch::is_x86_feature_detected!("avx512vl")
        {
            // SAFETY: the CPU supports AVX-512F and VL (checked just above); the lengths are
            // asserted.
            return unsafe { avx512::rows_times(out, op, add) };
        }
        if std::arch::is_x86_feature_detected!("avx2") && std::arch::is_x86_feature_detected!("fma")
        {
            // SAFETY: the CPU supports AVX2 and FMA, checked just above.
            return unsafe { rows_times_avx2(out, op, add) };
        }
    }
    rows_times_lanes(out, op, add)
}

#[cfg(target_arch = "x86_64")]
#[target_feature(enable = "avx2,fma")]
fn rows_times_avx2(out: &mut [f64], op: Rows<'_>, add: bool) {
    rows_times_lanes(out, op, add)
}

/// [`rows_times`] in portable loops (8 outputs at a time), with the kernel's order.
#[inline(always)]
fn rows_times_lanes(out: &mut [f64], op: Rows<'_>, add: bool) {
    let Rows {
        c,
        ct,
        ck,
        b,
        kdim,
        n,
    } = op;
    for (t, row) in out.chunks_exact_mut(n).enumerate() {
        for o0 in (0..n).step_by(8) {
            let w = (n - o0).min(8);
            let mut acc = [0.0; 8];
            for k in 0..kdim {
                let ctk = c[t * ct + k * ck];
                let bk = &b[k * n + o0..k * n + o0 + w];
                for (a, bv) in acc.iter_mut().zip(bk) {
                    *a = bv.mul_add(ctk, *a);
                }
            }
            for (o, a) in row[o0..o0 + w].iter_mut().zip(&acc) {
                *o = if add { *o + a } else { *a };
            }
        }
    }
}

/// `Z = A X` for the column-major m × k matrix `A` and k × n matrix `X` (`Z` m × n,
/// column-major): the batch RLS update's `Z = U T D` (k = n = R).
///
/// Every entry is a chain of fused multiply-adds in ascending `k`, with AVX-512 in the kernel
/// of [`symmetric_times`] (faer's setup and packing outweigh 25 000 multiply-adds), elsewhere
/// with faer.
pub(super) fn times(z: &mut [f64], a: &[f64], x: &[f64], m: usize, k: usize, n: usize) {
    assert_eq!(a.len(), m * k);
    strided_times(z, a, m, x, m, k, n, 1.0);
}

/// `P ← P − Z Zᵀ` for the symmetric H × H matrix `P` and the H × R matrix `Z` (column-major):
/// the lower triangle is computed, the upper one is its mirror, so `P` stays exactly
/// symmetric whatever the rounding.
///
/// Every lower entry is `P_ij − (Σ_k Z_ik Z_jk)` with the sum a chain of fused multiply-adds
/// in ascending `k`, the same bits as faer's full product with α = −1. (A general α cost a
/// multiplication per entry on the multiply-adds' ports: about 4 % of the kernel at R = 20.) With AVX-512 one pass
/// computes 8 × 8 tiles of the lower triangle and stores each tile and its transpose, so that
/// only half the products are formed and the mirror costs no pass of its own; elsewhere faer's
/// lower-triangular product is followed by a copy into the upper triangle. Measured at
/// H = 250, R = 10 (medians, AVX-512): this kernel 19.5 µs; faer's lower-triangular product
/// 15.1 µs plus the scalar mirror 16.0 µs; faer's full product (both triangles, symmetric only
/// as long as its kernels happen to sum (i, j) and (j, i) alike) 21.0 µs.
pub(super) fn symmetric_downdate(p: &mut LineMatrix, z: &[f64], r: usize) {
    let h = p.dim();
    assert!(z.len() == h * r);
    #[cfg(target_arch = "x86_64")]
    if std::arch::is_x86_feature_detected!("avx512f") {
        // SAFETY: the CPU supports AVX-512F (checked just above) and the slices have the
        // lengths the kernel reads and writes (asserted above; `P` holds H columns of `ld`).
        let ld = p.ld();
        return unsafe { avx512::symmetric_downdate(p.as_mut_slice(), ld, z, h, r) };
    }
    symmetric_downdate_faer(p, z, r)
}

/// [`symmetric_downdate`] without AVX-512: faer's lower-triangular product, then the mirror.
fn symmetric_downdate_faer(p: &mut LineMatrix, z: &[f64], r: usize) {
    let (h, ld) = (p.dim(), p.ld());
    let zm = MatRef::from_column_major_slice(z, h, r);
    triangular::matmul(
        MatMut::from_column_major_slice_with_stride_mut(p.as_mut_slice(), h, h, ld),
        BlockStructure::TriangularLower,
        Accum::Add,
        zm,
        BlockStructure::Rectangular,
        zm.transpose(),
        BlockStructure::Rectangular,
        -1.0,
        Par::Seq,
    );
    mirror_lower(p);
}

/// Copies the strict lower triangle of `p` onto the upper one.
fn mirror_lower(p: &mut LineMatrix) {
    let (h, ld) = (p.dim(), p.ld());
    let p = p.as_mut_slice();
    for j in 0..h {
        for i in j + 1..h {
            p[j + i * ld] = p[i + j * ld];
        }
    }
}

#[cfg(target_arch = "x86_64")]
mod avx512 {
    use std::arch::x86_64::*;

    /// The first `n` (≤ 8) lanes.
    #[inline]
    fn lanes(n: usize) -> __mmask8 {
        if n >= 8 {
            0xFF
        } else {
            ((1u16 << n) - 1) as __mmask8
        }
    }

    /// `_mm512_set1_pd(*p)` as one load that broadcasts (`vbroadcastsd` from memory), for
    /// values that feed a 512-bit and a 256-bit multiply-add. Given the intrinsic, the
    /// compiler broadcasts such a value to 256 bits from memory and then to 512 bits in a
    /// register: a shuffle on the multiply-adds' ports for every row and k of `rows_times`,
    /// where the read-out's 10 outputs take a 512-bit and a 256-bit vector (the predictions
    /// of 11 targets and the read-out step of 250 rows, paired runs in one process: 0.86 of
    /// the time). A single row waits on its sums' latency instead, and keeps the intrinsic.
    ///
    /// # Safety
    ///
    /// AVX-512F; `p` is valid for reading one f64.
    #[inline]
    #[target_feature(enable = "avx512f")]
    unsafe fn broadcast(p: *const f64) -> __m512d {
        let b;
        // SAFETY: the caller guarantees that `p` can be read; the instruction reads 8 bytes
        // there and writes only `b`.
        unsafe {
            std::arch::asm!(
                "vbroadcastsd {b}, qword ptr [{p}]",
                b = out(zmm_reg) b,
                p = in(reg) p,
                options(pure, readonly, nostack, preserves_flags)
            );
        }
        b
    }

    /// Row tiles of 16 (two vectors) by column panels of at most `PANEL` columns: 2 · PANEL
    /// accumulators stay in registers (32 on AVX-512) and every element of `P` is loaded once
    /// per panel.
    const PANEL: usize = 12;

    /// The operands of one column panel of [`product`]: `U` (m × NC, column-major), the
    /// m × k matrix `A` with leading dimension `lda`, and `X` (k × NC, column-major).
    #[derive(Clone, Copy)]
    struct Panel {
        u: *mut f64,
        a: *const f64,
        lda: usize,
        m: usize,
        k: usize,
        x: *const f64,
    }

    /// `U = α A X` for the panel `op`, by row tiles of 16.
    ///
    /// # Safety
    ///
    /// AVX-512F and VL; `op.a` points at k columns of `lda ≥ m` values, `op.x` at NC columns
    /// of k values, `op.u` at NC columns of m values.
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn panel<const NC: usize>(op: Panel, alpha: f64) {
        // SAFETY: as the caller's, with i0 < m (and m − i0 ≤ 12 for the half tile).
        #[allow(unused_unsafe)]
        unsafe {
            let va = _mm512_set1_pd(alpha);
            let mut i0 = 0;
            while i0 < op.m {
                if op.m - i0 <= 12 {
                    // The last 12 or fewer rows: a 256-bit second vector, which costs half a
                    // 512-bit one on this project's machine (AMD Zen 4), as in `rows_times`.
                    panel_rows::<NC, true>(op, va, i0);
                    break;
                }
                panel_rows::<NC, false>(op, va, i0);
                i0 += 16;
            }
        }
    }

    /// Rows `i0..i0 + 16` (masked at m) of [`panel`]'s `U`; with `HALF`, rows `i0 + 8..` are
    /// at most 4 and take a 256-bit vector.
    ///
    /// # Safety
    ///
    /// As [`panel`], with `i0 < m` (and `m − i0 ≤ 12` with `HALF`).
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn panel_rows<const NC: usize, const HALF: bool>(op: Panel, va: __m512d, i0: usize) {
        let Panel { u, a, lda, m, k, x } = op;
        // SAFETY (whole body): every access of `a` and `u` is a masked load or store whose
        // enabled lanes are rows < m of a column < k (of `a`) or < NC (of `u`), and `x` is
        // read at rows < k of columns < NC; disabled lanes touch no memory, and their
        // addresses are formed with `wrapping_add` so that none is computed out of bounds.
        #[allow(unused_unsafe)]
        unsafe {
            let m0 = lanes(m - i0);
            let m1 = lanes((m - i0).saturating_sub(8));
            let mh = m1 & 0x0F;
            let mut acc0 = [_mm512_setzero_pd(); NC];
            let mut acc1 = [_mm512_setzero_pd(); NC];
            let mut acch = [_mm256_setzero_pd(); NC];
            for kk in 0..k {
                let col = a.wrapping_add(i0 + kk * lda);
                let a0 = _mm512_maskz_loadu_pd(m0, col);
                let (a1, ah) = if HALF {
                    (
                        _mm512_setzero_pd(),
                        _mm256_maskz_loadu_pd(mh, col.wrapping_add(8)),
                    )
                } else {
                    (
                        _mm512_maskz_loadu_pd(m1, col.wrapping_add(8)),
                        _mm256_setzero_pd(),
                    )
                };
                for c in 0..NC {
                    let b = if HALF {
                        broadcast(x.add(kk + c * k))
                    } else {
                        _mm512_set1_pd(*x.add(kk + c * k))
                    };
                    acc0[c] = _mm512_fmadd_pd(a0, b, acc0[c]);
                    if HALF {
                        acch[c] = _mm256_fmadd_pd(ah, _mm512_castpd512_pd256(b), acch[c]);
                    } else {
                        acc1[c] = _mm512_fmadd_pd(a1, b, acc1[c]);
                    }
                }
            }
            for c in 0..NC {
                let out = u.wrapping_add(i0 + c * m);
                _mm512_mask_storeu_pd(out, m0, _mm512_mul_pd(va, acc0[c]));
                if HALF {
                    let r1 = _mm256_mul_pd(_mm512_castpd512_pd256(va), acch[c]);
                    _mm256_mask_storeu_pd(out.wrapping_add(8), mh, r1);
                } else {
                    _mm512_mask_storeu_pd(out.wrapping_add(8), m1, _mm512_mul_pd(va, acc1[c]));
                }
            }
        }
    }

    /// `U = α A X` (column-major, `U` m × n with leading dimension m, `A` m × k
    /// with leading dimension `lda`, `X` k × n) by panels of at most `PANEL` columns.
    ///
    /// # Safety
    ///
    /// AVX-512F and VL; `u.len() == m · n`, `lda ≥ m`, `a.len() ≥ lda · (k − 1) + m`,
    /// `x.len() == k · n`.
    #[allow(clippy::too_many_arguments)]
    #[target_feature(enable = "avx512f,avx512vl")]
    pub(super) unsafe fn product(
        u: &mut [f64],
        a: &[f64],
        lda: usize,
        x: &[f64],
        m: usize,
        k: usize,
        n: usize,
        alpha: f64,
    ) {
        let mut c0 = 0;
        while c0 < n {
            let nc = (n - c0).min(PANEL);
            let op = Panel {
                u: u[c0 * m..].as_mut_ptr(),
                a: a.as_ptr(),
                lda,
                m,
                k,
                x: x[c0 * k..].as_ptr(),
            };
            // SAFETY: columns c0..c0 + nc of `u` and `x` exist (nc ≤ n − c0), and the caller
            // guarantees the CPU feature and the lengths.
            unsafe {
                match nc {
                    1 => panel::<1>(op, alpha),
                    2 => panel::<2>(op, alpha),
                    3 => panel::<3>(op, alpha),
                    4 => panel::<4>(op, alpha),
                    5 => panel::<5>(op, alpha),
                    6 => panel::<6>(op, alpha),
                    7 => panel::<7>(op, alpha),
                    8 => panel::<8>(op, alpha),
                    9 => panel::<9>(op, alpha),
                    10 => panel::<10>(op, alpha),
                    11 => panel::<11>(op, alpha),
                    _ => panel::<PANEL>(op, alpha),
                }
            }
            c0 += nc;
        }
    }

    /// See [`super::rows_times`]: blocks of up to 8 vectors (64 outputs) by groups of rows,
    /// as many as keep 24 accumulators or fewer in registers. A last vector of at most 4
    /// outputs is a 256-bit one: this project's AVX-512 machine (AMD Zen 4) runs every
    /// 512-bit operation as two 256-bit halves whatever its mask, so the planar arm's 10
    /// outputs cost 1.5 vectors instead of 2 (same bits: each lane's chain is the same).
    ///
    /// # Safety
    ///
    /// The CPU must support AVX-512F and AVX-512VL; `out.len() = rows · n`,
    /// `b.len() ≥ kdim · n`, and `c` holds index `(rows − 1) · ct + (kdim − 1) · ck`.
    #[target_feature(enable = "avx512f,avx512vl")]
    pub(super) unsafe fn rows_times(out: &mut [f64], op: super::Rows<'_>, add: bool) {
        let n = op.n;
        let rows = out.len() / n;
        let out = out.as_mut_ptr();
        let mut o0 = 0;
        while o0 < n {
            let left_out = n - o0;
            let vb = left_out.div_ceil(8).min(8);
            // Whether the block's last vector holds at most 4 outputs.
            let half = left_out <= 64 && left_out - 8 * (vb - 1) <= 4;
            let mut t0 = 0;
            while t0 < rows {
                let left = rows - t0;
                // SAFETY: rows t0.. and outputs o0.. exist; the caller guarantees the rest.
                let done = unsafe {
                    // Groups of T rows while at least T are left; then, for one or two
                    // vectors of outputs, groups of 4 (their 4 · V sums still fill the
                    // pipeline, and a group of 8 for the last 3 of 11 rows did twice the
                    // work); then single rows. `$f` full vectors, `$h` a half one after them.
                    macro_rules! call {
                        ($f:literal, $h:literal, $t:literal) => {{
                            let v = $f + $h as usize;
                            let g = if left >= $t || (v > 2 && left > 1) {
                                $t
                            } else if left > 1 {
                                4
                            } else {
                                1
                            };
                            let count = left.min(g);
                            match g {
                                1 => rows_block::<$f, $h, 1>(out, &op, o0, t0, 1, add),
                                4 if $t != 4 => {
                                    rows_block::<$f, $h, 4>(out, &op, o0, t0, count, add)
                                }
                                _ => rows_block::<$f, $h, $t>(out, &op, o0, t0, count, add),
                            }
                            count
                        }};
                    }
                    match (vb, half) {
                        (1, true) => call!(0, true, 8),
                        (1, false) => call!(1, false, 8),
                        (2, true) => call!(1, true, 8),
                        (2, false) => call!(2, false, 8),
                        (3, true) => call!(2, true, 6),
                        (3, false) => call!(3, false, 6),
                        (4, true) => call!(3, true, 5),
                        (4, false) => call!(4, false, 5),
                        (5, true) => call!(4, true, 4),
                        (5, false) => call!(5, false, 4),
                        (6, true) => call!(5, true, 3),
                        (6, false) => call!(6, false, 3),
                        (7, true) => call!(6, true, 3),
                        (7, false) => call!(7, false, 3),
                        (_, true) => call!(7, true, 3),
                        _ => call!(8, false, 3),
                    }
                };
                t0 += done;
            }
            o0 += 8 * vb;
        }
    }

    /// Rows `t0..t0 + count` (count ≤ T; rows past them repeat the last one and are not
    /// stored), outputs `o0..o0 + 8 F` in 512-bit vectors (masked at n) and, with `HALF`,
    /// the next at most 4 in a 256-bit one.
    ///
    /// # Safety
    ///
    /// AVX-512F and AVX-512VL; as [`rows_times`], with `t0 + count ≤ rows` and `o0 < n`.
    #[inline]
    #[target_feature(enable = "avx512f,avx512vl")]
    unsafe fn rows_block<const F: usize, const HALF: bool, const T: usize>(
        out: *mut f64,
        op: &super::Rows<'_>,
        o0: usize,
        t0: usize,
        count: usize,
        add: bool,
    ) {
        // SAFETY (whole body): loads of `b` and stores of `out` are masked to outputs < n of
        // rows < kdim (`b`) or < t0 + count (`out`); `c` is read at rows clamped below
        // t0 + count and k < kdim. Disabled lanes touch no memory; addresses use
        // `wrapping_add`.
        let (c, b) = (op.c.as_ptr(), op.b.as_ptr());
        let (ct, ck, kdim, n) = (op.ct, op.ck, op.kdim, op.n);
        #[allow(unused_unsafe)]
        unsafe {
            let m: [__mmask8; F] = std::array::from_fn(|v| lanes((n - o0).saturating_sub(8 * v)));
            let mh = lanes((n - o0).saturating_sub(8 * F)) & 0x0F;
            let rows: [usize; T] = std::array::from_fn(|t| t0 + t.min(count - 1));
            let mut acc = [[_mm512_setzero_pd(); F]; T];
            let mut acch = [_mm256_setzero_pd(); T];
            for k in 0..kdim {
                let bk = b.wrapping_add(k * n + o0);
                let mut bv = [_mm512_setzero_pd(); F];
                for v in 0..F {
                    bv[v] = _mm512_maskz_loadu_pd(m[v], bk.wrapping_add(8 * v));
                }
                let bh = if HALF {
                    _mm256_maskz_loadu_pd(mh, bk.wrapping_add(8 * F))
                } else {
                    _mm256_setzero_pd()
                };
                for t in 0..T {
                    let s = if HALF && T > 1 {
                        broadcast(c.add(rows[t] * ct + k * ck))
                    } else {
                        _mm512_set1_pd(*c.add(rows[t] * ct + k * ck))
                    };
                    for v in 0..F {
                        acc[t][v] = _mm512_fmadd_pd(bv[v], s, acc[t][v]);
                    }
                    if HALF {
                        acch[t] = _mm256_fmadd_pd(bh, _mm512_castpd512_pd256(s), acch[t]);
                    }
                }
            }
            // With `add`, every row is read before any is written: a row's masked store
            // overlaps the next row's first vector when n is not a multiple of 8, and a load
            // after such a store waits until the store has left the core (the read-out step's
            // 250 rows of 10 outputs spent most of their time there).
            if add {
                for t in 0..count {
                    let row = out.wrapping_add((t0 + t) * n + o0);
                    for v in 0..F {
                        let at = row.wrapping_add(8 * v);
                        acc[t][v] = _mm512_add_pd(_mm512_maskz_loadu_pd(m[v], at), acc[t][v]);
                    }
                    if HALF {
                        let at = row.wrapping_add(8 * F);
                        acch[t] = _mm256_add_pd(_mm256_maskz_loadu_pd(mh, at), acch[t]);
                    }
                }
            }
            for t in 0..count {
                let row = out.wrapping_add((t0 + t) * n + o0);
                for v in 0..F {
                    _mm512_mask_storeu_pd(row.wrapping_add(8 * v), m[v], acc[t][v]);
                }
                if HALF {
                    _mm256_mask_storeu_pd(row.wrapping_add(8 * F), mh, acch[t]);
                }
            }
        }
    }

    /// See [`super::gram_avx512`]: `sums[a][b] = dot(u_{i0+a}, h_{k0+b})` for
    /// `a < I`, `b < K`, each lane's sum a multiplication and an addition per step as in
    /// [`super::dot`].
    ///
    /// # Safety
    ///
    /// AVX-512F; `u` and `hm` hold columns `i0..i0 + I` and `k0..k0 + K` of `n` values.
    #[target_feature(enable = "avx512f")]
    pub(super) unsafe fn gram_block<const I: usize, const K: usize>(
        u: &[f64],
        hm: &[f64],
        n: usize,
        i0: usize,
        k0: usize,
        sums: &mut [[f64; 4]; 4],
    ) {
        let (xs, ys) = super::block_columns::<I, K>(u, hm, n, i0, k0);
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
        super::finish_block(&xs, &ys, body, &lanes, sums);
    }

    /// See [`super::symmetric_downdate`].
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

    /// Both passes over `P` compute exactly the sums as specified (chains of fused
    /// multiply-adds in ascending order), at sizes with and without partial tiles, the rank
    /// update leaves `P` exactly symmetric, and at the learner's default size (H = 250,
    /// R = 10) the bits are faer's (faer's small-matrix paths sum in other orders).
    #[test]
    fn p_kernels_sum_in_order_and_match_faer() {
        let mut seed = 1u64;
        let mut next = move || {
            // A small LCG: values in [−1, 1) with all mantissa bits in use.
            seed = seed
                .wrapping_mul(6364136223846793005)
                .wrapping_add(1442695040888963407);
            (seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
        };
        // Without AVX-512 the passes are faer's, whose small-matrix paths sum in other orders.
        #[cfg(target_arch = "x86_64")]
        let exact = std::arch::is_x86_feature_detected!("avx512f");
        #[cfg(not(target_arch = "x86_64"))]
        let exact = false;
        let close = |a: f64, b: f64| {
            if exact {
                a.to_bits() == b.to_bits()
            } else {
                (a - b).abs() <= 1e-13 * (1.0 + b.abs())
            }
        };
        let same = |a: &[f64], b: &[f64]| a.iter().zip(b).all(|(x, y)| close(*x, *y));
        for h in [1, 2, 7, 8, 9, 15, 16, 17, 24, 33, 250] {
            for r in [1, 3, 10, 13] {
                let mut p = vec![0.0; h * h];
                for j in 0..h {
                    for i in j..h {
                        let v = next();
                        p[i + j * h] = v;
                        p[j + i * h] = v;
                    }
                }
                let z: Vec<f64> = (0..h * r).map(|_| next()).collect();
                let alpha = -0.37;
                let pm = LineMatrix::try_from(p.clone()).unwrap();

                let mut u = vec![f64::NAN; h * r];
                symmetric_times(&mut u, &pm, &z, r, alpha);
                let mut want_u = vec![0.0; h * r];
                for c in 0..r {
                    for i in 0..h {
                        let s = (0..h).fold(0.0, |s, k| p[i + k * h].mul_add(z[k + c * h], s));
                        want_u[i + c * h] = alpha * s;
                    }
                }
                assert!(same(&u, &want_u), "P X at h = {h}, r = {r}");

                let mut want_p = p.clone();
                for j in 0..h {
                    for i in 0..h {
                        let s = (0..r).fold(0.0, |s, k| z[i + k * h].mul_add(z[j + k * h], s));
                        want_p[i + j * h] = p[i + j * h] - s;
                    }
                }
                let mut qm = pm.clone();
                symmetric_downdate(&mut qm, &z, r);
                let q = Vec::from(qm);
                for j in 0..h {
                    for i in j..h {
                        assert!(
                            close(q[i + j * h], want_p[i + j * h]),
                            "P − Z Zᵀ at ({i}, {j}), h = {h}, r = {r}"
                        );
                        assert_eq!(q[i + j * h].to_bits(), q[j + i * h].to_bits());
                    }
                }

                if exact && (h, r) == (250, 10) {
                    let mut faer_u = vec![0.0; h * r];
                    matmul(
                        MatMut::from_column_major_slice_mut(&mut faer_u, h, r),
                        Accum::Replace,
                        MatRef::from_column_major_slice(&p, h, h),
                        MatRef::from_column_major_slice(&z, h, r),
                        alpha,
                        Par::Seq,
                    );
                    assert!(same(&u, &faer_u), "faer's P X");
                    let mut faer_p = p.clone();
                    let zm = MatRef::from_column_major_slice(&z, h, r);
                    matmul(
                        MatMut::from_column_major_slice_mut(&mut faer_p, h, h),
                        Accum::Add,
                        zm,
                        zm.transpose(),
                        -1.0,
                        Par::Seq,
                    );
                    assert!(same(&q, &faer_p), "faer's P − Z Zᵀ");
                }
            }
        }
    }

    /// The rank update's path for CPUs without AVX-512 (faer and a mirror), run on any CPU:
    /// the lower triangle to rounding, the upper its exact mirror.
    #[test]
    fn downdate_without_avx512_is_symmetric_and_close() {
        for (h, r) in [(1, 1), (9, 3), (37, 10)] {
            let mut p = vec![0.0; h * h];
            for j in 0..h {
                for i in j..h {
                    let v = ((i * 31 + j * 17) % 13) as f64 / 13.0 + if i == j { 2.0 } else { 0.0 };
                    p[i + j * h] = v;
                    p[j + i * h] = v;
                }
            }
            let z: Vec<f64> = (0..h * r)
                .map(|i| ((i * 7) % 11) as f64 / 11.0 - 0.5)
                .collect();
            let mut qm = LineMatrix::try_from(p.clone()).unwrap();
            symmetric_downdate_faer(&mut qm, &z, r);
            let q = Vec::from(qm);
            for j in 0..h {
                for i in 0..h {
                    let s: f64 = (0..r).map(|k| z[i + k * h] * z[j + k * h]).sum();
                    let want = p[i + j * h] - s;
                    assert!((q[i + j * h] - want).abs() <= 1e-14 * (1.0 + want.abs()));
                    assert_eq!(q[i + j * h].to_bits(), q[j + i * h].to_bits());
                }
            }
        }
    }

    /// [`rows_times`] gives its documented order's bits on every path this CPU can run, the
    /// same bits for a row whether computed alone or with others, and the plain sums to
    /// rounding.
    #[test]
    fn rows_times_follows_its_order_on_every_path() {
        let mut next = {
            let mut seed = 9u64;
            move || {
                seed = seed
                    .wrapping_mul(6364136223846793005)
                    .wrapping_add(1442695040888963407);
                (seed >> 11) as f64 / (1u64 << 52) as f64 - 1.0
            }
        };
        let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
        for (rows, kdim, n) in [
            (1, 250, 10),
            (11, 250, 10),
            (11, 250, 50),
            (11, 250, 77),
            (250, 10, 77),
            (250, 10, 3),
            (7, 13, 65),
            (5, 7, 4),
            (9, 9, 12),
            (3, 1, 1),
            (9, 0, 4),
        ] {
            for (ct, ck) in [(kdim, 1), (1, rows)] {
                let c: Vec<f64> = (0..rows * kdim).map(|_| next()).collect();
                let b: Vec<f64> = (0..kdim * n).map(|_| next()).collect();
                let out0: Vec<f64> = (0..rows * n).map(|_| next()).collect();
                let op = if ct == kdim {
                    Rows::by_rows(&c, &b, kdim, n)
                } else {
                    Rows::by_columns(&c, rows, &b, kdim, n)
                };
                for add in [false, true] {
                    let mut want = out0.clone();
                    for t in 0..rows {
                        for o in 0..n {
                            let s = (0..kdim)
                                .fold(0.0, |s, k| b[k * n + o].mul_add(c[t * ct + k * ck], s));
                            let plain: f64 =
                                (0..kdim).map(|k| b[k * n + o] * c[t * ct + k * ck]).sum();
                            assert!((s - plain).abs() <= 1e-13 * (1.0 + plain.abs()));
                            want[t * n + o] = if add { out0[t * n + o] + s } else { s };
                        }
                    }
                    let mut got = out0.clone();
                    rows_times(&mut got, op, add);
                    assert_eq!(bits(&got), bits(&want), "{rows} × {kdim} × {n}, add {add}");
                    let mut lanes = out0.clone();
                    rows_times_lanes(&mut lanes, op, add);
                    assert_eq!(bits(&lanes), bits(&want), "portable, {rows} × {kdim} × {n}");
                    #[cfg(target_arch = "x86_64")]
                    if std::arch::is_x86_feature_detected!("avx2")
                        && std::arch::is_x86_feature_detected!("fma")
                    {
                        let mut v2 = out0.clone();
                        // SAFETY: the CPU has AVX2 and FMA (checked just above).
                        unsafe { rows_times_avx2(&mut v2, op, add) };
                        assert_eq!(bits(&v2), bits(&want), "AVX2, {rows} × {kdim} × {n}");
                    }
                    if ct == kdim && rows > 1 {
                        // Row by row, as single predictions are computed.
                        let mut one = out0.clone();
                        for (t, row) in one.chunks_exact_mut(n).enumerate() {
                            rows_times(row, Rows::by_rows(&c[t * ct..], &b, kdim, n), add);
                        }
                        assert_eq!(bits(&one), bits(&want), "row by row, {rows} × {kdim} × {n}");
                    }
                }
            }
        }
    }

    /// Every entry of [`gram`] has the bits of [`dot`] (on this CPU's path and the portable
    /// one), and is the plain sum to rounding; with `upper`, entries below the diagonal are not
    /// written.
    #[test]
    fn gram_equals_dot_per_pair() {
        let sizes = [
            (1, 1, 1),
            (7, 3, 3),
            (8, 9, 9),
            (250, 10, 10),
            (250, 20, 20),
            (33, 17, 17),
        ];
        let rectangular = [(250, 10, 10), (250, 20, 10), (9, 5, 7), (33, 1, 6)];
        let cases = sizes.iter().map(|&s| (s, true));
        for ((n, ri, rk), upper) in cases.chain(rectangular.iter().map(|&s| (s, false))) {
            let u: Vec<f64> = (0..n * ri)
                .map(|i| ((i * 37) % 101) as f64 / 50.0 - 1.0)
                .collect();
            let hm: Vec<f64> = (0..n * rk)
                .map(|i| ((i * 13) % 29) as f64 / 14.0 - 1.0)
                .collect();
            let mut g = vec![f64::NAN; ri * rk];
            gram(&u, &hm, n, ri, rk, upper, &mut g);
            let mut portable = vec![f64::NAN; ri * rk];
            gram_loop(&u, &hm, n, ri, rk, upper, &mut portable);
            let bits = |v: &[f64]| v.iter().map(|x| x.to_bits()).collect::<Vec<_>>();
            let case = format!("n = {n}, {ri} × {rk}, upper = {upper}");
            assert_eq!(bits(&g), bits(&portable), "portable path, {case}");
            for k in 0..rk {
                for i in 0..ri {
                    let got = g[i + k * ri];
                    if upper && i > k {
                        assert!(got.is_nan());
                        continue;
                    }
                    let (ui, hk) = (&u[i * n..(i + 1) * n], &hm[k * n..(k + 1) * n]);
                    assert_eq!(got.to_bits(), dot(ui, hk).to_bits(), "{case}, ({i}, {k})");
                    let plain: f64 = ui.iter().zip(hk).map(|(a, b)| a * b).sum();
                    assert!((got - plain).abs() <= 1e-13 * (1.0 + plain.abs()));
                }
            }
        }
    }

    /// Columns start on 64-byte boundaries, also in a copy, and the saved form is the n²
    /// values without padding.
    #[test]
    fn line_matrix_aligns_columns_and_saves_without_padding() {
        for n in [1, 7, 8, 9, 250] {
            let values: Vec<f64> = (0..n * n).map(|i| i as f64).collect();
            let m = LineMatrix::try_from(values.clone()).unwrap();
            for mm in [&m, &m.clone()] {
                assert_eq!(mm.ld() % 8, 0);
                assert_eq!(mm.as_slice().as_ptr() as usize % 64, 0);
                assert_eq!(mm.get(n - 1, 0), (n - 1) as f64);
                assert_eq!(Vec::from(mm.clone()), values);
            }
        }
        assert!(LineMatrix::try_from(vec![0.0; 5]).is_err());
    }

    #[test]
    fn all_finite_finds_any_non_finite_value() {
        for len in [0usize, 1, 7, 8, 9, 31, 32, 33, 64, 2500] {
            // The largest finite values too, whose difference with themselves is still 0.
            let mut v: Vec<f64> = (0..len)
                .map(|i| match i % 5 {
                    0 => f64::MAX,
                    1 => -f64::MAX,
                    _ => i as f64 - 3.5,
                })
                .collect();
            assert!(all_finite(&v) && all_finite_lanes(&v));
            for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                for at in [0, len / 2, len.saturating_sub(1)]
                    .into_iter()
                    .filter(|_| len > 0)
                {
                    let keep = v[at];
                    v[at] = bad;
                    assert!(!all_finite(&v), "{bad} at {at} of {len}");
                    assert!(!all_finite_lanes(&v), "{bad} at {at} of {len}, portable");
                    v[at] = keep;
                }
            }
        }
    }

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
