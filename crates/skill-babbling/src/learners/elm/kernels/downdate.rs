//! The symmetric rank-R downdate `P ← P − Z Zᵀ` of the batch RLS update.

use super::LineMatrix;
use faer::linalg::matmul::triangular::{self, BlockStructure};
use faer::{Accum, MatMut, MatRef, Par};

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
pub(crate) fn symmetric_downdate(p: &mut LineMatrix, z: &[f64], r: usize) {
    crate::simd::elm::symmetric_downdate(p, z, r)
}

/// [`symmetric_downdate`] without AVX-512: faer's lower-triangular product, then the mirror.
pub(crate) fn symmetric_downdate_faer(p: &mut LineMatrix, z: &[f64], r: usize) {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
