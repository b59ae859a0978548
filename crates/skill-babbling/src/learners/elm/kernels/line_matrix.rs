//! The matrix `P` with its columns on cache lines.

/// An n × n column-major matrix whose columns start on 64-byte boundaries (a cache line, one
/// AVX-512 vector): column j begins at `j · ld` with `ld` = n rounded up to 8, so that the
/// kernels' loads and stores of 8 rows never straddle two lines. For `P` (H = 250, R = 10,
/// AVX-512, medians of 301 on this project's machine) `P X` took 17.2 µs and the rank update
/// 17.9 µs against 18.8 µs and 19.8 µs with `ld = H` in an ordinary `Vec`. Saved as the n²
/// values without the padding.
#[derive(Debug, serde::Serialize, serde::Deserialize)]
#[serde(into = "Vec<f64>", try_from = "Vec<f64>")]
pub(crate) struct LineMatrix {
    n: usize,
    ld: usize,
    /// Where the first column starts in `data` (its first 64-byte boundary).
    offset: usize,
    data: Vec<f64>,
}

impl LineMatrix {
    /// The n × n zero matrix.
    pub(crate) fn zeros(n: usize) -> Self {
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
    pub(crate) fn dim(&self) -> usize {
        self.n
    }

    /// The distance between the starts of two columns.
    pub(crate) fn ld(&self) -> usize {
        self.ld
    }

    /// All columns with their padding: `n · ld` values.
    pub(crate) fn as_slice(&self) -> &[f64] {
        &self.data[self.offset..self.offset + self.n * self.ld]
    }

    /// All columns with their padding, mutable.
    pub(crate) fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data[self.offset..self.offset + self.n * self.ld]
    }

    /// Column j (n values).
    pub(crate) fn col(&self, j: usize) -> &[f64] {
        &self.as_slice()[j * self.ld..j * self.ld + self.n]
    }

    /// Column j (n values), mutable.
    pub(crate) fn col_mut(&mut self, j: usize) -> &mut [f64] {
        let (ld, n) = (self.ld, self.n);
        &mut self.as_mut_slice()[j * ld..j * ld + n]
    }

    /// The entry at row i, column j.
    pub(crate) fn get(&self, i: usize, j: usize) -> f64 {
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

#[cfg(test)]
mod tests {
    use super::*;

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
}
