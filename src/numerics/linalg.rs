//! Linear algebra shared by the solvers: points with one more component, bordered
//! matrices, and the one place square systems are factorised ([`LinearSolver`]: dense LU
//! by default, a sparse LU for problems whose Jacobian is mostly zeros).

use nalgebra::{DMatrix, DVector};
use std::cell::{Cell, RefCell};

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

/// How square systems are factorised: the hook through which a problem with a sparse
/// Jacobian (a discretised differential equation: banded, bordered by a dense row and
/// column) avoids the O(n³) of dense LU. Set through
/// `NewtonBuilder::linear_solver` (or the continuation settings').
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum LinearSolver {
    /// LU with partial pivoting on the dense matrix (nalgebra): O(n³), for small or
    /// dense systems (the cell's eight unknowns).
    #[default]
    Dense,
    /// Sparse LU with partial pivoting after a fill-reducing ordering (rsparse, a port of
    /// CSparse), on the matrix's nonzeros: O(nonzeros) for banded systems.
    Sparse,
}

impl LinearSolver {
    /// The factors of `m`, `None` where it is singular.
    fn factorise(self, m: &DMatrix<f64>) -> Option<Factors> {
        match self {
            LinearSolver::Dense => Some(Factors::Dense(m.clone().lu())),
            LinearSolver::Sparse => SparseLu::new(m).map(Factors::Sparse),
        }
    }

    /// x with m x = rhs (`None` where m is singular or the result is not finite).
    pub fn solve(self, m: &DMatrix<f64>, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        self.factorise(m)?.solve(rhs)
    }
}

/// A factorised square matrix.
enum Factors {
    Dense(nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
    Sparse(SparseLu),
}

impl Factors {
    fn solve(&self, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        let x = match self {
            Factors::Dense(lu) => lu.solve(rhs)?,
            Factors::Sparse(lu) => lu.solve(rhs),
        };
        x.iter().all(|v| v.is_finite()).then_some(x)
    }
}

impl std::fmt::Debug for Factors {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(match self {
            Factors::Dense(_) => "Factors::Dense",
            Factors::Sparse(_) => "Factors::Sparse",
        })
    }
}

/// P A Q = L U of a sparse matrix.
struct SparseLu {
    n: usize,
    /// The fill-reducing column order Q.
    q: Option<Vec<isize>>,
    /// The pivoting's inverse row permutation.
    pinv: Option<Vec<isize>>,
    l: rsparse::data::Sprs<f64>,
    u: rsparse::data::Sprs<f64>,
}

impl SparseLu {
    /// The factors of the nonzeros of `m`; `None` where no pivot is left (singular).
    fn new(m: &DMatrix<f64>) -> Option<Self> {
        let n = m.nrows();
        let mut triplets = rsparse::data::Trpl::new();
        for (j, column) in m.column_iter().enumerate() {
            for (i, &v) in column.iter().enumerate() {
                if v != 0.0 {
                    triplets.append(i, j, v);
                }
            }
        }
        // (An empty matrix has no pivots; rsparse needs its size.)
        if triplets.x.is_empty() || !m.iter().all(|v| v.is_finite()) {
            return None;
        }
        triplets.m = n;
        triplets.n = n;
        let a = triplets.to_sprs();
        // Ordering 1: approximate minimum degree on A + Aᵀ (LU); pivot tolerance 1:
        // partial pivoting, as dense LU.
        let mut symbolic = rsparse::sqr(&a, 1, false);
        let numeric = rsparse::lu(&a, &mut symbolic, 1.0).ok()?;
        Some(SparseLu {
            n,
            q: symbolic.q,
            pinv: numeric.pinv,
            l: numeric.l,
            u: numeric.u,
        })
    }

    fn solve(&self, rhs: &DVector<f64>) -> DVector<f64> {
        let permuted = |p: &Option<Vec<isize>>, b: &[f64]| {
            let mut x = vec![0.0; self.n];
            for (k, &v) in b.iter().enumerate() {
                x[p.as_ref().map_or(k, |p| p[k] as usize)] = v;
            }
            x
        };
        // x = P b, L \ x, U \ x, then Q x.
        let mut x = permuted(&self.pinv, rhs.as_slice());
        rsparse::lsolve(&self.l, &mut x);
        rsparse::usolve(&self.u, &mut x);
        DVector::from_vec(permuted(&self.q, &x))
    }
}

/// The factorisation of the last matrix solved with, reused while the matrix stays the
/// same: a chord iteration, and the tangent that follows it, factor once.
#[derive(Debug, Default)]
pub struct LuCache {
    solver: LinearSolver,
    last: RefCell<Option<(DMatrix<f64>, Option<Factors>)>>,
    factorisations: Cell<u64>,
}

impl LuCache {
    /// A cache factorising with `solver`.
    pub fn new(solver: LinearSolver) -> Self {
        LuCache {
            solver,
            ..LuCache::default()
        }
    }

    /// x with m x = rhs (`None` where m is singular or the result is not finite).
    pub fn solve(&self, m: &DMatrix<f64>, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        let mut last = self.last.borrow_mut();
        if !matches!(&*last, Some((cached, _)) if cached == m) {
            self.factorisations.set(self.factorisations.get() + 1);
            *last = Some((m.clone(), self.solver.factorise(m)));
        }
        let (_, factors) = last.as_ref().expect("factorised above");
        factors.as_ref()?.solve(rhs)
    }

    /// LU factorisations made.
    pub fn factorisations(&self) -> u64 {
        self.factorisations.get()
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The sparse LU solves what the dense one solves, to rounding, on a bordered
    /// tridiagonal system like a discretised problem's corrector, and says singular
    /// where it is.
    #[test]
    fn sparse_and_dense_lu_agree_and_both_see_singular_matrices() {
        let n = 50;
        let mut m = DMatrix::zeros(n + 1, n + 1);
        for i in 0..n {
            m[(i, i)] = -2.0 + 0.01 * i as f64;
            if i > 0 {
                m[(i, i - 1)] = 1.0;
            }
            if i + 1 < n {
                m[(i, i + 1)] = 1.0;
            }
            m[(i, n)] = 0.3;
            m[(n, i)] = 1.0 / (1.0 + i as f64);
        }
        let rhs = DVector::from_fn(n + 1, |i, _| (i as f64).sin());
        let dense = LinearSolver::Dense.solve(&m, &rhs).unwrap();
        let sparse = LinearSolver::Sparse.solve(&m, &rhs).unwrap();
        assert!(
            (&dense - &sparse).amax() < 1e-12 * dense.amax(),
            "{}",
            (&dense - &sparse).amax()
        );
        assert!((&m * &sparse - &rhs).amax() < 1e-12);
        let mut singular = m.clone();
        singular.row_mut(3).fill(0.0);
        assert!(LinearSolver::Dense.solve(&singular, &rhs).is_none());
        assert!(LinearSolver::Sparse.solve(&singular, &rhs).is_none());
    }
}
