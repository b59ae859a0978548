//! Many dot products at once: `G = Uᵀ H` for the batch RLS update, by blocks of 4 × 4 pairs.

use super::dot::{SUMS, combine};

/// `g[i + k · ri] = dot(u_i, h_k)` for `i < ri`, `k < rk` (with `upper`, only `i ≤ k`), with
/// `u_i` and `h_k` the columns of the column-major `n × ri` and `n × rk` matrices `u` and `hm`:
/// the batch RLS update's `G = Uᵀ H` (its upper triangle) and the deferred downdate's
/// `Yᵀ H`, each entry with the bits of [`dot`](super::dot()) (entries left out are left as
/// they are).
///
/// The pairs are summed by blocks of up to 4 × 4, their sums interleaved: one
/// [`dot`](super::dot()) waits on its additions' latency, and one load per column per pair
/// (mostly across cache lines since columns of H = 250 values start anywhere) took about
/// 2.4 µs of a 10-joint episode.
pub(crate) fn gram(
    u: &[f64],
    hm: &[f64],
    n: usize,
    ri: usize,
    rk: usize,
    upper: bool,
    g: &mut [f64],
) {
    crate::simd::elm::gram(u, hm, n, ri, rk, upper, g)
}

/// Calls `kernel::<BI, BK>(args…)` for the block size `(bi, bk)`, each at most 4.
macro_rules! gram_block_sized {
    ($kernel:ident, $bi:expr, $bk:expr, $args:tt) => {
        $crate::learners::elm::kernels::gram::gram_block_sized!(@arms $kernel, $bi, $bk, $args;
            1, 1; 1, 2; 1, 3; 1, 4; 2, 1; 2, 2; 2, 3; 2, 4;
            3, 1; 3, 2; 3, 3; 3, 4; 4, 1; 4, 2; 4, 3; 4, 4)
    };
    (@arms $kernel:ident, $bi:expr, $bk:expr, $args:tt; $($i:literal, $k:literal);*) => {
        match ($bi, $bk) {
            $(($i, $k) => {
                $crate::learners::elm::kernels::gram::gram_block_sized!(
                    @call $kernel, $i, $k, $args
                )
            })*
            _ => unreachable!("blocks are at most 4 × 4"),
        }
    };
    (@call $kernel:ident, $i:literal, $k:literal, ($($arg:expr),*)) => {
        $kernel::<$i, $k>($($arg),*)
    };
}

/// [`gram()`] with `kernel::<BI, BK>(u, hm, n, i0, k0, sums)` summing the pairs
/// `(i0 + a, k0 + b)`, `a < BI`, `b < BK`: the blocks of up to 4 × 4 pairs (with `upper`, those
/// that hold some `i ≤ k`, whose upper pairs are kept); each step of a block loads its 4 + 4
/// columns once for its 16 sums. A macro, not a function taking a closure: a closure does not
/// inherit its caller's target features (intrinsics called in one were not inlined). The
/// AVX-512 kernel is written in intrinsics because the portable one, compiled with AVX-512,
/// took 9 % of a 10-joint episode against about 2 %. Invoked here and in
/// [`crate::simd::elm`] (whose AVX-512 kernel it drives), hence the `$crate` paths.
macro_rules! gram_by {
    ($kernel:ident, $u:expr, $hm:expr, $n:expr, $ri:expr, $rk:expr, $upper:expr, $g:expr) => {{
        let (u, hm, n, ri, rk, upper, g): (&[f64], &[f64], usize, usize, usize, bool, &mut [f64]) =
            ($u, $hm, $n, $ri, $rk, $upper, $g);
        for i0 in (0..ri).step_by(4) {
            let bi = (ri - i0).min(4);
            for k0 in (if upper { i0 } else { 0 }..rk).step_by(4) {
                let bk = (rk - k0).min(4);
                let mut sums = [[0.0; 4]; 4];
                $crate::learners::elm::kernels::gram::gram_block_sized!(
                    $kernel,
                    bi,
                    bk,
                    (u, hm, n, i0, k0, &mut sums)
                );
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

pub(crate) use gram_block_sized;
pub(crate) use gram_by;

/// [`gram()`] in portable code, also compiled inside [`crate::simd::elm`]'s AVX2 function.
#[inline(always)]
pub(crate) fn gram_loop(
    u: &[f64],
    hm: &[f64],
    n: usize,
    ri: usize,
    rk: usize,
    upper: bool,
    g: &mut [f64],
) {
    gram_by!(gram_block_loop, u, hm, n, ri, rk, upper, g)
}

/// `sums[a][b] = dot(u_{i0+a}, h_{k0+b})` for `a < I`, `b < K`, summed together in portable
/// code: the bits of [`dot`](super::dot()).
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

/// The columns `u_{i0..i0+I}` and `h_{k0..k0+K}` of a block of [`gram()`]'s pairs.
#[inline(always)]
pub(crate) fn block_columns<'a, const I: usize, const K: usize>(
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
/// products of the rows past `body`, as [`dot`](super::dot()) ends.
#[inline(always)]
pub(crate) fn finish_block<const I: usize, const K: usize>(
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

#[cfg(test)]
mod tests {
    use super::*;
    use crate::learners::elm::kernels::dot::dot;

    /// Every entry of [`gram()`] has the bits of [`dot()`] (on this CPU's path and the portable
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
}
