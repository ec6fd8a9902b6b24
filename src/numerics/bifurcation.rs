//! Tracking a codimension-one condition of a one-parameter family in a second parameter:
//! the zero of a test function ([`ZeroCurve`], e.g. the saturation kink) or a fold
//! ([`FoldCurve`], the minimally augmented system). Both are one [`Augmented`] problem, F = 0
//! plus one [`AugmentingEquation`], a [`ContinuationProblem`] in the unknowns (x, a) with the
//! second parameter b as continuation parameter, so the pseudo-arclength continuation, its
//! step control, marks and events serve unchanged.

use super::error::{Error, Result};
use super::linalg::{append, bordered_square, LinearSolver};
use super::newton::{self, NewtonSettings, SquareSystem};
use super::problem::{ContinuationProblem, Freezable, Frozen, Monitor};
use nalgebra::{DMatrix, DVector};
use std::cell::RefCell;

/// F(x; a, b) = 0 with n unknowns and two parameters.
pub trait TwoParameterProblem {
    /// Number of unknowns n.
    fn dim(&self) -> usize;
    /// F(x; a, b).
    fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>>;
    /// F and [F_x | F_a | F_b] (n × (n + 2)); central differences by default.
    fn jacobian(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        plane_differences(x, a, b, |x, a, b| self.residual(x, a, b))
    }
    /// The declared monitors (see [`ContinuationProblem::monitors`]; an affine row is
    /// not carried over to a tracked curve, whose unknowns differ).
    fn monitors(&self) -> Vec<Monitor> {
        Vec::new()
    }
    /// Their values (see [`ContinuationProblem::monitor_values`]).
    fn monitor_values(&self, _x: &DVector<f64>, _a: f64, _b: f64) -> Result<Vec<f64>> {
        Ok(Vec::new())
    }
    /// The problem's discretisation where it adapts to the point (see [`Freezable`]).
    fn freezable(&self) -> Option<&dyn FreezablePlane> {
        None
    }
}

/// [`Freezable`] for a two-parameter problem.
pub trait FreezablePlane {
    /// The problem on the discretisation adapted at (x; a, b), frozen.
    fn freeze(&self, x: &DVector<f64>, a: f64, b: f64) -> Option<Box<dyn FrozenPlane + '_>>;
}

/// [`Frozen`] for a two-parameter problem.
pub trait FrozenPlane {
    /// F(x; a, b) on the frozen discretisation.
    fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>>;
    /// F and [F_x | F_a | F_b] on it (central differences by default).
    fn jacobian(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        plane_differences(x, a, b, |x, a, b| self.residual(x, a, b))
    }
    /// The problem's own residual at the point it was frozen at, where at hand (see
    /// [`Frozen::residual_at_freeze`]).
    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        None
    }
}

/// F and [F_x | F_a | F_b] by central differences of `residual` at (x; a, b) (step
/// ε^⅓ max(|v|, 1) per component, error O(ε^⅔)): a fold condition is built on this
/// Jacobian, and forward differences (error O(√ε)) would leave it a noise floor above
/// the Newton tolerance.
fn plane_differences(
    x: &DVector<f64>,
    a: f64,
    b: f64,
    residual: impl Fn(&DVector<f64>, f64, f64) -> Result<DVector<f64>>,
) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let f = residual(x, a, b)?;
    let n = x.len();
    let step = |v: f64| f64::EPSILON.cbrt() * v.abs().max(1.0);
    let mut jac = DMatrix::zeros(f.len(), n + 2);
    let mut z = x.clone().insert_rows(n, 2, 0.0);
    (z[n], z[n + 1]) = (a, b);
    let at = |z: &DVector<f64>| residual(&z.rows(0, n).into(), z[n], z[n + 1]);
    for k in 0..n + 2 {
        let (v, h) = (z[k], step(z[k]));
        z[k] = v + h;
        let up = at(&z)?;
        z[k] = v - h;
        let down = at(&z)?;
        z[k] = v;
        jac.set_column(k, &((up - down) / (2.0 * h)));
    }
    Ok((f, jac))
}

/// The equations of a two-parameter problem a solve iterates on: the problem itself, or
/// the problem frozen on one discretisation.
#[derive(Clone, Copy)]
pub enum Plane<'a> {
    /// The problem.
    Problem(&'a dyn TwoParameterProblem),
    /// A frozen discretisation of it.
    Frozen(&'a dyn FrozenPlane),
}

impl Plane<'_> {
    /// F(x; a, b).
    pub fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>> {
        match self {
            Plane::Problem(q) => q.residual(x, a, b),
            Plane::Frozen(q) => q.residual(x, a, b),
        }
    }
    /// F and [F_x | F_a | F_b].
    pub fn jacobian(
        &self,
        x: &DVector<f64>,
        a: f64,
        b: f64,
    ) -> Result<(DVector<f64>, DMatrix<f64>)> {
        match self {
            Plane::Problem(q) => q.jacobian(x, a, b),
            Plane::Frozen(q) => q.jacobian(x, a, b),
        }
    }
}

fn split(z: &DVector<f64>, n: usize) -> (DVector<f64>, f64) {
    (z.rows(0, n).into(), z[n])
}

/// A scalar equation that augments F = 0 to fix the free parameter a: its value and its
/// gradient row over (x, a, b), given F's Jacobian at the point.
pub trait AugmentingEquation {
    /// Whether [`AugmentingEquation::value`] reads F's Jacobian (otherwise it gets an empty
    /// matrix, and a residual costs no Jacobian).
    const NEEDS_JACOBIAN: bool;
    /// The equation's value at (x, a, b); `jac` is [F_x | F_a | F_b] there.
    fn value(
        &self,
        plane: Plane<'_>,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        jac: &DMatrix<f64>,
    ) -> Result<f64>;
    /// Its gradient over (x, a, b) (length n + 2).
    fn gradient(
        &self,
        plane: Plane<'_>,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        jac: &DMatrix<f64>,
    ) -> Result<DVector<f64>>;
}

/// F(x; a, b) = 0 and one augmenting equation, as a [`ContinuationProblem`] in (x, a)
/// with b as its parameter. Monitors and freezing are the underlying problem's.
pub struct Augmented<'a, E> {
    /// The two-parameter problem.
    pub problem: &'a dyn TwoParameterProblem,
    /// The extra equation.
    pub equation: E,
}

/// [F; g] at z = (x, a) and b on `plane`.
fn augmented_residual<E: AugmentingEquation>(
    plane: Plane<'_>,
    equation: &E,
    n: usize,
    z: &DVector<f64>,
    b: f64,
) -> Result<DVector<f64>> {
    let (x, a) = split(z, n);
    let (f, j) = if E::NEEDS_JACOBIAN {
        plane.jacobian(&x, a, b)?
    } else {
        (plane.residual(&x, a, b)?, DMatrix::zeros(0, 0))
    };
    Ok(append(&f, equation.value(plane, &x, a, b, &j)?))
}

/// [F; g] and its Jacobian over (x, a | b) at z = (x, a) and b on `plane`.
fn augmented_jacobian<E: AugmentingEquation>(
    plane: Plane<'_>,
    equation: &E,
    n: usize,
    z: &DVector<f64>,
    b: f64,
) -> Result<(DVector<f64>, DMatrix<f64>)> {
    let (x, a) = split(z, n);
    let (f, j) = plane.jacobian(&x, a, b)?;
    let g = equation.value(plane, &x, a, b, &j)?;
    let row = equation.gradient(plane, &x, a, b, &j)?;
    let mut full = j.insert_row(n, 0.0);
    full.row_mut(n).copy_from(&row.transpose());
    Ok((append(&f, g), full))
}

impl<E: AugmentingEquation> ContinuationProblem for Augmented<'_, E> {
    fn dim(&self) -> usize {
        self.problem.dim() + 1
    }
    fn residual(&self, z: &DVector<f64>, b: f64) -> Result<DVector<f64>> {
        let plane = Plane::Problem(self.problem);
        augmented_residual(plane, &self.equation, self.problem.dim(), z, b)
    }
    fn jacobian(&self, z: &DVector<f64>, b: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let plane = Plane::Problem(self.problem);
        augmented_jacobian(plane, &self.equation, self.problem.dim(), z, b)
    }
    fn monitors(&self) -> Vec<Monitor> {
        let mut monitors = self.problem.monitors();
        for m in &mut monitors {
            m.row = None;
        }
        monitors
    }
    fn monitor_values(&self, z: &DVector<f64>, b: f64) -> Result<Vec<f64>> {
        let (x, a) = split(z, self.problem.dim());
        self.problem.monitor_values(&x, a, b)
    }
    fn freezable(&self) -> Option<&dyn Freezable> {
        self.problem.freezable().map(|_| self as &dyn Freezable)
    }
}

impl<E: AugmentingEquation> Freezable for Augmented<'_, E> {
    fn freeze(&self, z: &DVector<f64>, b: f64) -> Option<Box<dyn Frozen + '_>> {
        let n = self.problem.dim();
        let (x, a) = split(z, n);
        let plane = self.problem.freezable()?.freeze(&x, a, b)?;
        Some(Box::new(FrozenAugmented {
            plane,
            equation: &self.equation,
            n,
            at: (x, a, b),
        }))
    }
}

/// [`Augmented`] on a frozen discretisation of its problem.
struct FrozenAugmented<'a, E> {
    plane: Box<dyn FrozenPlane + 'a>,
    equation: &'a E,
    n: usize,
    /// The point (x; a, b) it was frozen at.
    at: (DVector<f64>, f64, f64),
}

impl<E: AugmentingEquation> Frozen for FrozenAugmented<'_, E> {
    fn residual(&self, z: &DVector<f64>, b: f64) -> Result<DVector<f64>> {
        let plane = Plane::Frozen(self.plane.as_ref());
        augmented_residual(plane, self.equation, self.n, z, b)
    }
    fn jacobian(&self, z: &DVector<f64>, b: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let plane = Plane::Frozen(self.plane.as_ref());
        augmented_jacobian(plane, self.equation, self.n, z, b)
    }
    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        // An equation built on the Jacobian would have to compute one there.
        if E::NEEDS_JACOBIAN {
            return None;
        }
        let f = self.plane.residual_at_freeze()?;
        let (x, a, b) = &self.at;
        let plane = Plane::Frozen(self.plane.as_ref());
        let g = self
            .equation
            .value(plane, x, *a, *b, &DMatrix::zeros(0, 0))
            .ok()?;
        Some(append(&f, g))
    }
}

/// g(x, a, b) = 0 for a cheap (e.g. algebraic) test function g, its gradient by forward
/// differences: e.g. the saturation kink ρ̄_B − ρ̄_l = 0.
pub struct TestFunction<G>(pub G);

impl<G> AugmentingEquation for TestFunction<G>
where
    G: Fn(&DVector<f64>, f64, f64) -> f64,
{
    const NEEDS_JACOBIAN: bool = false;
    fn value(
        &self,
        _: Plane<'_>,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        _: &DMatrix<f64>,
    ) -> Result<f64> {
        Ok((self.0)(x, a, b))
    }
    fn gradient(
        &self,
        _: Plane<'_>,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        _: &DMatrix<f64>,
    ) -> Result<DVector<f64>> {
        let n = x.len();
        let g0 = (self.0)(x, a, b);
        Ok(DVector::from_fn(n + 2, |k, _| {
            let (mut xk, mut ak, mut bk) = (x.clone(), a, b);
            let value = if k < n {
                x[k]
            } else if k == n {
                a
            } else {
                b
            };
            let h = 1e-7 * value.abs().max(1e-2);
            match k {
                _ if k < n => xk[k] += h,
                _ if k == n => ak += h,
                _ => bk += h,
            }
            ((self.0)(&xk, ak, bk) - g0) / h
        }))
    }
}

/// The curve where a test function vanishes on F = 0.
pub type ZeroCurve<'a, G> = Augmented<'a, TestFunction<G>>;

impl<'a, G> ZeroCurve<'a, G> {
    /// The curve g = 0 of `problem`.
    pub fn new(problem: &'a dyn TwoParameterProblem, test: G) -> Self {
        Augmented {
            problem,
            equation: TestFunction(test),
        }
    }
}

/// The fold condition of the minimally augmented system: g(x; a, b) = 0 where
/// [F_x β; γᵀ 0] (v, g) = (0, 1) with fixed bordering vectors β, γ (the left and right
/// null vectors of F_x at the starting fold). g vanishes exactly where F_x is singular. Its
/// gradient is g_z = −wᵀ (∂_z F_x) v with w from the transposed bordered system, and
/// (∂_z F_x) v is the derivative of [F_x | F_a | F_b] along v, taken by one extra Jacobian
/// at x + εv.
pub struct FoldCondition {
    beta: DVector<f64>,
    gamma: DVector<f64>,
    /// Step of the directional difference of the Jacobian.
    pub epsilon: f64,
    /// How its bordered systems are factorised.
    pub solver: LinearSolver,
}

impl FoldCondition {
    fn bordered(&self, fx: &DMatrix<f64>, transpose: bool) -> Result<(DVector<f64>, f64)> {
        let n = fx.nrows();
        let (col, row) = if transpose {
            (&self.gamma, &self.beta)
        } else {
            (&self.beta, &self.gamma)
        };
        let a = bordered_square(fx, transpose, col, row, self.solver);
        let mut rhs = DVector::zeros(n + 1);
        rhs[n] = 1.0;
        let s = self
            .solver
            .solve_stored(&a, &rhs)
            .ok_or(Error::Singular("bordered system"))?;
        Ok((s.rows(0, n).into(), s[n]))
    }
}

impl AugmentingEquation for FoldCondition {
    const NEEDS_JACOBIAN: bool = true;
    fn value(
        &self,
        _: Plane<'_>,
        x: &DVector<f64>,
        _a: f64,
        _b: f64,
        jac: &DMatrix<f64>,
    ) -> Result<f64> {
        Ok(self.bordered(&jac.columns(0, x.len()).into(), false)?.1)
    }
    fn gradient(
        &self,
        plane: Plane<'_>,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        jac: &DMatrix<f64>,
    ) -> Result<DVector<f64>> {
        let fx: DMatrix<f64> = jac.columns(0, x.len()).into();
        let (v, _) = self.bordered(&fx, false)?;
        let (w, _) = self.bordered(&fx, true)?;
        let (_, moved) = plane.jacobian(&(x + &v * self.epsilon), a, b)?;
        Ok(-((moved - jac) / self.epsilon).transpose() * w)
    }
}

/// The fold curve by the minimally augmented system.
pub type FoldCurve<'a> = Augmented<'a, FoldCondition>;

impl<'a> FoldCurve<'a> {
    /// Bordering from the null vectors of F_x at (x, a, b), a point at (or near) a fold.
    pub fn new(
        problem: &'a dyn TwoParameterProblem,
        x: &DVector<f64>,
        a: f64,
        b: f64,
    ) -> Result<Self> {
        Self::with_solver(problem, x, a, b, LinearSolver::Dense)
    }

    /// [`FoldCurve::new`], its systems factorised with `solver`.
    pub fn with_solver(
        problem: &'a dyn TwoParameterProblem,
        x: &DVector<f64>,
        a: f64,
        b: f64,
        solver: LinearSolver,
    ) -> Result<Self> {
        let n = problem.dim();
        let (_, j) = problem.jacobian(x, a, b)?;
        let fx: DMatrix<f64> = j.columns(0, n).into();
        let (beta, gamma) = null_vectors(&fx, solver)?;
        Ok(Augmented {
            problem,
            equation: FoldCondition {
                beta,
                gamma,
                epsilon: 1e-6,
                solver,
            },
        })
    }
}

/// Approximate left and right null vectors of a (nearly) singular square matrix: one step
/// of inverse iteration each from the LU factorisation (an SVD where the matrix is exactly
/// singular). One factorisation instead of an SVD matters for large systems.
fn null_vectors(fx: &DMatrix<f64>, solver: LinearSolver) -> Result<(DVector<f64>, DVector<f64>)> {
    let n = fx.nrows();
    // A start with no special direction.
    let start = DVector::from_fn(n, |k, _| 1.0 + 0.1 * ((k * 7 % 11) as f64));
    let right = solver.solve(fx, &start);
    let left = solver.solve(&fx.transpose(), &start);
    let finite = |v: &DVector<f64>| v.iter().all(|x| x.is_finite()) && v.norm() > 0.0;
    match (left, right) {
        (Some(l), Some(r)) if finite(&l) && finite(&r) => Ok((l.normalize(), r.normalize())),
        _ => {
            if !fx.iter().all(|v| v.is_finite()) {
                return Err(Error::Singular("matrix with entries that are not finite"));
            }
            let svd = fx
                .clone()
                .try_svd(
                    true,
                    true,
                    f64::EPSILON,
                    crate::numerics::newton::SVD_ITERATIONS,
                )
                .ok_or(Error::Singular("matrix whose SVD did not converge"))?;
            let k = svd.singular_values.imin();
            let u = svd.u.ok_or(Error::Singular("matrix whose SVD failed"))?;
            let vt = svd.v_t.ok_or(Error::Singular("matrix whose SVD failed"))?;
            Ok((u.column(k).into(), vt.row(k).transpose()))
        }
    }
}

/// A one-parameter problem seen as a two-parameter one whose second parameter does
/// nothing: the form in which a fold of a branch is refined.
pub struct OneParameter<'a> {
    problem: &'a dyn ContinuationProblem,
    /// The last Jacobian and the point it was taken at: the fold condition's residual
    /// needs F_x, and its Jacobian needs it again at the same point (a differenced
    /// Jacobian costs n + 1 residuals).
    last: RefCell<Option<KeptJacobian>>,
}

/// (x, a, F, [F_x | F_a | 0]) at the last point differentiated.
type KeptJacobian = (DVector<f64>, f64, DVector<f64>, DMatrix<f64>);

impl<'a> OneParameter<'a> {
    /// `problem` with a second parameter that does nothing.
    pub fn new(problem: &'a dyn ContinuationProblem) -> Self {
        OneParameter {
            problem,
            last: RefCell::new(None),
        }
    }
}

impl TwoParameterProblem for OneParameter<'_> {
    fn dim(&self) -> usize {
        self.problem.dim()
    }
    fn residual(&self, x: &DVector<f64>, a: f64, _b: f64) -> Result<DVector<f64>> {
        self.problem.residual(x, a)
    }
    fn jacobian(&self, x: &DVector<f64>, a: f64, _b: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        if let Some((at, at_a, f, j)) = &*self.last.borrow() {
            if at == x && *at_a == a {
                return Ok((f.clone(), j.clone()));
            }
        }
        // The fold condition's gradient differences this Jacobian: the exact one, where
        // the problem has it.
        let (f, j) = self.problem.exact_jacobian(x, a)?;
        // [F_x | F_a | 0]: F_b vanishes.
        let mut padded = DMatrix::zeros(j.nrows(), j.ncols() + 1);
        padded.columns_mut(0, j.ncols()).copy_from(&j);
        *self.last.borrow_mut() = Some((x.clone(), a, f.clone(), padded.clone()));
        Ok((f, padded))
    }
}

/// The augmented problem at a fixed b as a square system in (x, a), its last equation
/// divided by `scale`.
struct AtFixed<'a, E> {
    curve: &'a Augmented<'a, E>,
    b: f64,
    scale: f64,
}

impl<E: AugmentingEquation> SquareSystem for AtFixed<'_, E> {
    fn residual(&self, z: &DVector<f64>) -> Result<DVector<f64>> {
        let mut r = self.curve.residual(z, self.b)?;
        let last = r.len() - 1;
        r[last] /= self.scale;
        Ok(r)
    }
    fn jacobian(&self, z: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
        let (mut f, j) = self.curve.jacobian(z, self.b)?;
        let n = j.nrows();
        let mut j: DMatrix<f64> = j.columns(0, n).into();
        f[n - 1] /= self.scale;
        j.row_mut(n - 1).scale_mut(1.0 / self.scale);
        Ok((f, j))
    }
}

/// Refine an approximate fold (x, p) of a one-parameter problem on the minimally
/// augmented system F = 0, g = 0, by Newton to the settings' tolerance: the state at the
/// fold, not only the parameter, is then as accurate as any other branch point.
pub fn refine_fold(
    problem: &dyn ContinuationProblem,
    x: &DVector<f64>,
    p: f64,
    settings: &NewtonSettings,
) -> Result<(DVector<f64>, f64)> {
    let n = problem.dim();
    let plane = OneParameter::new(problem);
    let mut curve = FoldCurve::with_solver(&plane, x, p, 0.0, settings.linear_solver())?;
    // The gradient of g differences the Jacobian along v. Where the Jacobian itself comes
    // from differences (relative error ~1e-8) a step of ~1e-4 balances the two errors.
    curve.equation.epsilon = 1e-4 * (1.0 + x.amax());
    // g measured in the units of the state: divided by its gradient's size, its residual
    // is a distance to the fold, so the tolerance means the same for it as for F.
    let (_, j) = curve.jacobian(&append(x, p), 0.0)?;
    let scale = j.row(n).amax();
    if !(scale.is_finite() && scale > 0.0) {
        return Err(Error::Degenerate("the fold condition has no gradient here"));
    }
    let system = AtFixed {
        curve: &curve,
        b: 0.0,
        scale,
    };
    let newton = settings.without_trust_region();
    let r = newton::solve(&system, append(x, p), &newton);
    if !r.converged {
        return Err(Error::NotConverged {
            solve: "the fold did not refine",
            reason: format!("residual {:.2e} ({})", r.residual_inf, r.stop_reason),
            residual_floor: None,
        });
    }
    Ok((r.x.rows(0, n).into(), r.x[n]))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::numerics::continuation::{continuation, ContinuationSettings, Start, Stop};

    /// x0² + b x0 − a = 0, x1 − x0 = 0. In a it folds where 2 x0 + b = 0: the fold curve is
    /// a*(b) = −b²/4, x0* = −b/2.
    struct Quadratic;
    impl TwoParameterProblem for Quadratic {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>> {
            Ok(DVector::from_vec(vec![
                x[0] * x[0] + b * x[0] - a,
                x[1] - x[0],
            ]))
        }
        fn jacobian(
            &self,
            x: &DVector<f64>,
            a: f64,
            b: f64,
        ) -> Result<(DVector<f64>, DMatrix<f64>)> {
            let j = DMatrix::from_row_slice(
                2,
                4,
                &[2.0 * x[0] + b, 0.0, -1.0, x[0], -1.0, 1.0, 0.0, 0.0],
            );
            Ok((self.residual(x, a, b)?, j))
        }
    }

    /// [`Quadratic`] with a frozen form whose residual at its own point is known.
    struct Freezing;
    impl TwoParameterProblem for Freezing {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>> {
            Quadratic.residual(x, a, b)
        }
        fn jacobian(
            &self,
            x: &DVector<f64>,
            a: f64,
            b: f64,
        ) -> Result<(DVector<f64>, DMatrix<f64>)> {
            Quadratic.jacobian(x, a, b)
        }
        fn freezable(&self) -> Option<&dyn FreezablePlane> {
            Some(self)
        }
    }
    impl FreezablePlane for Freezing {
        fn freeze(&self, x: &DVector<f64>, a: f64, b: f64) -> Option<Box<dyn FrozenPlane + '_>> {
            Some(Box::new(FrozenAt(Quadratic.residual(x, a, b).ok()?)))
        }
    }
    /// [`Quadratic`] frozen, with its residual at the freezing point.
    struct FrozenAt(DVector<f64>);
    impl FrozenPlane for FrozenAt {
        fn residual(&self, x: &DVector<f64>, a: f64, b: f64) -> Result<DVector<f64>> {
            Quadratic.residual(x, a, b)
        }
        fn residual_at_freeze(&self) -> Option<DVector<f64>> {
            Some(self.0.clone())
        }
    }

    /// A curve's frozen form knows its residual at its own point where the underlying
    /// problem's does and the extra equation is cheap: a fold condition would need a
    /// Jacobian there, so the corrector must not ask for it before it starts.
    #[test]
    fn only_cheap_equations_keep_the_frozen_residual_known() {
        let (x, a, b) = (DVector::from_vec(vec![-1.0, -1.0]), -1.0, 2.0);
        let z = append(&x, a);
        let kink = ZeroCurve::new(&Freezing, |x: &DVector<f64>, _: f64, _: f64| x[0]);
        let known = kink.freeze(&z, b).unwrap().residual_at_freeze().unwrap();
        assert_eq!(known, kink.residual(&z, b).unwrap());
        let fold = FoldCurve::new(&Freezing, &x, a, b).unwrap();
        assert!(fold.freeze(&z, b).unwrap().residual_at_freeze().is_none());
        assert!(
            ZeroCurve::new(&Quadratic, |x: &DVector<f64>, _: f64, _: f64| x[0])
                .freezable()
                .is_none()
        );
    }

    /// The same family as a one-parameter problem in a at fixed b.
    struct InA(f64);
    impl ContinuationProblem for InA {
        fn dim(&self) -> usize {
            2
        }
        fn residual(&self, x: &DVector<f64>, a: f64) -> Result<DVector<f64>> {
            Quadratic.residual(x, a, self.0)
        }
        fn jacobian(&self, x: &DVector<f64>, a: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
            let (f, j) = Quadratic.jacobian(x, a, self.0)?;
            Ok((f, j.columns(0, 3).into()))
        }
    }

    #[test]
    fn a_fold_found_by_a_branch_is_tracked_along_its_closed_form() {
        // A one-parameter branch in a at b = 0.5 finds the fold at a = −1/16.
        let b0 = 0.5;
        let branch = continuation(
            &InA(b0),
            Start::new(DVector::from_vec(vec![1.0, 1.0]), 1.5).decreasing(),
            &ContinuationSettings::builder()
                .p_min(-1.0)
                .p_max(1.5)
                .max_points(200)
                .build()
                .unwrap(),
            &mut (),
        )
        .unwrap();
        let fold = branch.folds().next().expect("fold");
        assert!(
            (fold.point.p + b0 * b0 / 4.0).abs() < 1e-8,
            "fold at a = {}",
            fold.point.p
        );
        // Track it in b from 0.5 to 2.
        let curve = FoldCurve::new(&Quadratic, &fold.point.x, fold.point.p, b0).unwrap();
        let z0 = fold.point.x.clone().insert_row(2, fold.point.p);
        let settings = ContinuationSettings::builder()
            .marks(vec![1.0, 1.5])
            .detect_folds(false)
            .p_max(2.0)
            .build()
            .unwrap();
        let tracked = continuation(&curve, Start::new(z0, b0), &settings, &mut ()).unwrap();
        assert_eq!(tracked.stop, Stop::Reached);
        for pt in tracked
            .points
            .iter()
            .chain(tracked.marks.iter().map(|(_, p)| p))
        {
            let b = pt.p;
            assert!(
                (pt.x[2] + b * b / 4.0).abs() < 1e-8,
                "a*({b}) = {} vs {}",
                pt.x[2],
                -b * b / 4.0
            );
            assert!((pt.x[0] + b / 2.0).abs() < 1e-6, "x0*({b}) = {}", pt.x[0]);
        }
        assert_eq!(tracked.points.last().unwrap().p, 2.0);
    }

    #[test]
    fn a_zero_of_a_test_function_is_tracked_along_its_closed_form() {
        // Where x0 = 1 on the family: a = 1 + b.
        let curve = ZeroCurve::new(&Quadratic, |x: &DVector<f64>, _a: f64, _b: f64| x[0] - 1.0);
        let z0 = DVector::from_vec(vec![1.0, 1.0, 1.0]);
        let settings = ContinuationSettings::builder().p_max(3.0).build().unwrap();
        let tracked = continuation(&curve, Start::new(z0, 0.0), &settings, &mut ()).unwrap();
        assert_eq!(tracked.stop, Stop::Reached);
        for pt in &tracked.points {
            assert!((pt.x[2] - (1.0 + pt.p)).abs() < 1e-9);
        }
    }
}
