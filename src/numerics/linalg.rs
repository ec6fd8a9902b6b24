//! Linear algebra shared by the solvers: points with one more component, bordered
//! matrices, the one place square systems are factorised ([`LinearSolver`]: dense LU by
//! default, a sparse LU for problems whose Jacobian is mostly zeros), and the storage the
//! continuation keeps its chord Jacobians in ([`StoredMatrix`]: dense, or only the nonzeros
//! where the solver is sparse, so that no step of a large sparse problem touches n²
//! numbers).

use nalgebra::{DMatrix, DVector};
use std::cell::{Cell, RefCell};

/// (v, last): a vector with one more component, e.g. a point (x, p) of the branch.
pub fn append(v: &DVector<f64>, last: f64) -> DVector<f64> {
    let n = v.len();
    v.clone().insert_row(n, last)
}

/// [J; rowᵀ]: [F_x | F_p] bordered by a row.
pub fn bordered(j: &DMatrix<f64>, row: &DVector<f64>) -> DMatrix<f64> {
    let n = j.nrows();
    // One allocation and one copy: `insert_row` on a large matrix moves it twice.
    let mut full = DMatrix::zeros(n + 1, j.ncols());
    full.view_mut((0, 0), (n, j.ncols())).copy_from(j);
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
    /// The factors of `m`, `None` where it is singular, not square or empty.
    fn factorise(self, m: &StoredMatrix) -> Option<Factors> {
        match (self, m) {
            (_, StoredMatrix::Dense(d)) => self.factorise_dense(d),
            _ if m.nrows() == 0 || m.nrows() != m.ncols() => None,
            (LinearSolver::Dense, StoredMatrix::Sparse(s)) => {
                Some(Factors::Dense(s.to_dense().lu()))
            }
            (LinearSolver::Sparse, StoredMatrix::Sparse(s)) => {
                SparseLu::new(s).map(|lu| Factors::Sparse(Box::new(lu)))
            }
        }
    }

    /// [`LinearSolver::factorise`] of a dense matrix, without a stored copy of it.
    fn factorise_dense(self, d: &DMatrix<f64>) -> Option<Factors> {
        if d.nrows() == 0 || !d.is_square() {
            return None;
        }
        match self {
            LinearSolver::Dense => Some(Factors::Dense(d.clone().lu())),
            LinearSolver::Sparse => {
                SparseLu::new(&SparseMatrix::from_dense(d)).map(|lu| Factors::Sparse(Box::new(lu)))
            }
        }
    }

    /// x with m x = rhs (`None` where m is singular, not square, empty, or the result is
    /// not finite).
    pub fn solve(self, m: &DMatrix<f64>, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        self.factorise_dense(m)?.solve(rhs)
    }

    /// [`LinearSolver::solve`] with a stored matrix.
    pub fn solve_stored(self, m: &StoredMatrix, rhs: &DVector<f64>) -> Option<DVector<f64>> {
        self.factorise(m)?.solve(rhs)
    }

    /// `m` stored as this solver factorises it: as it is for dense LU, its nonzeros for
    /// the sparse one.
    pub fn store(self, m: DMatrix<f64>) -> StoredMatrix {
        match self {
            LinearSolver::Dense => StoredMatrix::Dense(m),
            LinearSolver::Sparse => StoredMatrix::Sparse(SparseMatrix::from_dense(&m)),
        }
    }
}

/// [m c; rᵀ 0] (with mᵀ for m where `transpose`), stored for `solver`: built entry by
/// entry from the dense m, without a dense copy where the solver is sparse.
pub fn bordered_square(
    m: &DMatrix<f64>,
    transpose: bool,
    column: &DVector<f64>,
    row: &DVector<f64>,
    solver: LinearSolver,
) -> StoredMatrix {
    let n = m.nrows();
    assert!(m.is_square(), "a bordered square of a square matrix");
    let entry = |i: usize, j: usize| if transpose { m[(j, i)] } else { m[(i, j)] };
    match solver {
        LinearSolver::Dense => {
            let mut a = DMatrix::zeros(n + 1, n + 1);
            if transpose {
                a.view_mut((0, 0), (n, n)).copy_from(&m.transpose());
            } else {
                a.view_mut((0, 0), (n, n)).copy_from(m);
            }
            a.view_mut((0, n), (n, 1)).copy_from(column);
            a.view_mut((n, 0), (1, n)).copy_from(&row.transpose());
            StoredMatrix::Dense(a)
        }
        LinearSolver::Sparse => {
            let mut s = SparseMatrix::empty(n + 1);
            for j in 0..n {
                let entries = (0..n).map(|i| (i, entry(i, j)));
                s.push_column(entries.chain(std::iter::once((n, row[j]))));
            }
            s.push_column(column.iter().copied().enumerate());
            StoredMatrix::Sparse(s)
        }
    }
}

/// A matrix as a solver keeps it between solves: dense, or its nonzeros. The operations
/// the continuation needs (bordering, extrapolation, products) keep a sparse matrix
/// sparse; a rank-one (Broyden) update makes it dense.
#[derive(Debug, Clone, PartialEq)]
pub enum StoredMatrix {
    /// Every entry.
    Dense(DMatrix<f64>),
    /// The nonzeros, by compressed columns.
    Sparse(SparseMatrix),
}

impl StoredMatrix {
    /// Rows.
    pub fn nrows(&self) -> usize {
        match self {
            StoredMatrix::Dense(d) => d.nrows(),
            StoredMatrix::Sparse(s) => s.nrows,
        }
    }

    /// Columns.
    pub fn ncols(&self) -> usize {
        match self {
            StoredMatrix::Dense(d) => d.ncols(),
            StoredMatrix::Sparse(s) => s.ncols,
        }
    }

    /// Every entry.
    pub fn to_dense(&self) -> DMatrix<f64> {
        match self {
            StoredMatrix::Dense(d) => d.clone(),
            StoredMatrix::Sparse(s) => s.to_dense(),
        }
    }

    /// [self; rowᵀ].
    pub fn bordered(&self, row: &DVector<f64>) -> StoredMatrix {
        match self {
            StoredMatrix::Dense(d) => StoredMatrix::Dense(bordered(d, row)),
            StoredMatrix::Sparse(s) => StoredMatrix::Sparse(s.bordered(row)),
        }
    }

    /// The first `k` rows.
    pub fn leading_rows(&self, k: usize) -> StoredMatrix {
        match self {
            StoredMatrix::Dense(d) => StoredMatrix::Dense(d.rows(0, k).into()),
            StoredMatrix::Sparse(s) => StoredMatrix::Sparse(s.leading_rows(k)),
        }
    }

    /// The first `k` columns.
    pub fn leading_columns(&self, k: usize) -> StoredMatrix {
        match self {
            StoredMatrix::Dense(d) => StoredMatrix::Dense(d.columns(0, k).into()),
            StoredMatrix::Sparse(s) => StoredMatrix::Sparse(s.leading_columns(k)),
        }
    }

    /// This matrix with its first columns replaced by `square`'s.
    pub fn with_leading_columns(&self, square: &StoredMatrix) -> StoredMatrix {
        match (self, square) {
            (StoredMatrix::Sparse(s), StoredMatrix::Sparse(q)) => {
                StoredMatrix::Sparse(s.with_leading_columns(q))
            }
            _ => {
                let mut d = self.to_dense();
                d.columns_mut(0, square.ncols())
                    .copy_from(&square.to_dense());
                StoredMatrix::Dense(d)
            }
        }
    }

    /// (1 − w) a + w b: the linear interpolation (extrapolation, for w outside [0, 1])
    /// of two matrices of the same shape.
    pub fn lerp(a: &StoredMatrix, b: &StoredMatrix, w: f64) -> StoredMatrix {
        match (a, b) {
            (StoredMatrix::Dense(a), StoredMatrix::Dense(b)) => {
                StoredMatrix::Dense(a + (b - a) * w)
            }
            (StoredMatrix::Sparse(a), StoredMatrix::Sparse(b)) => {
                StoredMatrix::Sparse(SparseMatrix::combination(a, 1.0 - w, b, w))
            }
            _ => {
                let (a, b) = (a.to_dense(), b.to_dense());
                StoredMatrix::Dense(&a + (&b - &a) * w)
            }
        }
    }

    /// self · v.
    pub fn mul_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        match self {
            StoredMatrix::Dense(d) => d * v,
            StoredMatrix::Sparse(s) => s.mul_vec(v),
        }
    }

    /// self + u vᵀ (dense from here on).
    pub fn rank_one_update(self, u: &DVector<f64>, v: &DVector<f64>) -> StoredMatrix {
        let mut d = match self {
            StoredMatrix::Dense(d) => d,
            StoredMatrix::Sparse(s) => s.to_dense(),
        };
        d += u * v.transpose();
        StoredMatrix::Dense(d)
    }
}

/// A matrix by compressed columns: the row indices (ascending) and values of column j
/// are `rows[starts[j]..starts[j + 1]]` and `values[..]`. Exact zeros are not stored.
#[derive(Debug, Clone, PartialEq)]
pub struct SparseMatrix {
    nrows: usize,
    ncols: usize,
    starts: Vec<usize>,
    rows: Vec<usize>,
    values: Vec<f64>,
}

impl SparseMatrix {
    /// The nonzeros of `m`.
    pub fn from_dense(m: &DMatrix<f64>) -> Self {
        let mut s = SparseMatrix::empty(m.nrows());
        for column in m.column_iter() {
            s.push_column(column.iter().copied().enumerate());
        }
        s
    }

    /// No columns yet, `nrows` rows.
    fn empty(nrows: usize) -> Self {
        SparseMatrix {
            nrows,
            ncols: 0,
            starts: vec![0],
            rows: Vec::new(),
            values: Vec::new(),
        }
    }

    /// Append a column from its (row, value) pairs in ascending rows (zeros dropped).
    fn push_column(&mut self, entries: impl Iterator<Item = (usize, f64)>) {
        for (i, v) in entries {
            if v != 0.0 {
                self.rows.push(i);
                self.values.push(v);
            }
        }
        self.starts.push(self.rows.len());
        self.ncols += 1;
    }

    /// Column j's (row, value) pairs.
    fn column(&self, j: usize) -> impl Iterator<Item = (usize, f64)> + '_ {
        let range = self.starts[j]..self.starts[j + 1];
        self.rows[range.clone()]
            .iter()
            .copied()
            .zip(self.values[range].iter().copied())
    }

    /// Nonzeros stored.
    pub fn nonzeros(&self) -> usize {
        self.values.len()
    }

    /// Every entry.
    pub fn to_dense(&self) -> DMatrix<f64> {
        let mut d = DMatrix::zeros(self.nrows, self.ncols);
        for j in 0..self.ncols {
            for (i, v) in self.column(j) {
                d[(i, j)] = v;
            }
        }
        d
    }

    fn bordered(&self, row: &DVector<f64>) -> Self {
        assert_eq!(row.len(), self.ncols, "a border row of the matrix's width");
        let mut s = SparseMatrix::empty(self.nrows + 1);
        for j in 0..self.ncols {
            s.push_column(self.column(j).chain(std::iter::once((self.nrows, row[j]))));
        }
        s
    }

    fn leading_rows(&self, k: usize) -> Self {
        assert!(k <= self.nrows, "{k} leading rows of {}", self.nrows);
        let mut s = SparseMatrix::empty(k);
        for j in 0..self.ncols {
            s.push_column(self.column(j).filter(|&(i, _)| i < k));
        }
        s
    }

    fn leading_columns(&self, k: usize) -> Self {
        assert!(k <= self.ncols, "{k} leading columns of {}", self.ncols);
        let mut s = SparseMatrix::empty(self.nrows);
        for j in 0..k {
            s.push_column(self.column(j));
        }
        s
    }

    fn with_leading_columns(&self, square: &SparseMatrix) -> Self {
        assert!(
            square.nrows == self.nrows && square.ncols <= self.ncols,
            "leading columns of another shape"
        );
        let mut s = SparseMatrix::empty(self.nrows);
        for j in 0..self.ncols {
            if j < square.ncols {
                s.push_column(square.column(j));
            } else {
                s.push_column(self.column(j));
            }
        }
        s
    }

    /// wa a + wb b, column by column (a merge of the ascending row indices).
    fn combination(a: &SparseMatrix, wa: f64, b: &SparseMatrix, wb: f64) -> Self {
        assert!(
            (a.nrows, a.ncols) == (b.nrows, b.ncols),
            "a combination of matrices of two shapes"
        );
        let mut s = SparseMatrix::empty(a.nrows);
        for j in 0..a.ncols {
            let (mut ca, mut cb) = (a.column(j).peekable(), b.column(j).peekable());
            let mut merged = Vec::new();
            loop {
                let entry = match (ca.peek().copied(), cb.peek().copied()) {
                    (Some((ia, va)), Some((ib, vb))) if ia == ib => {
                        ca.next();
                        cb.next();
                        (ia, wa * va + wb * vb)
                    }
                    (Some((ia, va)), Some((ib, _))) if ia < ib => {
                        ca.next();
                        (ia, wa * va)
                    }
                    (_, Some((ib, vb))) => {
                        cb.next();
                        (ib, wb * vb)
                    }
                    (Some((ia, va)), None) => {
                        ca.next();
                        (ia, wa * va)
                    }
                    (None, None) => break,
                };
                merged.push(entry);
            }
            s.push_column(merged.into_iter());
        }
        s
    }

    fn mul_vec(&self, v: &DVector<f64>) -> DVector<f64> {
        let mut out = DVector::zeros(self.nrows);
        for j in 0..self.ncols {
            for (i, a) in self.column(j) {
                out[i] += a * v[j];
            }
        }
        out
    }
}

/// A factorised square matrix.
enum Factors {
    Dense(nalgebra::LU<f64, nalgebra::Dyn, nalgebra::Dyn>),
    Sparse(Box<SparseLu>),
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

/// P A Q = L U of a sparse matrix, with A kept for a step of iterative refinement.
struct SparseLu {
    n: usize,
    /// A itself.
    a: SparseMatrix,
    /// The fill-reducing column order Q.
    q: Option<Vec<isize>>,
    /// The pivoting's inverse row permutation.
    pinv: Option<Vec<isize>>,
    l: rsparse::data::Sprs<f64>,
    u: rsparse::data::Sprs<f64>,
}

/// Threshold partial pivoting: the diagonal pivot is kept unless it is this many times
/// smaller than the largest entry of its column (UMFPACK's and MATLAB's default). Plain
/// partial pivoting (1) swaps the dense border row of a continuation's bordered matrix in
/// wherever its entries, growing along the elimination, overtake the diagonal, and each
/// swap fills a dense row of U: at N = 1000 Bratu's factors had 36 times the nonzeros of
/// the matrix with 1, 13 times with 0.1.
const PIVOT_TOLERANCE: f64 = 0.1;

impl SparseLu {
    /// The factors of `m`; `None` where no pivot is left (singular).
    fn new(m: &SparseMatrix) -> Option<Self> {
        let n = m.nrows;
        // (An empty matrix has no pivots; rsparse needs its size.)
        if m.values.is_empty() || !m.values.iter().all(|v| v.is_finite()) {
            return None;
        }
        let a = rsparse::data::Sprs {
            nzmax: m.values.len(),
            m: m.nrows,
            n: m.ncols,
            p: m.starts.iter().map(|&k| k as isize).collect(),
            i: m.rows.clone(),
            x: m.values.clone(),
        };
        // Ordering 1: approximate minimum degree on A + Aᵀ (LU).
        let mut symbolic = rsparse::sqr(&a, 1, false);
        let numeric = rsparse::lu(&a, &mut symbolic, PIVOT_TOLERANCE).ok()?;
        Some(SparseLu {
            n,
            a: m.clone(),
            q: symbolic.q,
            pinv: numeric.pinv,
            l: numeric.l,
            u: numeric.u,
        })
    }

    /// x with A x = rhs, with one step of iterative refinement: threshold pivoting (see
    /// [`PIVOT_TOLERANCE`]) trades some of partial pivoting's accuracy for sparsity, and
    /// the refinement, one product and one more pair of triangular solves, wins it back.
    fn solve(&self, rhs: &DVector<f64>) -> DVector<f64> {
        let x = self.solve_once(rhs);
        let residual = rhs - self.a.mul_vec(&x);
        let correction = self.solve_once(&residual);
        if correction.iter().all(|v| v.is_finite()) {
            x + correction
        } else {
            x
        }
    }

    fn solve_once(&self, rhs: &DVector<f64>) -> DVector<f64> {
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
    last: RefCell<Option<(StoredMatrix, Option<Factors>)>>,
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
    pub fn solve(&self, m: &StoredMatrix, rhs: &DVector<f64>) -> Option<DVector<f64>> {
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
    /// A bordered tridiagonal matrix with a few exact zeros on its band, as a
    /// discretised problem's [F_x | F_p] gives.
    fn banded(n: usize) -> DMatrix<f64> {
        DMatrix::from_fn(n, n + 1, |i, j| match (i, j) {
            _ if j == n => 0.1 + 0.01 * i as f64,
            _ if i == j => -2.0 + 0.001 * i as f64,
            _ if i.abs_diff(j) == 1 && i % 5 != 0 => 1.0 + 0.01 * j as f64,
            _ => 0.0,
        })
    }

    /// Every operation on a sparse stored matrix gives the dense result exactly (they
    /// move entries or combine two of them, in the same arithmetic).
    #[test]
    fn stored_matrix_operations_agree_with_the_dense_ones_entry_for_entry() {
        let n = 12;
        let (a, b) = (banded(n), banded(n).map(|v| 1.5 * v - 0.25 * v * v));
        let row = DVector::from_fn(
            n + 1,
            |i, _| if i == 3 { 0.0 } else { 0.5 - 0.03 * i as f64 },
        );
        let v = DVector::from_fn(n + 1, |i, _| (i as f64).cos());
        let (sa, sb) = (
            LinearSolver::Sparse.store(a.clone()),
            LinearSolver::Sparse.store(b.clone()),
        );
        let (da, db) = (
            StoredMatrix::Dense(a.clone()),
            StoredMatrix::Dense(b.clone()),
        );
        assert!(matches!(sa, StoredMatrix::Sparse(ref s) if s.nonzeros() < (3 * n) + n));
        assert_eq!(sa.to_dense(), a);
        assert_eq!(sa.bordered(&row).to_dense(), da.bordered(&row).to_dense());
        assert_eq!(sa.leading_rows(7).to_dense(), da.leading_rows(7).to_dense());
        assert_eq!(
            sa.leading_columns(n).to_dense(),
            da.leading_columns(n).to_dense()
        );
        let square = LinearSolver::Sparse.store(b.columns(0, n).into());
        let replaced = sa.with_leading_columns(&square).to_dense();
        assert_eq!(
            replaced,
            da.with_leading_columns(&StoredMatrix::Dense(b.columns(0, n).into()))
                .to_dense()
        );
        assert_eq!(replaced.column(n), a.column(n));
        for w in [0.0, 0.3, 1.0, 1.7] {
            let (sparse, dense) = (
                StoredMatrix::lerp(&sa, &sb, w),
                StoredMatrix::lerp(&da, &db, w),
            );
            assert!(
                (sparse.to_dense() - dense.to_dense()).amax() <= 1e-15,
                "w = {w}"
            );
        }
        assert!((sa.mul_vec(&v) - &a * &v).amax() <= 1e-15);
        let u = DVector::from_fn(n, |i, _| 1.0 / (1.0 + i as f64));
        let updated = sa.clone().rank_one_update(&u, &v);
        assert!(matches!(updated, StoredMatrix::Dense(_)));
        assert_eq!(updated.to_dense(), &a + &u * v.transpose());
        // The fold condition's bordered squares, with and without the transpose.
        let fx: DMatrix<f64> = a.columns(0, n).into();
        let (c, r) = (row.rows(0, n).into_owned(), v.rows(0, n).into_owned());
        for transpose in [false, true] {
            let dense = bordered_square(&fx, transpose, &c, &r, LinearSolver::Dense);
            let sparse = bordered_square(&fx, transpose, &c, &r, LinearSolver::Sparse);
            assert!(matches!(sparse, StoredMatrix::Sparse(_)));
            assert_eq!(sparse.to_dense(), dense.to_dense());
        }
    }

    /// Threshold pivoting keeps the factors of a continuation's bordered matrix sparse
    /// and its solution accurate where the border row, growing along the elimination,
    /// overtakes the diagonal: the 1-D Laplacian's modified pivots tend to 1, and a border
    /// row of constant entries accumulates to O(N) (with plain partial pivoting every
    /// swap into it fills a dense row of U).
    #[test]
    fn the_sparse_lu_of_a_bordered_laplacian_stays_sparse_and_accurate() {
        let n = 400;
        let mut m = DMatrix::zeros(n + 1, n + 1);
        for i in 0..n {
            m[(i, i)] = -2.0;
            if i > 0 {
                m[(i, i - 1)] = 1.0;
            }
            if i + 1 < n {
                m[(i, i + 1)] = 1.0;
            }
            m[(i, n)] = 1e-3;
            m[(n, i)] = 0.05;
        }
        let stored = LinearSolver::Sparse.store(m.clone());
        let StoredMatrix::Sparse(s) = &stored else {
            panic!("stored dense")
        };
        let lu = SparseLu::new(s).expect("nonsingular");
        let fill = lu.l.p[n + 1] + lu.u.p[n + 1];
        assert!(
            fill < 6 * s.nonzeros() as isize,
            "{fill} nonzeros in L and U for {}",
            s.nonzeros()
        );
        let rhs = DVector::from_fn(n + 1, |i, _| (0.1 * i as f64).sin());
        let x = lu.solve(&rhs);
        let dense = LinearSolver::Dense.solve(&m, &rhs).unwrap();
        assert!((&m * &x - &rhs).amax() < 1e-12 * dense.amax());
        assert!(
            (&x - &dense).amax() < 1e-10 * dense.amax(),
            "{}",
            (&x - &dense).amax()
        );
    }
    /// Where threshold pivoting keeps diagonals ten times smaller than their columns'
    /// largest entries, the step of iterative refinement brings the sparse solution to
    /// the dense LU's accuracy or better (without it, four times worse on this matrix).
    #[test]
    fn iterative_refinement_wins_back_what_threshold_pivoting_costs() {
        let n = 20;
        let mut m = DMatrix::from_fn(n, n, |i, j| ((7 * i + 3 * j) as f64).sin());
        for j in 0..n {
            let largest = m.column(j).amax();
            m[(j, j)] = 0.11 * largest;
        }
        let truth = DVector::from_fn(n, |i, _| 1.0 + 0.1 * i as f64);
        let rhs = &m * &truth;
        let error = |x: DVector<f64>| (x - &truth).amax();
        let dense = error(LinearSolver::Dense.solve(&m, &rhs).unwrap());
        let sparse = error(LinearSolver::Sparse.solve(&m, &rhs).unwrap());
        assert!(sparse <= 2.0 * dense, "{sparse:e} against {dense:e}");
    }
}
