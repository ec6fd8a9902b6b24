//! The problem the numerical methods are generic over: F(x, p) = 0 with n unknowns and
//! one parameter. A problem gives its residual; everything else is an optional hook with
//! a default: its Jacobian (forward differences), an exact one where it has it, declared monitors, a discretisation
//! that adapts to the point ([`Freezable`]), a work budget.

use super::error::{Error, Result};
use nalgebra::{DMatrix, DVector};

/// A problem F(x, p) = 0 with n unknowns x and one parameter p.
pub trait ContinuationProblem {
    /// Number of unknowns n.
    fn dim(&self) -> usize;
    /// F(x, p); [`Error::Evaluation`] where it cannot be evaluated.
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>>;
    /// F and [F_x | F_p] (n × (n + 1)). The default takes forward differences of the
    /// residual (step √ε max(|v|, 1) per component), so a problem needs only its residual.
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        forward_differences(x, p, |x, p| self.residual(x, p))
    }
    /// F and [F_x | F_p] as exactly as the problem can give them (e.g. from an
    /// integration with sensitivities), for where the Jacobian's own accuracy matters more
    /// than its cost: tangents near a fold, the fold's refinement. Chord iterations keep
    /// [`ContinuationProblem::jacobian`]. The default is that Jacobian.
    fn exact_jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        self.jacobian(x, p)
    }
    /// The monitored test functions, declared once: an event is a sign change of one.
    /// Their values come from [`ContinuationProblem::monitor_values`], in this order.
    fn monitors(&self) -> Vec<Monitor> {
        Vec::new()
    }
    /// The values of the declared monitors at a solution point, in their order.
    fn monitor_values(&self, _x: &DVector<f64>, _p: f64) -> Result<Vec<f64>> {
        Ok(Vec::new())
    }
    /// The problem's discretisation, where it adapts to the point (see [`Freezable`]).
    /// `None` (the default) where it does not.
    fn freezable(&self) -> Option<&dyn Freezable> {
        None
    }
    /// Whether the work the problem allows is spent (a budget of evaluations it counts
    /// itself): a walk then ends before its next step. A bound on work, not on time, so
    /// that where a walk ends does not depend on the machine. `false` by default.
    fn out_of_work(&self) -> bool {
        false
    }
}

/// A monitored test function g(x, p), declared by its problem: what it is called, and
/// what the engine may assume of it.
#[derive(Debug, Clone, PartialEq)]
pub struct Monitor {
    /// What it watches, for people (events are reported by index into the declared list).
    pub name: String,
    /// Whether it bounds an admissible region (positive inside): the branch ends where it
    /// turns non-positive (e.g. a validity bound). Otherwise its sign changes are events
    /// in either direction.
    pub terminal: bool,
    /// Where g is affine in z = (x, p) on the whole branch, g(z) = rowᵀz + c, its row. Its
    /// events are then located by one corrector on the hyperplane g = 0 instead of by
    /// bracketing: g vanishes there to rounding, and F to the Newton tolerance.
    pub row: Option<DVector<f64>>,
    /// Whether the branch may have a kink where g vanishes (a switch in the equations).
    /// Predictions and interpolations then stay on one side of its events.
    pub nonsmooth: bool,
}

impl Monitor {
    /// A smooth, non-terminal monitor called `name`.
    pub fn new(name: impl Into<String>) -> Self {
        Monitor {
            name: name.into(),
            terminal: false,
            row: None,
            nonsmooth: false,
        }
    }
    /// It bounds the admissible region (positive inside).
    pub fn terminal(mut self) -> Self {
        self.terminal = true;
        self
    }
    /// It is affine in z = (x, p) with this row.
    pub fn affine(mut self, row: DVector<f64>) -> Self {
        self.row = Some(row);
        self
    }
    /// The branch may have a kink where it vanishes.
    pub fn nonsmooth(mut self) -> Self {
        self.nonsmooth = true;
        self
    }
}

/// A problem whose discretisation adapts to the point (e.g. an adaptive integrator's step
/// grid). A Newton solve then iterates on the discretisation adapted at its start, frozen
/// (a smooth map), and accepts a point only once the problem's own residual there meets
/// the tolerance (see [`crate::numerics::newton::solve_in_rounds`]).
pub trait Freezable {
    /// The problem on the discretisation adapted at (x, p), frozen; `None` where there is
    /// none to freeze there.
    fn freeze(&self, x: &DVector<f64>, p: f64) -> Option<Box<dyn Frozen + '_>>;
}

/// A problem frozen on the discretisation adapted at one point.
pub trait Frozen {
    /// F(x, p) on the frozen discretisation.
    fn residual(&self, x: &DVector<f64>, p: f64) -> Result<DVector<f64>>;
    /// F and [F_x | F_p] on it (forward differences by default).
    fn jacobian(&self, x: &DVector<f64>, p: f64) -> Result<(DVector<f64>, DMatrix<f64>)> {
        forward_differences(x, p, |x, p| self.residual(x, p))
    }
    /// The problem's own residual at the point it was frozen at, where freezing computed
    /// it anyway (an adaptive shot there gave the grid): a solve from that point is then
    /// judged converged without a step where it meets the frozen target. `None` (the
    /// default) where it is not at hand.
    fn residual_at_freeze(&self) -> Option<DVector<f64>> {
        None
    }
}

/// F and [F_x | F_p] by forward differences of `residual` at (x, p).
pub fn forward_differences(
    x: &DVector<f64>,
    p: f64,
    residual: impl Fn(&DVector<f64>, f64) -> Result<DVector<f64>>,
) -> Result<(DVector<f64>, DMatrix<f64>)> {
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

/// A problem's own error as an [`Error::Evaluation`].
pub fn evaluation(e: impl std::fmt::Display) -> Error {
    Error::Evaluation(e.to_string())
}
