//! Newton solves of square nonlinear systems through argmin.
//!
//! A [`SquareSystem`] is implemented once (residual and Jacobian); [`solve`] runs argmin's
//! Gauss–Newton with a backtracking (Armijo) line search, and when that stalls, argmin's
//! trust-region method (dogleg subproblem) on ½‖r‖² with the JᵀJ model, followed by a
//! Gauss–Newton polish. Convergence is judged on ‖r‖∞.

use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, Hessian, Jacobian, Operator, State,
    TerminationReason, TerminationStatus,
};
use argmin::solver::gaussnewton::GaussNewtonLS;
use argmin::solver::linesearch::condition::ArmijoCondition;
use argmin::solver::linesearch::BacktrackingLineSearch;
use argmin::solver::trustregion::{Dogleg, TrustRegion};
use nalgebra::{DMatrix, DVector};
use std::cell::Cell;
use std::sync::Mutex;

/// A square system F(x) = 0.
pub trait SquareSystem {
    /// Residual F(x); `Err` where F cannot be evaluated (the solver backs off).
    fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>, String>;
    /// Residual and Jacobian dF/dx at x.
    fn jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), String>;
    /// A constant Jacobian to use instead of [`SquareSystem::jacobian`] (a chord
    /// iteration), if the system has one.
    fn frozen_jacobian(&self) -> Option<&DMatrix<f64>> {
        None
    }
}

/// Settings of a Newton solve.
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    /// Converged when ‖F‖∞ ≤ tol.
    pub tol: f64,
    /// Iteration limit of each Gauss–Newton phase.
    pub max_iters: u64,
    /// Iteration limit of the trust-region fallback.
    pub max_trust_iters: u64,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tol: 1e-10,
            max_iters: 25,
            max_trust_iters: 60,
        }
    }
}

/// Outcome of a Newton solve, converged or not.
#[derive(Debug, Clone)]
pub struct NewtonReport {
    /// Best point reached.
    pub x: DVector<f64>,
    /// ‖F(x)‖∞ there.
    pub residual_inf: f64,
    /// Whether ‖F‖∞ ≤ tol.
    pub converged: bool,
    /// Iterations over all phases.
    pub iterations: u64,
    /// Residual evaluations.
    pub residual_evaluations: u64,
    /// Jacobian evaluations.
    pub jacobian_evaluations: u64,
    /// Whether the trust-region fallback ran.
    pub used_trust_region: bool,
    /// Why the last phase stopped.
    pub stop_reason: String,
}

/// Residual returned where F cannot be evaluated: large, so that line searches back off.
const UNEVALUABLE: f64 = 1e8;

/// argmin adapter: caches the last residual and Jacobian (argmin asks for both at the same
/// point) and counts evaluations.
struct Adapter<'a, S: SquareSystem + ?Sized> {
    system: &'a S,
    dim: usize,
    last_residual: Mutex<Option<(DVector<f64>, DVector<f64>)>>,
    last_jacobian: Mutex<Option<(DVector<f64>, DMatrix<f64>)>>,
    residuals: Cell<u64>,
    jacobians: Cell<u64>,
}

impl<'a, S: SquareSystem + ?Sized> Adapter<'a, S> {
    fn new(system: &'a S, dim: usize) -> Self {
        Adapter {
            system,
            dim,
            last_residual: Mutex::new(None),
            last_jacobian: Mutex::new(None),
            residuals: Cell::new(0),
            jacobians: Cell::new(0),
        }
    }

    fn residual(&self, x: &DVector<f64>) -> DVector<f64> {
        if let Some((at, r)) = &*self.last_residual.lock().unwrap() {
            if at == x {
                return r.clone();
            }
        }
        self.residuals.set(self.residuals.get() + 1);
        let r = match self.system.residual(x) {
            Ok(r) if r.iter().all(|v| v.is_finite()) => r,
            _ => DVector::from_element(self.dim, UNEVALUABLE),
        };
        *self.last_residual.lock().unwrap() = Some((x.clone(), r.clone()));
        r
    }

    fn jacobian(&self, x: &DVector<f64>) -> Result<DMatrix<f64>, ArgminError> {
        if let Some(j) = self.system.frozen_jacobian() {
            return Ok(j.clone());
        }
        if let Some((at, j)) = &*self.last_jacobian.lock().unwrap() {
            if at == x {
                return Ok(j.clone());
            }
        }
        self.jacobians.set(self.jacobians.get() + 1);
        let (r, j) = self
            .system
            .jacobian(x)
            .map_err(|e| ArgminError::msg(format!("Jacobian failed: {e}")))?;
        if !j.iter().all(|v| v.is_finite()) {
            return Err(ArgminError::msg("Jacobian is not finite"));
        }
        *self.last_residual.lock().unwrap() = Some((x.clone(), r));
        *self.last_jacobian.lock().unwrap() = Some((x.clone(), j.clone()));
        Ok(j)
    }
}

impl<S: SquareSystem + ?Sized> Operator for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, x: &Self::Param) -> Result<Self::Output, ArgminError> {
        Ok(self.residual(x))
    }
}

impl<S: SquareSystem + ?Sized> Jacobian for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, x: &Self::Param) -> Result<Self::Jacobian, ArgminError> {
        Adapter::jacobian(self, x)
    }
}

impl<S: SquareSystem + ?Sized> CostFunction for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        Ok(0.5 * self.residual(x).norm_squared())
    }
}

impl<S: SquareSystem + ?Sized> Gradient for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<Self::Gradient, ArgminError> {
        let j = Adapter::jacobian(self, x)?;
        Ok(j.transpose() * self.residual(x))
    }
}

impl<S: SquareSystem + ?Sized> Hessian for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<Self::Hessian, ArgminError> {
        let j = Adapter::jacobian(self, x)?;
        Ok(j.transpose() * j)
    }
}

/// Solve F(x) = 0 from `x0`.
pub fn solve<S: SquareSystem + ?Sized>(
    system: &S,
    x0: DVector<f64>,
    settings: &NewtonSettings,
) -> NewtonReport {
    let adapter = Adapter::new(system, x0.len());
    let inf = |x: &DVector<f64>| adapter.residual(x).amax();
    let mut best = x0;
    let mut iterations = 0;
    let mut used_trust_region = false;
    let mut stop_reason = String::from("converged at the initial guess");

    if inf(&best) > settings.tol {
        let (x, iters, reason) = gauss_newton(&adapter, best.clone(), settings);
        iterations += iters;
        stop_reason = reason;
        if inf(&x) < inf(&best) {
            best = x;
        }
    }
    if inf(&best) > settings.tol && settings.max_trust_iters > 0 {
        used_trust_region = true;
        let (x, iters, reason) = trust_region(&adapter, best.clone(), settings);
        iterations += iters;
        stop_reason = format!("trust region: {reason}");
        if inf(&x) < inf(&best) {
            best = x;
        }
        // Polish: near a root Gauss–Newton converges quadratically.
        let (x, iters, reason) = gauss_newton(&adapter, best.clone(), settings);
        iterations += iters;
        if inf(&x) < inf(&best) {
            best = x;
            stop_reason = format!("polish: {reason}");
        }
    }
    let residual_inf = inf(&best);
    NewtonReport {
        converged: residual_inf <= settings.tol,
        x: best,
        residual_inf,
        iterations,
        residual_evaluations: adapter.residuals.get(),
        jacobian_evaluations: adapter.jacobians.get(),
        used_trust_region,
        stop_reason,
    }
}

fn gauss_newton<S: SquareSystem + ?Sized>(
    adapter: &Adapter<'_, S>,
    x0: DVector<f64>,
    settings: &NewtonSettings,
) -> (DVector<f64>, u64, String) {
    let armijo = ArmijoCondition::new(1e-4).expect("valid Armijo constant");
    let line_search = BacktrackingLineSearch::new(armijo)
        .rho(0.5)
        .expect("valid backtracking factor");
    let solver = GaussNewtonLS::new(line_search)
        .with_tolerance(f64::MIN_POSITIVE)
        .expect("positive tolerance");
    // GaussNewtonLS measures cost as ‖F‖₂, which bounds ‖F‖∞ from above.
    let run = Executor::new(AdapterRef(adapter), solver)
        .configure(|s| {
            s.param(x0.clone())
                .max_iters(settings.max_iters)
                .target_cost(settings.tol)
        })
        .run();
    outcome(run.map(|r| r.state), x0, "Gauss-Newton")
}

/// Best point, iterations and stop reason of an argmin run (the start point if it failed),
/// the reason as a phrase for people.
fn outcome<I>(
    run: Result<I, ArgminError>,
    x0: DVector<f64>,
    what: &str,
) -> (DVector<f64>, u64, String)
where
    I: State<Param = DVector<f64>>,
{
    match run {
        Ok(state) => {
            let x = state.get_best_param().cloned().unwrap_or(x0);
            let reason = match state.get_termination_status() {
                TerminationStatus::Terminated(r) => termination_phrase(r),
                TerminationStatus::NotTerminated => "stopped".into(),
            };
            (x, state.get_iter(), reason)
        }
        Err(e) => (x0, 0, format!("{what} failed: {e}")),
    }
}

/// argmin's termination reason in words that make sense where a solve did not reach its
/// tolerance (argmin says "Solver converged" where the step no longer lowers the cost).
fn termination_phrase(reason: &TerminationReason) -> String {
    match reason {
        TerminationReason::MaxItersReached => "iteration limit reached".into(),
        TerminationReason::TargetCostReached => "target reached".into(),
        TerminationReason::SolverConverged => "no further decrease of the residual".into(),
        TerminationReason::Interrupt => "interrupted".into(),
        TerminationReason::SolverExit(why) => why.clone(),
        TerminationReason::Timeout => "timed out".into(),
    }
}

/// Rounds of "freeze the discretisation at the current point, solve on it, judge on the
/// problem's own discretisation": the one frozen-grid Newton of the crate, used by single
/// solves and by the continuation's corrector. An adaptive integrator's grid makes the map
/// a noisy function of the unknowns; on a frozen grid it is smooth and Newton converges
/// quadratically, and re-adapting at the result removes the grid's own error.
pub const FROZEN_ROUNDS: usize = 4;

/// The solve of one round on a frozen discretisation.
#[derive(Debug, Clone)]
pub struct Round {
    /// Its Newton report (converged to half the tolerance on the frozen map, or not).
    pub report: NewtonReport,
    /// Whether the discretisation was frozen: without one the frozen map is the map
    /// itself, and further rounds cannot improve on this one.
    pub frozen: bool,
}

/// Frozen-discretisation rounds from `start`: `round(z)` freezes at z and solves on the
/// frozen map to `tol / 2`; `thawed(x)` is ‖F(x)‖∞ on the problem's own discretisation.
/// Converged when a round's result meets `tol` thawed. Counts are summed over the rounds
/// (one residual evaluation per judgement).
pub fn solve_in_rounds(
    start: DVector<f64>,
    tol: f64,
    mut round: impl FnMut(&DVector<f64>) -> Result<Round, String>,
    thawed: impl Fn(&DVector<f64>) -> Result<f64, String>,
) -> NewtonReport {
    let mut total = NewtonReport {
        x: start,
        residual_inf: f64::INFINITY,
        converged: false,
        iterations: 0,
        residual_evaluations: 0,
        jacobian_evaluations: 0,
        used_trust_region: false,
        stop_reason: "no round was run".into(),
    };
    for _ in 0..FROZEN_ROUNDS {
        let Round { report, frozen } = match round(&total.x) {
            Ok(r) => r,
            Err(e) => {
                total.stop_reason = e;
                break;
            }
        };
        total.iterations += report.iterations;
        total.residual_evaluations += report.residual_evaluations + 1;
        total.jacobian_evaluations += report.jacobian_evaluations;
        total.used_trust_region |= report.used_trust_region;
        let residual = match thawed(&report.x) {
            Ok(r) => r,
            Err(e) => {
                total.stop_reason = e;
                break;
            }
        };
        if residual.is_finite() {
            total.x = report.x;
            total.residual_inf = residual;
        }
        if residual <= tol {
            total.converged = true;
            total.stop_reason = report.stop_reason;
            break;
        }
        total.stop_reason = if report.converged {
            format!("residual {residual:.2e} after re-adapting the discretisation")
        } else {
            format!(
                "residual {:.2e} ({})",
                report.residual_inf, report.stop_reason
            )
        };
        if !report.converged || !frozen {
            break;
        }
    }
    total
}

fn trust_region<S: SquareSystem + ?Sized>(
    adapter: &Adapter<'_, S>,
    x0: DVector<f64>,
    settings: &NewtonSettings,
) -> (DVector<f64>, u64, String) {
    let solver = TrustRegion::new(Dogleg::new())
        .with_radius(0.1)
        .and_then(|s| s.with_max_radius(2.0))
        .expect("valid trust-region radii");
    let target = 0.5 * settings.tol * settings.tol;
    let run = Executor::new(AdapterRef(adapter), solver)
        .configure(|s| {
            s.param(x0.clone())
                .max_iters(settings.max_trust_iters)
                .target_cost(target)
        })
        .run();
    outcome(run.map(|r| r.state), x0, "trust region")
}

/// argmin takes problems by value; this lends it the adapter.
struct AdapterRef<'r, 'a, S: SquareSystem + ?Sized>(&'r Adapter<'a, S>);

impl<S: SquareSystem + ?Sized> Operator for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Output = DVector<f64>;
    fn apply(&self, x: &Self::Param) -> Result<Self::Output, ArgminError> {
        self.0.apply(x)
    }
}
impl<S: SquareSystem + ?Sized> Jacobian for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Jacobian = DMatrix<f64>;
    fn jacobian(&self, x: &Self::Param) -> Result<Self::Jacobian, ArgminError> {
        Adapter::jacobian(self.0, x)
    }
}
impl<S: SquareSystem + ?Sized> CostFunction for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Output = f64;
    fn cost(&self, x: &Self::Param) -> Result<f64, ArgminError> {
        self.0.cost(x)
    }
}
impl<S: SquareSystem + ?Sized> Gradient for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Gradient = DVector<f64>;
    fn gradient(&self, x: &Self::Param) -> Result<Self::Gradient, ArgminError> {
        self.0.gradient(x)
    }
}
impl<S: SquareSystem + ?Sized> Hessian for AdapterRef<'_, '_, S> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<Self::Hessian, ArgminError> {
        self.0.hessian(x)
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Rosenbrock-type system x = 1, 10 (y - x²) = 0 and a curved one.
    struct Curved;
    impl SquareSystem for Curved {
        fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>, String> {
            Ok(DVector::from_vec(vec![
                1.0 - x[0],
                10.0 * (x[1] - x[0] * x[0]),
            ]))
        }
        fn jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>), String> {
            let j = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, -20.0 * x[0], 10.0]);
            Ok((self.residual(x)?, j))
        }
    }

    #[test]
    fn converges_from_afar() {
        let r = solve(
            &Curved,
            DVector::from_vec(vec![-1.2, 1.0]),
            &NewtonSettings::default(),
        );
        assert!(r.converged, "{r:?}");
        assert!((r.x[0] - 1.0).abs() < 1e-10 && (r.x[1] - 1.0).abs() < 1e-10);
    }
}
