//! The ELM's numeric kernels: dot products (one pair of vectors, or many pairs at once), the
//! hidden layer (weighted sum and sigmoid, with its exponential), the matrix `P` with
//! cache-line-aligned columns and the two passes of the batch RLS update over it (`U = α P X`
//! and the symmetric rank-R downdate of `P`), and the clearing of the vector registers' upper
//! halves after wide kernels.
//!
//! The portable algorithms are here, one file per topic; their AVX-512 and AVX2 paths and the
//! run-time checks of the CPU that choose among them are in [`crate::simd::elm`], the crate's
//! only place for `unsafe` and architecture-specific code, which calls back the portable
//! loops here where a vector path is such a loop compiled for wider registers.

pub(crate) mod dot;
pub(crate) mod downdate;
pub(crate) mod gram;
pub(crate) mod hidden;
mod line_matrix;
pub(crate) mod products;

pub(super) use crate::simd::clear_upper_simd_state;
pub(super) use dot::{all_finite, dot};
pub(super) use downdate::symmetric_downdate;
pub(super) use gram::gram;
pub(super) use hidden::hidden_layer;
pub(crate) use line_matrix::LineMatrix;
pub(super) use products::{Rows, rows_times, symmetric_times, times};

#[cfg(test)]
mod tests {
    use super::*;
    use faer::linalg::matmul::matmul;
    use faer::{Accum, MatMut, MatRef, Par};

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
        let exact = crate::simd::has_avx512f();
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
}
