//! Small linear-algebra pieces shared by the solvers: points with one more component,
//! bordered matrices.

use nalgebra::{DMatrix, DVector};

/// (v, last): a vector with one more component, e.g. a point (x, p) of the branch.
pub fn append(v: &DVector<f64>, last: f64) -> DVector<f64> {
    let n = v.len();
    v.clone().insert_row(n, last)
}

/// [J; rowᵀ]: [F_x | F_p] bordered by a row.
pub fn bordered(j: DMatrix<f64>, row: &DVector<f64>) -> DMatrix<f64> {
    let n = j.nrows();
    let mut full = j.insert_row(n, 0.0);
    full.row_mut(n).copy_from(&row.transpose());
    full
}
