//! Matrices of the JSON fixtures, stored as lists of rows. Included by path (`#[path]`) by the
//! tests that read them, without the rest of `common` (whose allocator counts allocations).

use nalgebra::DMatrix;
use serde_json::Value;

/// A fixture matrix (a list of rows; empty for `[]`).
pub fn matrix(v: &Value) -> DMatrix<f64> {
    let rows: Vec<Vec<f64>> = serde_json::from_value(v.clone()).expect("matrix as list of rows");
    let ncols = rows.first().map_or(0, Vec::len);
    DMatrix::from_fn(rows.len(), ncols, |i, j| rows[i][j])
}
