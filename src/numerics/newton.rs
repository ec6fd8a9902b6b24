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

use crate::numerics::error::{Result, SettingsError};
pub use crate::numerics::linalg::{LinearSolver, LuCache, StoredMatrix};
use argmin::core::{
    CostFunction, Error as ArgminError, Executor, Gradient, Hessian, IterState, Jacobian, Operator,
    Problem, Solver, State, TerminationReason, TerminationStatus, KV,
};
use argmin::solver::trustregion::{Dogleg, TrustRegion};
use nalgebra::{DMatrix, DVector};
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

/// Settings of a Newton solve, checked when built: every value of this type is usable
/// (the fields are private; [`NewtonSettings::builder`] checks them).
#[derive(Debug, Clone, Copy, PartialEq)]
pub struct NewtonSettings {
    tol: f64,
    step_tol: f64,
    max_iters: u64,
    max_trust_iters: u64,
    broyden: bool,
    linear_solver: LinearSolver,
    chord_contraction: f64,
    predict_contraction: f64,
    /// The result is judged by an evaluation of its own afterwards (a frozen round's
    /// thawed residual): once the observed contraction predicts that the next iterate
    /// meets `tol` with room to spare, it is taken without evaluating the residual there.
    judged_afterwards: bool,
}

impl Default for NewtonSettings {
    fn default() -> Self {
        NewtonSettings {
            tol: 1e-10,
            step_tol: 1e-12,
            max_iters: 25,
            max_trust_iters: 60,
            broyden: false,
            linear_solver: LinearSolver::Dense,
            chord_contraction: 0.5,
            predict_contraction: 0.25,
            judged_afterwards: false,
        }
    }
}

impl NewtonSettings {
    /// A builder starting from the defaults.
    pub fn builder() -> NewtonBuilder {
        NewtonBuilder(NewtonSettings::default())
    }
    /// A builder starting from these settings.
    pub fn to_builder(&self) -> NewtonBuilder {
        NewtonBuilder(*self)
    }
    /// Converged when ‖F‖∞ ≤ tol.
    pub fn tol(&self) -> f64 {
        self.tol
    }
    /// A Newton step ‖Δx‖∞ ≤ step_tol (1 + ‖x‖∞) ends the iteration: the unknowns are
    /// then determined to that size. The point is accepted only where ‖F‖∞ meets `tol`.
    /// 0 switches it off.
    pub fn step_tol(&self) -> f64 {
        self.step_tol
    }
    /// Iteration limit of each Newton phase.
    pub fn max_iters(&self) -> u64 {
        self.max_iters
    }
    /// Iteration limit of the trust-region fallback (0: none).
    pub fn max_trust_iters(&self) -> u64 {
        self.max_trust_iters
    }
    /// Whether a chord Jacobian is kept current by Broyden updates (secant corrections
    /// from the residuals the iteration evaluates anyway).
    pub fn broyden(&self) -> bool {
        self.broyden
    }
    /// The defaults of a continuation's corrector: at most 10 iterations and no trust
    /// region (a step that does not converge quickly is better shortened).
    pub fn corrector() -> Self {
        NewtonSettings {
            max_iters: 10,
            max_trust_iters: 0,
            ..NewtonSettings::default()
        }
    }
    /// How the Newton systems (and a continuation's bordered systems) are factorised.
    pub fn linear_solver(&self) -> LinearSolver {
        self.linear_solver
    }
    /// The largest contraction Θ = ‖F_{k+1}‖∞/‖F_k‖∞ a chord step above `tol` may have
    /// and go on: a slower chord's Jacobian is stale, and a fresh one is cheaper than
    /// more chord steps.
    pub fn chord_contraction(&self) -> f64 {
        self.chord_contraction
    }
    /// In a solve judged afterwards (a frozen round's), the largest contraction at which
    /// the next iterate is taken unevaluated where Θ‖F‖∞ meets `tol`.
    pub fn predict_contraction(&self) -> f64 {
        self.predict_contraction
    }
    /// These settings at tolerance `tol` (unchecked: for values derived from checked ones).
    pub(crate) fn with_tol(mut self, tol: f64) -> Self {
        self.tol = tol;
        self
    }
    /// These settings with Broyden updates of a chord Jacobian on or off.
    pub(crate) fn with_broyden(mut self, broyden: bool) -> Self {
        self.broyden = broyden;
        self
    }
    /// These settings without the trust-region fallback.
    pub(crate) fn without_trust_region(mut self) -> Self {
        self.max_trust_iters = 0;
        self
    }
    /// These settings to `tol` for a solve whose result is judged by an evaluation of
    /// its own afterwards (a frozen round's thawed residual): once the observed
    /// contraction predicts that the next iterate meets `tol` with room to spare, it is
    /// taken without evaluating the residual there.
    pub(crate) fn judged_afterwards(mut self, tol: f64) -> Self {
        self.tol = tol;
        self.judged_afterwards = true;
        self
    }
}

/// Builds [`NewtonSettings`]; [`NewtonBuilder::build`] checks every value.
#[derive(Debug, Clone)]
pub struct NewtonBuilder(NewtonSettings);

impl NewtonBuilder {
    /// Converged when ‖F‖∞ ≤ tol (finite, > 0).
    pub fn tol(mut self, v: f64) -> Self {
        self.0.tol = v;
        self
    }
    /// Increment test (finite, ≥ 0; 0 switches it off).
    pub fn step_tol(mut self, v: f64) -> Self {
        self.0.step_tol = v;
        self
    }
    /// Iteration limit of each Newton phase (≥ 1).
    pub fn max_iters(mut self, v: u64) -> Self {
        self.0.max_iters = v;
        self
    }
    /// Iteration limit of the trust-region fallback (0: none).
    pub fn max_trust_iters(mut self, v: u64) -> Self {
        self.0.max_trust_iters = v;
        self
    }
    /// Keep a chord Jacobian current by Broyden updates.
    pub fn broyden(mut self, v: bool) -> Self {
        self.0.broyden = v;
        self
    }
    /// Factorise with `v` (dense LU by default; [`LinearSolver::Sparse`] for sparse
    /// Jacobians).
    pub fn linear_solver(mut self, v: LinearSolver) -> Self {
        self.0.linear_solver = v;
        self
    }
    /// Chord contraction limit (0.5 by default), in (0, 1).
    pub fn chord_contraction(mut self, v: f64) -> Self {
        self.0.chord_contraction = v;
        self
    }
    /// Contraction limit of a predicted last iterate (0.25 by default), in [0, 1): 0
    /// evaluates every iterate.
    pub fn predict_contraction(mut self, v: f64) -> Self {
        self.0.predict_contraction = v;
        self
    }
    /// The settings unchecked (for a caller that checks them itself, as the continuation
    /// settings' builder does).
    pub(crate) fn build_unchecked(self) -> NewtonSettings {
        self.0
    }
    /// The settings, or the first value outside its range.
    pub fn build(self) -> Result<NewtonSettings, SettingsError> {
        let s = self.0;
        let out = |name, value: f64, allowed: &str| SettingsError {
            name,
            value,
            allowed: allowed.to_string(),
        };
        if !(s.tol.is_finite() && s.tol > 0.0) {
            return Err(out("newton.tol", s.tol, "finite, > 0"));
        }
        if !(s.step_tol >= 0.0 && s.step_tol.is_finite()) {
            return Err(out("newton.step_tol", s.step_tol, "finite, >= 0"));
        }
        if s.max_iters == 0 {
            return Err(out("newton.max_iters", 0.0, ">= 1"));
        }
        if !(s.chord_contraction > 0.0 && s.chord_contraction < 1.0) {
            return Err(out(
                "newton.chord_contraction",
                s.chord_contraction,
                "(0, 1)",
            ));
        }
        if !(s.predict_contraction >= 0.0 && s.predict_contraction < 1.0) {
            return Err(out(
                "newton.predict_contraction",
                s.predict_contraction,
                "[0, 1)",
            ));
        }
        Ok(s)
    }
}

/// Outcome of a Newton solve, converged or not.
#[derive(Debug, Clone)]
pub struct NewtonReport {
    /// Best point reached.
    pub x: DVector<f64>,
    /// ‖F(x)‖∞ there.
    pub residual_inf: f64,
    /// Whether ‖F‖∞ ≤ tol: an accepted point always meets the tolerance.
    pub converged: bool,
    /// Iterations over all phases.
    pub iterations: u64,
    /// Residual evaluations.
    pub residual_evaluations: u64,
    /// Jacobian evaluations.
    pub jacobian_evaluations: u64,
    /// Whether the trust-region fallback ran.
    pub used_trust_region: bool,
    /// Why the last phase stopped, in words.
    pub stop_reason: String,
    /// The residual no longer decreased along the Newton direction with the increments
    /// already at rounding size: ‖F‖∞ is at its floor.
    pub stagnated: bool,
    /// The last chord Jacobian, Broyden-updated to `x` (with [`NewtonSettings::broyden`]),
    /// or to the last evaluated iterate where `x` was predicted.
    pub jacobian: Option<StoredMatrix>,
    /// `x` is the last step's prediction (a solve judged afterwards, `NewtonSettings::judged_afterwards`): its residual was
    /// not evaluated, and `residual_inf` is the contraction's estimate of it.
    pub predicted: bool,
}

impl NewtonReport {
    /// Add the work of an earlier attempt at the same solve.
    pub fn add_work(&mut self, earlier: &NewtonReport) {
        self.iterations += earlier.iterations;
        self.residual_evaluations += earlier.residual_evaluations;
        self.jacobian_evaluations += earlier.jacobian_evaluations;
    }
    /// Converged at the start `x`, where ‖F‖∞ = `residual_inf`, without an iteration (one
    /// residual evaluation).
    pub fn converged_at_start(x: DVector<f64>, residual_inf: f64) -> Self {
        NewtonReport {
            x,
            residual_inf,
            converged: true,
            iterations: 0,
            residual_evaluations: 1,
            jacobian_evaluations: 0,
            used_trust_region: false,
            stop_reason: "converged at the initial guess".into(),
            stagnated: false,
            jacobian: None,
            predicted: false,
        }
    }
}

/// A Broyden chord Jacobian with the point and residual it was last updated at.
type Secant = (DVector<f64>, DVector<f64>, StoredMatrix);

/// Residuals the adapter keeps, by point.
const KEPT_RESIDUALS: usize = 8;

/// Residual returned where F cannot be evaluated: large, so that line searches back off.
const UNEVALUABLE: f64 = 1e8;

/// argmin adapter: caches the last residual and Jacobian (argmin asks for both at the same
/// point), counts evaluations, and keeps the Broyden-updated chord Jacobian.
struct Adapter<'a, S: SquareSystem + ?Sized> {
    system: &'a S,
    dim: usize,
    broyden: bool,
    lu: &'a LuCache,
    last_residuals: RefCell<Vec<(DVector<f64>, DVector<f64>)>>,
    last_jacobian: RefCell<Option<(DVector<f64>, DMatrix<f64>)>>,
    /// The chord Jacobian and the point and residual it was last updated at.
    secant: RefCell<Option<Secant>>,
    residuals: Cell<u64>,
    jacobians: Cell<u64>,
}

impl<'a, S: SquareSystem + ?Sized> Adapter<'a, S> {
    fn new(system: &'a S, dim: usize, broyden: bool, lu: &'a LuCache) -> Self {
        Adapter {
            system,
            dim,
            broyden,
            lu,
            last_residuals: RefCell::new(Vec::with_capacity(KEPT_RESIDUALS)),
            last_jacobian: RefCell::new(None),
            secant: RefCell::new(None),
            residuals: Cell::new(0),
            jacobians: Cell::new(0),
        }
    }

    fn residual(&self, x: &DVector<f64>) -> DVector<f64> {
        if let Some((_, r)) = self.last_residuals.borrow().iter().find(|(at, _)| at == x) {
            return r.clone();
        }
        self.residuals.set(self.residuals.get() + 1);
        let r = match self.system.residual(x) {
            Ok(r) if r.iter().all(|v| v.is_finite()) => r,
            _ => DVector::from_element(self.dim, UNEVALUABLE),
        };
        self.remember(x, &r);
        r
    }

    /// Keep (x, F(x)) among the last few residuals: the solve compares its start, its
    /// best point and the last iterate, and none of them should be evaluated twice.
    fn remember(&self, x: &DVector<f64>, r: &DVector<f64>) {
        let mut kept = self.last_residuals.borrow_mut();
        if kept.len() == KEPT_RESIDUALS {
            kept.remove(0);
        }
        kept.push((x.clone(), r.clone()));
    }

    /// The chord Jacobian at `x`: the system's constant one, Broyden-updated along the
    /// iterates when asked.
    fn chord(&self, frozen: &StoredMatrix, x: &DVector<f64>) -> StoredMatrix {
        if !self.broyden {
            return frozen.clone();
        }
        let r = self.residual(x);
        let mut secant = self.secant.borrow_mut();
        let j = match secant.take() {
            None => frozen.clone(),
            Some((at, _, j)) if &at == x => j,
            Some((at, r_at, j)) => {
                // Good Broyden: J += (ΔF − J Δx) Δxᵀ / ΔxᵀΔx.
                let dx = x - &at;
                let norm2 = dx.norm_squared();
                let evaluable = r.iter().chain(r_at.iter()).all(|v| v.abs() < UNEVALUABLE);
                if norm2 > 0.0 && evaluable {
                    let update = (&r - &r_at - j.mul_vec(&dx)) / norm2;
                    j.rank_one_update(&update, &dx)
                } else {
                    j
                }
            }
        };
        *secant = Some((x.clone(), r, j.clone()));
        j
    }

    /// The Jacobian at `x`: the chord where the system has one, else a fresh one.
    fn jacobian(&self, x: &DVector<f64>) -> Result<StoredMatrix, ArgminError> {
        if let Some(j) = self.system.frozen_jacobian() {
            return Ok(self.chord(j, x));
        }
        if let Some((at, j)) = &*self.last_jacobian.borrow() {
            if at == x {
                return Ok(StoredMatrix::Dense(j.clone()));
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
        self.remember(x, &r);
        *self.last_jacobian.borrow_mut() = Some((x.clone(), j.clone()));
        Ok(StoredMatrix::Dense(j))
    }

    /// The Broyden-updated chord Jacobian at the solution `x`, if there is one.
    fn final_chord(&self, x: &DVector<f64>) -> Option<StoredMatrix> {
        let frozen = self.system.frozen_jacobian()?;
        self.broyden.then(|| self.chord(frozen, x))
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
        Ok(Adapter::jacobian(self, x)?.to_dense())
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
        let j = Adapter::jacobian(self, x)?.to_dense();
        Ok(j.transpose() * self.residual(x))
    }
}

impl<S: SquareSystem + ?Sized> Hessian for Adapter<'_, S> {
    type Param = DVector<f64>;
    type Hessian = DMatrix<f64>;
    fn hessian(&self, x: &Self::Param) -> Result<Self::Hessian, ArgminError> {
        let j = Adapter::jacobian(self, x)?.to_dense();
        Ok(j.transpose() * j)
    }
}

/// The Newton step −J⁻¹F by LU with partial pivoting (through `cache`); where J is singular (or the LU
/// step is not finite), the minimum-norm least-squares step by SVD.
pub fn newton_step(j: &StoredMatrix, r: &DVector<f64>, cache: &LuCache) -> Option<DVector<f64>> {
    if let Some(step) = cache.solve(j, r) {
        return Some(-step);
    }
    let svd = j.to_dense().svd(true, true);
    let largest = svd.singular_values.max();
    let step = svd.solve(r, 1e-14 * largest).ok()?;
    step.iter().all(|v| v.is_finite()).then(|| -step)
}

/// What [`NewtonLu`] needs of a problem besides its residual: the Newton step at a point
/// (the problem chooses the Jacobian, fresh, chord or Broyden, and the linear solve).
pub trait NewtonStep {
    /// −J(x)⁻¹ r at x, where r = F(x).
    fn newton_step(&self, x: &DVector<f64>, r: &DVector<f64>) -> Result<DVector<f64>, ArgminError>;
}

impl<S: SquareSystem + ?Sized> NewtonStep for AdapterRef<'_, '_, S> {
    fn newton_step(&self, x: &DVector<f64>, r: &DVector<f64>) -> Result<DVector<f64>, ArgminError> {
        let step = match self.0.system.frozen_jacobian() {
            // A plain chord step needs no copy of the frozen Jacobian.
            Some(frozen) if !self.0.broyden => newton_step(frozen, r, self.0.lu),
            _ => newton_step(&Adapter::jacobian(self.0, x)?, r, self.0.lu),
        };
        step.ok_or_else(|| ArgminError::msg("no Newton step"))
    }
}

/// Newton's method as an argmin solver: LU step, Armijo backtracking on ½‖F‖², and the
/// increment test. Its cost is ‖F‖∞.
#[derive(Debug, Clone)]
pub struct NewtonLu {
    /// Armijo constant of the sufficient-decrease test.
    armijo: f64,
    /// Smallest damping factor tried.
    min_damping: f64,
    /// Relative increment below which the iteration has converged (0: off).
    step_tol: f64,
    /// The line search found no decrease at increments of rounding size, after the
    /// residual had already fallen far below its starting value.
    stagnated: bool,
    /// The line search found no decrease at all: the iteration stops.
    stuck: bool,
    /// ‖F‖∞ at the start.
    initial: f64,
    /// The increment test was met.
    small_increment: bool,
    /// The tolerance the iteration is run to.
    tol: f64,
    /// Take the last iterate on the contraction, unevaluated (a solve judged afterwards, `NewtonSettings::judged_afterwards`).
    predict: bool,
    /// The predicted iterate, its estimated ‖F‖∞, and the last evaluated iterate.
    predicted: Option<Prediction>,
    /// A chord iteration (constant Jacobian): it stops once a step above `tol` contracts
    /// ‖F‖∞ by less than `chord_contraction`, or does not decrease it at all, for its
    /// Jacobian is then stale and a fresh one is cheaper than more chord steps.
    chord: bool,
    /// See [`NewtonSettings::chord_contraction`].
    chord_contraction: f64,
    /// See [`NewtonSettings::predict_contraction`].
    predict_contraction: f64,
    /// The chord converged too slowly.
    slow: bool,
}

/// An iterate taken without evaluating its residual: where the observed contraction
/// Θ = ‖F_{k+1}‖/‖F_k‖ of a full step puts the next residual, Θ ‖F_{k+1}‖, below the
/// tolerance with room to spare.
#[derive(Debug, Clone)]
struct Prediction {
    x: DVector<f64>,
    residual_inf: f64,
    from: DVector<f64>,
}

impl NewtonLu {
    /// A solver to `tol` with the increment test at `step_tol` (relative to 1 + ‖x‖∞).
    pub fn new(step_tol: f64, tol: f64) -> Self {
        NewtonLu {
            armijo: 1e-4,
            min_damping: 1.0 / 1024.0,
            step_tol,
            stagnated: false,
            stuck: false,
            initial: f64::INFINITY,
            small_increment: false,
            tol,
            predict: false,
            predicted: None,
            chord: false,
            chord_contraction: 0.5,
            predict_contraction: 0.25,
            slow: false,
        }
    }

    /// Also take the last iterate unevaluated once the contraction (at most `limit`)
    /// predicts that it meets the tolerance (see [`NewtonSettings::predict_contraction`]).
    pub fn predicting(mut self, limit: f64) -> Self {
        self.predict = true;
        self.predict_contraction = limit;
        self
    }

    /// A chord iteration: stopped once a step contracts by less than `limit` (see
    /// [`NewtonSettings::chord_contraction`]).
    pub fn as_chord(mut self, limit: f64) -> Self {
        self.chord = true;
        self.chord_contraction = limit;
        self
    }
}

type NewtonState = IterState<DVector<f64>, (), DMatrix<f64>, (), DVector<f64>, f64>;

impl<O> Solver<O, NewtonState> for NewtonLu
where
    O: Operator<Param = DVector<f64>, Output = DVector<f64>> + NewtonStep,
{
    fn name(&self) -> &str {
        "Newton (LU, Armijo)"
    }

    fn init(
        &mut self,
        problem: &mut Problem<O>,
        state: NewtonState,
    ) -> Result<(NewtonState, Option<KV>), ArgminError> {
        let x = state
            .get_param()
            .ok_or_else(|| ArgminError::msg("Newton: no initial point"))?
            .clone();
        let r = problem.apply(&x)?;
        let cost = r.amax();
        self.initial = cost;
        Ok((state.residuals(r).cost(cost), None))
    }

    fn next_iter(
        &mut self,
        problem: &mut Problem<O>,
        mut state: NewtonState,
    ) -> Result<(NewtonState, Option<KV>), ArgminError> {
        let x = state
            .take_param()
            .ok_or_else(|| ArgminError::msg("Newton: no point"))?;
        let r = match state.get_residuals() {
            Some(r) => r.clone(),
            None => problem.apply(&x)?,
        };
        let step = problem.problem("Newton step", |p| p.newton_step(&x, &r))?;
        let scale = 1.0 + x.amax();
        if step.amax() <= self.step_tol * scale {
            // The increment test is on the step itself, before any decrease is asked
            // for: at a residual's rounding floor no step decreases it, yet the point is
            // determined to the step's size.
            let trial = &x + &step;
            self.small_increment = true;
            let rt = problem.apply(&trial)?;
            let (x, r) = if rt.amax() <= r.amax() {
                (trial, rt)
            } else {
                (x, r)
            };
            let cost = r.amax();
            return Ok((state.param(x).residuals(r).cost(cost), None));
        }
        let f0 = r.norm_squared();
        let mut damping = 1.0;
        loop {
            let trial = &x + &step * damping;
            let rt = problem.apply(&trial)?;
            if rt.norm_squared() <= (1.0 - 2.0 * self.armijo * damping) * f0 {
                let cost = rt.amax();
                let contraction = cost / r.amax();
                if self.chord && cost > self.tol && contraction > self.chord_contraction {
                    self.slow = true;
                }
                if self.predict
                    && damping == 1.0
                    && cost > self.tol
                    && contraction <= self.predict_contraction
                    && contraction * cost <= self.tol
                {
                    let next = problem.problem("Newton step", |p| p.newton_step(&trial, &rt))?;
                    self.predicted = Some(Prediction {
                        x: &trial + next,
                        residual_inf: contraction * cost,
                        from: trial.clone(),
                    });
                }
                return Ok((state.param(trial).residuals(rt).cost(cost), None));
            }
            if self.chord {
                // A chord step that does not decrease the residual is stale, not short:
                // backtracking along it would only spend evaluations.
                self.slow = true;
                return Ok((state.param(x).residuals(r), None));
            }
            damping *= 0.5;
            if damping < self.min_damping {
                // No decrease along the Newton direction. A rounding floor if the step is
                // of rounding size and Newton had already brought the residual far down;
                // otherwise a poor direction (a stale chord, a singular Jacobian).
                self.stuck = true;
                self.stagnated =
                    step.amax() <= 1e-8 * (1.0 + x.amax()) && r.amax() <= 1e-4 * self.initial;
                return Ok((state.param(x).residuals(r), None));
            }
        }
    }

    fn terminate(&mut self, _state: &NewtonState) -> TerminationStatus {
        if self.slow {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "the chord Jacobian is stale: the residual contracts slowly".into(),
            ));
        }
        if self.predicted.is_some() {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "the contraction predicts the last iterate below the tolerance".into(),
            ));
        }
        if self.small_increment {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "the Newton increment fell below step_tol".into(),
            ));
        }
        if self.stuck {
            return TerminationStatus::Terminated(TerminationReason::SolverExit(
                "no decrease of the residual along the Newton direction".into(),
            ));
        }
        TerminationStatus::NotTerminated
    }
}

/// The outcome of one Newton phase.
struct Phase {
    /// Best point evaluated.
    x: DVector<f64>,
    iterations: u64,
    reason: String,
    small_increment: bool,
    stagnated: bool,
    /// The chord Jacobian was found stale.
    stale: bool,
    prediction: Option<Prediction>,
}

/// One Newton phase from `x0`.
fn newton_phase<S: SquareSystem + ?Sized>(
    adapter: &Adapter<'_, S>,
    x0: DVector<f64>,
    settings: &NewtonSettings,
) -> Phase {
    let mut solver = NewtonLu::new(settings.step_tol, settings.tol);
    if settings.judged_afterwards {
        solver = solver.predicting(settings.predict_contraction);
    }
    if adapter.system.frozen_jacobian().is_some() {
        solver = solver.as_chord(settings.chord_contraction);
    }
    let run = Executor::new(AdapterRef(adapter), solver)
        .configure(|s| {
            s.param(x0.clone())
                .max_iters(settings.max_iters)
                .target_cost(settings.tol)
        })
        .run();
    match run {
        Ok(mut result) => {
            let solver = &mut result.solver;
            let (small, stagnated, stale) = (solver.small_increment, solver.stagnated, solver.slow);
            let prediction = solver.predicted.take();
            let (x, iters, reason) = outcome(Ok(result.state), x0, "Newton");
            let reason = if stagnated {
                "no decrease of the residual along the Newton direction".to_string()
            } else {
                reason
            };
            // A prediction ends the phase at the step it is made (no other exit can have
            // been taken), and the predicted step is an iteration of its own.
            Phase {
                x,
                iterations: iters + u64::from(prediction.is_some()),
                reason,
                small_increment: small,
                stagnated,
                stale,
                prediction,
            }
        }
        Err(e) => Phase {
            x: x0,
            iterations: 0,
            reason: format!("Newton failed: {e}"),
            small_increment: false,
            stagnated: false,
            stale: false,
            prediction: None,
        },
    }
}

/// Solve F(x) = 0 from `x0`.
pub fn solve<S: SquareSystem + ?Sized>(
    system: &S,
    x0: DVector<f64>,
    settings: &NewtonSettings,
) -> NewtonReport {
    solve_with(system, x0, settings, &LuCache::new(settings.linear_solver))
}

/// [`solve`], factorising through `lu` (which keeps the last factorisation for the
/// caller's next solve with the same matrix).
pub fn solve_with<S: SquareSystem + ?Sized>(
    system: &S,
    x0: DVector<f64>,
    settings: &NewtonSettings,
    lu: &LuCache,
) -> NewtonReport {
    let adapter = Adapter::new(system, x0.len(), settings.broyden, lu);
    let inf = |x: &DVector<f64>| adapter.residual(x).amax();
    // The best point with its ‖F‖∞, kept here rather than re-read from the adapter's
    // few cached residuals (a long solve would have dropped the start's).
    let mut best_inf = inf(&x0);
    let mut best = x0;
    let mut iterations = 0;
    let mut used_trust_region = false;
    let mut small_increment = false;
    let mut stagnated = false;
    let mut stop_reason = String::from("converged at the initial guess");

    let mut stale = false;
    // Where the last iterate was predicted: the iterate the prediction was made from,
    // the last one evaluated (the chord Jacobian is current there).
    let mut predicted_from = None;
    if best_inf > settings.tol {
        let phase = newton_phase(&adapter, best.clone(), settings);
        stale = phase.stale;
        iterations += phase.iterations;
        stop_reason = phase.reason;
        (small_increment, stagnated) = (phase.small_increment, phase.stagnated);
        match phase.prediction {
            Some(p) => {
                (best, best_inf) = (p.x, p.residual_inf);
                predicted_from = Some(p.from);
            }
            None => {
                let phase_inf = inf(&phase.x);
                if phase_inf <= best_inf {
                    (best, best_inf) = (phase.x, phase_inf);
                }
            }
        }
    }
    // A stale chord is left to the caller, who has a fresh Jacobian to offer; a trust
    // region on the stale one would only spend evaluations.
    let done = small_increment || best_inf <= settings.tol;
    if !done && !stagnated && !stale && settings.max_trust_iters > 0 {
        used_trust_region = true;
        let (x, iters, reason) = trust_region(&adapter, best.clone(), settings);
        iterations += iters;
        stop_reason = format!("trust region: {reason}");
        let x_inf = inf(&x);
        if x_inf < best_inf {
            (best, best_inf) = (x, x_inf);
        }
        // Polish: near a root Newton converges quadratically (no prediction: the
        // point must be evaluated to be compared with the best so far).
        let polish = NewtonSettings {
            judged_afterwards: false,
            ..*settings
        };
        let phase = newton_phase(&adapter, best.clone(), &polish);
        iterations += phase.iterations;
        let phase_inf = inf(&phase.x);
        if phase_inf <= best_inf {
            (best, best_inf) = (phase.x, phase_inf);
            stop_reason = format!("polish: {}", phase.reason);
            stagnated = phase.stagnated;
        }
    }
    let residual_inf = best_inf;
    NewtonReport {
        converged: residual_inf <= settings.tol,
        jacobian: adapter.final_chord(predicted_from.as_ref().unwrap_or(&best)),
        x: best,
        residual_inf,
        iterations,
        residual_evaluations: adapter.residuals.get(),
        jacobian_evaluations: adapter.jacobians.get(),
        used_trust_region,
        stop_reason,
        // (A step below the increment test's size that leaves the residual above the
        // tolerance is not accepted; nor is it taken for the floor, which it need not be:
        // at a singular Jacobian, such as the free sphere's, the steps are small too.)
        stagnated: stagnated && residual_inf > settings.tol,
        predicted: predicted_from.is_some(),
    }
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
    mut round: impl FnMut(&DVector<f64>) -> Result<Round>,
    thawed: impl Fn(&DVector<f64>) -> Result<f64>,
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
        stagnated: false,
        jacobian: None,
        predicted: false,
    };
    for _ in 0..FROZEN_ROUNDS {
        let Round { report, frozen } = match round(&total.x) {
            Ok(r) => r,
            Err(e) => {
                total.stop_reason = e.to_string();
                break;
            }
        };
        // (And one residual evaluation for the judgement below.)
        total.add_work(&report);
        total.residual_evaluations += 1;
        total.used_trust_region |= report.used_trust_region;
        let residual = match thawed(&report.x) {
            Ok(r) => r,
            Err(e) => {
                total.stop_reason = e.to_string();
                break;
            }
        };
        if residual.is_finite() {
            total.x = report.x.clone();
            total.residual_inf = residual;
        }
        total.stagnated = report.stagnated;
        total.jacobian = report.jacobian;
        // Without a frozen discretisation the round solved the problem itself, so its
        // own convergence (residual or increment) stands.
        if residual <= tol || report.converged && !frozen {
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
        Ok(Adapter::jacobian(self.0, x)?.to_dense())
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
        fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
            Ok(DVector::from_vec(vec![
                1.0 - x[0],
                10.0 * (x[1] - x[0] * x[0]),
            ]))
        }
        fn jacobian(&self, x: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
            let j = DMatrix::from_row_slice(2, 2, &[-1.0, 0.0, -20.0 * x[0], 10.0]);
            Ok((self.residual(x)?, j))
        }
    }

    /// x = (1, 2) by a chord: F(x) = (x0 − 1 + (x0 − 1)², x1 − 2 + (x1 − 2)²) with the
    /// constant Jacobian `chord`; counts the residuals it evaluates and the points.
    struct Chord {
        chord: StoredMatrix,
        points: RefCell<Vec<DVector<f64>>>,
    }
    impl Chord {
        fn new(chord: DMatrix<f64>) -> Self {
            Chord {
                chord: StoredMatrix::Dense(chord),
                points: RefCell::new(Vec::new()),
            }
        }
        fn exact(x: &DVector<f64>) -> DVector<f64> {
            let (a, b) = (x[0] - 1.0, x[1] - 2.0);
            DVector::from_vec(vec![a + a * a, b + b * b])
        }
    }
    impl SquareSystem for Chord {
        fn residual(&self, x: &DVector<f64>) -> Result<DVector<f64>> {
            self.points.borrow_mut().push(x.clone());
            Ok(Chord::exact(x))
        }
        fn jacobian(&self, _: &DVector<f64>) -> Result<(DVector<f64>, DMatrix<f64>)> {
            unreachable!("a chord solve asks for no Jacobian")
        }
        fn frozen_jacobian(&self) -> Option<&StoredMatrix> {
            Some(&self.chord)
        }
    }

    /// Every residual of a solve is evaluated once: the start, each iterate; never the
    /// same point twice (the start, the best point and the last iterate are compared).
    #[test]
    fn no_point_is_evaluated_twice() {
        let system = Chord::new(DMatrix::identity(2, 2));
        let r = solve(
            &system,
            DVector::from_vec(vec![1.1, 2.1]),
            &NewtonSettings::default(),
        );
        assert!(r.converged, "{r:?}");
        let points = system.points.borrow();
        for (i, a) in points.iter().enumerate() {
            assert!(!points[..i].contains(a), "point {i} evaluated again: {a}");
        }
        assert_eq!(r.residual_evaluations as usize, points.len());
        assert_eq!(points.len() as u64, r.iterations + 1);
    }

    /// A judged solve takes its last iterate on the observed contraction without
    /// evaluating it; the prediction is honest (the residual there does meet the
    /// tolerance) and it saves exactly that one evaluation.
    #[test]
    fn a_judged_solve_predicts_its_last_iterate_honestly() {
        let start = DVector::from_vec(vec![1.01, 2.01]);
        let plain_system = Chord::new(DMatrix::identity(2, 2));
        let settings = NewtonSettings::builder().tol(1e-10).build().unwrap();
        let plain = solve(&plain_system, start.clone(), &settings);
        let judged_system = Chord::new(DMatrix::identity(2, 2));
        let judged = solve(
            &judged_system,
            start,
            &settings.judged_afterwards(settings.tol()),
        );
        assert!(plain.converged && judged.converged);
        assert!(judged.predicted && !plain.predicted);
        assert_eq!(judged.residual_evaluations + 1, plain.residual_evaluations);
        assert_eq!(judged.iterations, plain.iterations);
        // The predicted point is the plain solve's last iterate, and it meets the
        // tolerance where it is finally evaluated.
        assert_eq!(judged.x, plain.x);
        let actual = Chord::exact(&judged.x).amax();
        assert!(
            actual <= settings.tol,
            "predicted point has ‖F‖ = {actual:e}"
        );
        assert!(
            judged.residual_inf >= 0.1 * actual,
            "estimate {} vs {actual}",
            judged.residual_inf
        );
    }

    /// A chord whose Jacobian is stale (here of the wrong sign) stops after one step
    /// instead of backtracking along a useless direction.
    #[test]
    fn a_stale_chord_stops_at_once() {
        let system = Chord::new(-DMatrix::identity(2, 2));
        let r = solve(
            &system,
            DVector::from_vec(vec![1.1, 2.1]),
            &NewtonSettings::default(),
        );
        assert!(!r.converged);
        assert!(r.stop_reason.contains("stale"), "{}", r.stop_reason);
        assert_eq!(r.residual_evaluations, 2, "the start and one trial step");
        // A chord that contracts, but slowly (Θ ≈ 0.9), stops too.
        let slow = Chord::new(DMatrix::identity(2, 2) * 10.0);
        let r = solve(
            &slow,
            DVector::from_vec(vec![1.01, 2.01]),
            &NewtonSettings::default(),
        );
        assert!(
            !r.converged && r.stop_reason.contains("stale"),
            "{}",
            r.stop_reason
        );
        assert_eq!(r.residual_evaluations, 2);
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
