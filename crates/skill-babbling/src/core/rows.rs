//! [`Rows`]: a row-major (rows × cols) array, the form of every batch at the public boundary.

use crate::error::{Error, Result};
use serde::{Deserialize, Serialize};

/// A row-major array of `rows × cols` numbers: R targets of dimension M, R actions of
/// dimension N, K test targets. The same layout as a C-contiguous NumPy array of shape
/// `(rows, cols)`.
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
pub struct Rows {
    cols: usize,
    data: Vec<f64>,
}

impl Rows {
    /// Wraps row-major `data` with `cols` columns; fails unless `cols ≥ 1` divides its length.
    pub fn new(cols: usize, data: Vec<f64>) -> Result<Self> {
        if cols == 0 || !data.len().is_multiple_of(cols) {
            return Err(Error::setting(
                "row-major array length",
                data.len(),
                format!("a multiple of its {cols} column(s), with at least one column"),
            ));
        }
        Ok(Rows { cols, data })
    }

    /// `rows × cols` zeros.
    pub fn zeros(rows: usize, cols: usize) -> Self {
        Rows {
            cols,
            data: vec![0.0; rows * cols],
        }
    }

    /// An empty array whose rows will have `cols` columns.
    pub fn with_cols(cols: usize) -> Self {
        Rows {
            cols,
            data: Vec::new(),
        }
    }

    /// Stacks rows of equal length (`cols` is used when `rows` is empty).
    pub fn from_rows<R: AsRef<[f64]>>(cols: usize, rows: &[R]) -> Result<Self> {
        let mut out = Rows::with_cols(cols);
        for (i, r) in rows.iter().enumerate() {
            let r = r.as_ref();
            if r.len() != cols {
                return Err(Error::dimension(format!("row {i}"), cols, r.len()));
            }
            out.data.extend_from_slice(r);
        }
        Ok(out)
    }

    /// Appends a row; panics if it has the wrong length (a bug of the caller).
    pub fn push(&mut self, row: &[f64]) {
        assert_eq!(row.len(), self.cols, "row length");
        self.data.extend_from_slice(row);
    }

    /// Number of rows.
    pub fn rows(&self) -> usize {
        self.data.len().checked_div(self.cols).unwrap_or(0)
    }

    /// Number of columns.
    pub fn cols(&self) -> usize {
        self.cols
    }

    /// Whether there is no row.
    pub fn is_empty(&self) -> bool {
        self.data.is_empty()
    }

    /// Row `i`.
    pub fn row(&self, i: usize) -> &[f64] {
        &self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// Row `i`, mutable.
    pub fn row_mut(&mut self, i: usize) -> &mut [f64] {
        &mut self.data[i * self.cols..(i + 1) * self.cols]
    }

    /// The rows in order.
    pub fn iter(&self) -> std::slice::ChunksExact<'_, f64> {
        self.data.chunks_exact(self.cols.max(1))
    }

    /// All numbers, row-major.
    pub fn as_slice(&self) -> &[f64] {
        &self.data
    }

    /// All numbers, row-major, mutable.
    pub fn as_mut_slice(&mut self) -> &mut [f64] {
        &mut self.data
    }

    /// The numbers, row-major.
    pub fn into_vec(self) -> Vec<f64> {
        self.data
    }

    /// The rows as vectors (for code that wants nested vectors).
    pub fn to_vecs(&self) -> Vec<Vec<f64>> {
        self.iter().map(<[f64]>::to_vec).collect()
    }
}
