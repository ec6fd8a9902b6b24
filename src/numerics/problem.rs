//! The problem the numerical methods are generic over: F(x, p) = 0 with n unknowns and
//! one parameter, and its finite-difference Jacobian (the default).

use nalgebra::{DMatrix, DVector};

/// A problem F(x, p) = 0 with n unknowns x and one parameter p.
pub trait ContinuationProblem {
    /// Number of unknowns n.
    fn dim(&self) -> usize;
    /// F(x, p); `Err` where it cannot be evaluated.
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>, String>;
    /// F and [F_x | F_p] (n × (n + 1)). The default takes forward differences of the
    /// residual (step √ε max(|v|, 1) per component), so a problem needs only its residual.
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>), String> {
        forward_differences(x, p, |x, p| self.residual(x, p))
    }
    /// Monitored test functions at a solution point; an event is a sign change.
    fn monitors(&self, _x: &DVector<f64>, _p: f64) -> Result<Vec<f64>, String> {
        Ok(Vec::new())
    }
    /// Whether monitor `index` bounds an admissible region (positive inside): the branch
    /// ends where it turns non-positive (e.g. a validity bound). Others are events only.
    fn monitor_is_terminal(&self, _index: usize) -> bool {
        false
    }
    /// Where monitor `index` is affine in z = (x, p), g(z) = rowᵀz + c on the whole branch,
    /// its row. Its events are then located by one corrector on the hyperplane g = 0
    /// instead of by bracketing: g vanishes there to rounding, and F to the Newton
    /// tolerance. `None` (the default) for a monitor that is not, or not known to be.
    fn monitor_row(&self, _index: usize) -> Option<DVector<f64>> {
        None
    }
    /// The problem on the discretisation adapted at (x, p), frozen, as a value: a smooth
    /// map for the corrector's Newton iterations (e.g. an adaptive integrator's step grid
    /// replayed). A corrector accepts a point only once the residual of the problem itself
    /// meets the tolerance; it asks for that residual at the freezing point first, which
    /// a problem should have at hand from freezing. `None` (the default) where the
    /// discretisation does not depend on the point.
    fn freeze(&self, _x: &DVector<f64>, _p: f64) -> Option<Box<dyn ContinuationProblem + '_>> {
        None
    }
    /// On a frozen problem: whether its residual at the point it was frozen at is the
    /// problem's own there, and known without evaluating anything (the cell's is the
    /// adaptive shot the grid came from). The corrector then accepts that point without a
    /// step where it meets the frozen target, tol/2. `false` by default.
    fn residual_known_at_freeze(&self) -> bool {
        false
    }
    /// Whether the work the problem allows is spent (a budget of evaluations it counts
    /// itself): a walk then ends before its next step with [`Stop::OutOfWork`]. A bound
    /// on work, not on time, so that where a walk ends does not depend on the machine.
    /// `false` by default.
    fn out_of_work(&self) -> bool {
        false
    }
}

/// F and [F_x | F_p] by forward differences of `residual` at (x, p).
pub fn forward_differences(
    x: &DVector<f64>,
    p: f64,
    residual: impl Fn(&DVector<f64>, f64) -> Result<DVector<f64>, String>,
) -> Result<(DVector<f64>, DMatrix<f64>), String> {
    let f = residual(x, p)?;
    let n = x.len();
    let step = |v: f64| f64::EPSILON.sqrt() * v.abs().max(1.0);
    let mut jac = DMatrix::zeros(f.len(), n + 1);
    let mut moved = x.clone();
    for k in 0..n {
        let h = step(x[k]);
        moved[k] = x[k] + h;
        let column = (residual(&moved, p)? - &f) / h;
        jac.set_column(k, &column);
        moved[k] = x[k];
    }
    let h = step(p);
    jac.set_column(n, &((residual(x, p + h)? - &f) / h));
    Ok((f, jac))
}
