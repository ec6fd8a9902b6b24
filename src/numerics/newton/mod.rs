//! Newton solves of square nonlinear systems through argmin.
//!
//! A [`SquareSystem`] is implemented once (residual and Jacobian). [`solve`] runs
//! [`NewtonLu`], an argmin [`Solver`]: the Newton step from an LU factorisation of the
//! Jacobian (a minimum-norm step by SVD where it is singular), damped by Armijo
//! backtracking on ½‖F‖². A constant (chord) Jacobian can be given instead, optionally
//! kept current by Broyden updates. Where Newton stalls, argmin's trust-region method
//! (dogleg on the JᵀJ model) is the fallback, followed by a Newton polish. A solve
//! converges when ‖F‖∞ ≤ tol, or when the Newton increment falls below `step_tol`
//! relative to the unknowns (the test AUTO and BifurcationKit make), so that equations
//! whose rounding floor lies above `tol` still converge.

mod adapter;
mod report;
mod settings;
mod solve;
mod solver;

use crate::numerics::error::{Result, SettingsError};
pub use crate::numerics::linalg::{LinearSolver, LuCache, StoredMatrix};
pub(crate) use adapter::SVD_ITERATIONS;
pub use adapter::{newton_step, NewtonStep};
use adapter::{Adapter, AdapterRef};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, Hessian, IterState, Jacobian, Operator,
    Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::solver::trustregion::{Dogleg, TrustRegion};
use nalgebra::{DMatrix, DVector};
pub use report::NewtonReport;
pub use settings::{NewtonBuilder, NewtonSettings};
pub use solve::{solve, solve_in_rounds, solve_with, Round, FROZEN_ROUNDS};
pub use solver::NewtonLu;
use solver::Prediction;
use std::cell::{Cell, RefCell};

/// A square system F(x) = 0.
pub trait SquareSystem {
    /// Residual F(x); `Err` where F cannot be evaluated (the solver backs off).
    fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>>;
    /// Residual and Jacobian dF/dx at x.
    fn jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)>;
    /// A constant Jacobian to use instead of [`SquareSystem::jacobian`] (a chord
    /// iteration), if the system has one.
    fn frozen_jacobian(&self) -> Option<&StoredMatrix> {
        None
    }
}

#[cfg(test)]
mod tests;
