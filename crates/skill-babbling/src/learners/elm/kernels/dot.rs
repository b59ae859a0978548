//! Dot products with eight independent sums, and the check that every value of a vector is
//! finite.

/// Partial sums of [`dot`]: as many as an AVX-512 vector has lanes, so that
/// [`gram`](super::gram()) needs one multiplication and one addition per pair and 8 values
/// (four sums took twice the instructions with AVX-512; the predictions' read-out was about
/// 5 % of a 10-joint episode).
pub(super) const SUMS: usize = 8;

/// Dot product with eight independent sums: a single running sum is bound by the latency of
/// the additions (about 4× slower at H = 250).
#[inline]
pub(crate) fn dot(a: &[f64], b: &[f64]) -> f64 {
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
pub(super) fn combine(a: &[f64; SUMS]) -> f64 {
    ((a[0] + a[1]) + (a[2] + a[3])) + ((a[4] + a[5]) + (a[6] + a[7]))
}

/// Whether every value is finite, without stopping at the first that is not: the
/// short-circuiting `iter().all(f64::is_finite)` compiles to a scalar loop with a branch per
/// value, which took about 1.8 µs of a 10-joint episode (2500 read-out weights, checked after
/// every update; 19 250 in bin picking), this loop runs on whole vectors, with AVX-512 where
/// the CPU has it.
pub(crate) fn all_finite(v: &[f64]) -> bool {
    crate::simd::elm::all_finite(v)
}

/// [`all_finite`]'s portable loop: a flag per lane.
#[inline(always)]
pub(crate) fn all_finite_lanes(v: &[f64]) -> bool {
    let (chunks, tail) = v.as_chunks::<8>();
    let mut bad = [false; 8];
    for c in chunks {
        for (b, x) in bad.iter_mut().zip(c) {
            *b |= !x.is_finite();
        }
    }
    !bad.contains(&true) && tail.iter().all(|x| x.is_finite())
}

#[cfg(test)]
mod tests {
    use super::*;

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
}
