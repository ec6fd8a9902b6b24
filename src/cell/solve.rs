//! One solve: a guess in, a converged and checked [`Solution`] out (or a reasoned failure).

use super::error::EvaluationError;
use super::observables::{self, Margins, Observables, ProfileRow, Violation};
use super::shooting::UNKNOWNS;
use super::shooting::{Discretisation, Method, ShootError, Shooting, Tally};
use super::shooting::{Shot, Unknowns};
use crate::model::binding::binding_force;
use crate::model::Params;
use crate::numerics;
use crate::numerics::newton::{self, NewtonSettings, SquareSystem, StoredMatrix};
use nalgebra::{DMatrix, DVector};
use std::cell::RefCell;
use std::f64::consts::PI;
use std::time::Instant;

/// Settings of a solve.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct SolverSettings {
    /// Integration method of the shooting map.
    pub method: Method,
    /// Newton settings (tolerance on ‖r‖∞ and iteration limits).
    pub newton: NewtonSettings,
}

impl SolverSettings {
    /// The Newton settings in force: an adaptive shooting map is only defined to about its
    /// integration tolerance (re-adapted grids differ by that much), so Newton converges to
    /// max(tol_newton, 2 tol_integration). The default 1e-11 keeps 1e-10.
    pub fn effective_newton(&self) -> NewtonSettings {
        self.newton
            .with_tol(effective_tol(self.newton.tol(), self.method))
    }
}

/// max(tol_newton, 2 tol_integration) for the adaptive method, tol_newton for RK4.
pub fn effective_tol(newton_tol: f64, method: Method) -> f64 {
    match method {
        Method::Adaptive { tol } => newton_tol.max(2.0 * tol),
        Method::Rk4 { .. } => newton_tol,
    }
}

/// The corrector settings of a continuation of the cell with `method`: the Newton
/// tolerance in force for it, the continuation's iteration limits, and Broyden updates of
/// the chord Jacobian (a shooting Jacobian costs five integrations; a Broyden update none).
pub fn corrector_newton(newton_tol: f64, method: Method) -> NewtonSettings {
    NewtonSettings::corrector()
        .with_tol(effective_tol(newton_tol, method))
        .with_broyden(true)
}

/// Work of one solve.
#[derive(Debug, Clone, Copy, PartialEq, Default, serde::Serialize)]
pub struct Work {
    /// Newton iterations (all phases).
    pub newton_iterations: u64,
    /// Shooting integrations (residuals, Jacobian columns, the final checked shot).
    pub shooting_integrations: u64,
    /// Whether the trust-region fallback was needed.
    pub used_trust_region: bool,
    /// Wall time in milliseconds.
    pub wall_ms: f64,
}

/// A converged solution with its observables, identities and validity.
#[derive(Debug, Clone)]
pub struct Solution {
    /// Parameters it solves.
    pub params: Params,
    /// The eight unknowns.
    pub unknowns: Unknowns,
    /// Observables and identities.
    pub observables: Observables,
    /// The residual of the shot (on the method's own discretisation).
    pub residual: [f64; UNKNOWNS],
    /// Validity margins (positive: valid).
    pub margins: Margins,
    /// Violated validity conditions (empty: physical, and as accurate as asked).
    pub violations: Vec<Violation>,
    /// The estimated error: the largest identity violation
    /// ([`Observables::estimated_error`]).
    pub estimated_error: f64,
    /// The bound `estimated_error` must meet for the solution to be valid
    /// ([`Method::identity_bound`]).
    pub error_bound: f64,
    /// Solver work.
    pub work: Work,
    /// Method used.
    pub method: Method,
}

impl Solution {
    /// Whether every validity condition holds (the accuracy bound included).
    pub fn is_valid(&self) -> bool {
        self.violations.is_empty()
    }

    /// The profile along φ (re-integrates once, keeping the trajectory).
    pub fn profile(&self) -> Result<Vec<ProfileRow>, ShootError> {
        let shooting = Shooting::new(self.params, self.method);
        let shot = shooting.shoot(&self.unknowns, true)?;
        Ok(observables::profile(
            &self.params,
            &self.unknowns,
            &shot,
            observables::PROFILE_CONTACT_SAMPLES,
        ))
    }
}

/// Why a solve failed.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum SolveError {
    /// Newton (and the trust-region fallback) did not reach the tolerance.
    #[error(
        "no convergence: best residual {best_residual:.3e} after {iterations} iterations ({reason})"
    )]
    NotConverged {
        /// Best ‖r‖∞ reached.
        best_residual: f64,
        /// Iterations spent.
        iterations: u64,
        /// Shooting integrations spent.
        shooting_integrations: u64,
        /// Why the last phase stopped.
        reason: String,
        /// Best point reached.
        best: Unknowns,
    },
    /// The converged point could not be re-evaluated.
    #[error("converged point cannot be evaluated: {0}")]
    Shoot(#[from] ShootError),
}

/// The shooting map on a frozen step grid: a smooth function of the unknowns, so Newton
/// converges quadratically instead of stalling on the noise of re-adapted grids.
struct OnGrid<'g> {
    /// The map, counting in the budget's tally.
    shooting: Shooting<'g>,
    grid: Option<&'g [f64]>,
    /// A Jacobian to iterate with instead of differentiating (a chord).
    chord: Option<&'g StoredMatrix>,
    /// The residual at the point the grid was adapted at (known without integrating).
    known: Option<(&'g DVector<f64>, &'g [f64; UNKNOWNS])>,
    /// The steps taken and the most allowed (see [`Steps`]).
    steps: &'g Steps,
    /// Where a replayed shot passes the adaptive method's error test it is kept here, as
    /// the point's judgement (see [`Shot::max_error`]).
    judged: &'g RefCell<Option<Judged>>,
}

impl SquareSystem for OnGrid<'_> {
    fn residual(&self, x: &DVector<f64>) -> numerics::Result<DVector<f64>> {
        if let Some((at, r)) = self.known {
            if at == x {
                return Ok(DVector::from_column_slice(r));
            }
        }
        let unknowns = Unknowns::from_slice(x.as_slice());
        self.steps.check()?;
        let Some(grid) = self.grid else {
            return self
                .shooting
                .residual_on(&unknowns, None)
                .map(|r| DVector::from_column_slice(&r))
                .map_err(numerics::Error::from);
        };
        let shot = self
            .shooting
            .shoot_with(&unknowns, Discretisation::Replay(grid), true)?;
        let r = DVector::from_column_slice(&shot.residual);
        if shot.passes_error_test() {
            *self.judged.borrow_mut() = Some(Judged { x: x.clone(), shot });
        }
        Ok(r)
    }
    fn jacobian(&self, x: &DVector<f64>) -> numerics::Result<(DVector<f64>, DMatrix<f64>)> {
        let unknowns = Unknowns::from_slice(x.as_slice());
        self.steps.check()?;
        self.shooting
            .jacobian_on(&unknowns, &[], self.grid)
            .map(|(shot, j)| (DVector::from_column_slice(&shot.residual), j))
            .map_err(numerics::Error::from)
    }
    fn frozen_jacobian(&self) -> Option<&StoredMatrix> {
        self.chord
    }
}

/// Integration steps a solve took and the most it may take: past them every further
/// integration fails at once ("work budget spent"), so a solve whose shots grow costly
/// (grids of many steps at extreme binding) ends after a bounded amount of work. The
/// shooting counts the steps (and integrations) in the budget's [`Tally`] where it
/// integrates.
#[derive(Debug, Default)]
pub struct Steps {
    tally: Tally,
    most: Option<u64>,
}

impl Steps {
    /// No bound.
    pub fn unbounded() -> Self {
        Steps::default()
    }
    /// At most `most` steps.
    pub fn at_most(most: u64) -> Self {
        Steps {
            tally: Tally::new(),
            most: Some(most),
        }
    }
    /// The steps taken.
    pub fn taken(&self) -> u64 {
        self.tally.steps()
    }
    /// The integrations made.
    pub fn integrations(&self) -> u64 {
        self.tally.integrations()
    }
    /// `Err` once the budget is spent.
    fn check(&self) -> Result<(), EvaluationError> {
        match self.most {
            Some(most) if self.tally.steps() >= most => Err(EvaluationError::WorkSpent { most }),
            _ => Ok(()),
        }
    }
}

/// The adaptive shot at a point, with its trajectories: the rounds' judgement, the next
/// round's frozen grid and the solution's evaluation all come from it.
struct Judged {
    x: DVector<f64>,
    shot: Shot,
}

/// A frozen-grid Newton solve of the shooting map, with the integrations it made and the
/// adaptive shot at its result (if it was shot).
pub struct FrozenSolve {
    /// The Newton report (its evaluation counts are Newton's; `integrations` counts the
    /// shooting integrations).
    pub report: newton::NewtonReport,
    /// Shooting integrations made, each counted once.
    pub integrations: u64,
    /// The adaptive shot (with trajectories) at `report.x`, if one was made there.
    pub shot: Option<Shot>,
}

/// Newton on the shooting map in frozen-grid rounds ([`newton::solve_in_rounds`]), as a
/// Broyden-updated chord iteration from `chord` where one is given (falling back to
/// Newton if the chord does not converge). Each adaptive shot serves three purposes at
/// once: the judgement of one round, the frozen grid (and first residual) of the next,
/// and the evaluation of the result.
pub fn newton_frozen(
    shooting: &Shooting,
    guess: &Unknowns,
    settings: &NewtonSettings,
    chord: Option<&DMatrix<f64>>,
) -> FrozenSolve {
    newton_frozen_within(shooting, guess, settings, chord, &Steps::unbounded())
}

/// [`newton_frozen`] within the step budget `steps` (which counts the steps taken).
pub fn newton_frozen_within(
    shooting: &Shooting,
    guess: &Unknowns,
    settings: &NewtonSettings,
    chord: Option<&DMatrix<f64>>,
    steps: &Steps,
) -> FrozenSolve {
    // Counted in the budget's tally, from here on.
    let shooting = &Shooting::counted(shooting.params, shooting.method, &steps.tally);
    let before = steps.integrations();
    let judged: RefCell<Option<Judged>> = RefCell::new(None);
    let judge = |x: &DVector<f64>| -> numerics::Result<f64> {
        if let Some(j) = &*judged.borrow() {
            if &j.x == x {
                return Ok(amax(&j.shot.residual));
            }
        }
        let unknowns = Unknowns::from_slice(x.as_slice());
        steps.check()?;
        let shot = shooting.shoot(&unknowns, true)?;
        let r = amax(&shot.residual);
        *judged.borrow_mut() = Some(Judged { x: x.clone(), shot });
        Ok(r)
    };
    let finish = |report: newton::NewtonReport| {
        let shot = judged
            .borrow_mut()
            .take()
            .filter(|j| j.x == report.x)
            .map(|j| j.shot);
        FrozenSolve {
            report,
            integrations: steps.integrations() - before,
            shot,
        }
    };
    let start = guess.to_vector();
    if let Ok(r) = judge(&start) {
        if r <= settings.tol() {
            return finish(newton::NewtonReport::converged_at_start(start, r));
        }
    }
    let chord = chord.map(|j| StoredMatrix::Dense(j.clone()));
    let rounds = |chord: Option<&StoredMatrix>| {
        let inner = settings
            .with_broyden(chord.is_some())
            .judged_afterwards(0.5 * settings.tol());
        newton::solve_in_rounds(
            start.clone(),
            settings.tol(),
            |x| {
                // The grid adapted at x, from its judgement: made here where x was not
                // judged already (its residual then starts the round as well).
                let adapted = || {
                    judged
                        .borrow()
                        .as_ref()
                        .filter(|j| &j.x == x)
                        .map(|j| (j.shot.grid.clone(), j.shot.residual))
                };
                if shooting.method.replays() && adapted().is_none() {
                    // Unshootable: the round runs unfrozen and fails there.
                    let _ = judge(x);
                }
                let (grid, known) = adapted().unzip();
                let grid = grid.filter(|g| !g.is_empty() && shooting.method.replays());
                let system = OnGrid {
                    shooting: *shooting,
                    grid: grid.as_deref(),
                    chord,
                    known: known.as_ref().filter(|_| grid.is_some()).map(|r| (x, r)),
                    steps,
                    judged: &judged,
                };
                Ok(newton::Round {
                    report: newton::solve(&system, x.clone(), &inner),
                    frozen: grid.is_some(),
                })
            },
            judge,
        )
    };
    let report = match chord.as_ref().map(|j| rounds(Some(j))) {
        Some(r) if r.converged => r,
        Some(failed) => {
            let mut r = rounds(None);
            r.add_work(&failed);
            r
        }
        None => rounds(None),
    };
    finish(report)
}

fn amax(r: &[f64; UNKNOWNS]) -> f64 {
    r.iter().fold(0.0f64, |m, v| m.max(v.abs()))
}

/// Solve at `params` from `guess`.
pub fn solve(
    params: &Params,
    guess: &Unknowns,
    settings: &SolverSettings,
) -> Result<Solution, SolveError> {
    solve_near(params, guess, settings, None)
}

/// Solve at `params` from `guess`, iterating with `jacobian` (dr/dx at or near the guess,
/// e.g. a continuation's at the branch point the guess comes from) instead of
/// differentiating, where it is given and suffices.
pub fn solve_near(
    params: &Params,
    guess: &Unknowns,
    settings: &SolverSettings,
    jacobian: Option<&DMatrix<f64>>,
) -> Result<Solution, SolveError> {
    solve_within(params, guess, settings, jacobian, &Steps::unbounded())
}

/// [`solve_near`] within the step budget `steps` (which counts the steps taken): past it,
/// the solve fails ([`SolveError::NotConverged`], its reason naming the budget).
pub fn solve_within(
    params: &Params,
    guess: &Unknowns,
    settings: &SolverSettings,
    jacobian: Option<&DMatrix<f64>>,
    steps: &Steps,
) -> Result<Solution, SolveError> {
    let start = Instant::now();
    let shooting = Shooting::new(*params, settings.method);
    let FrozenSolve {
        report,
        integrations: integrated,
        shot,
    } = newton_frozen_within(
        &shooting,
        guess,
        &settings.effective_newton(),
        jacobian,
        steps,
    );
    if !report.converged {
        return Err(SolveError::NotConverged {
            best_residual: report.residual_inf,
            iterations: report.iterations,
            shooting_integrations: integrated,
            reason: report.stop_reason,
            best: Unknowns::from_slice(report.x.as_slice()),
        });
    }
    let unknowns = Unknowns::from_slice(report.x.as_slice());
    // The judgement's shot at the result is its evaluation (one more where there is none).
    let (mut solution, evaluated) = match shot {
        Some(shot) => (evaluate_shot(params, &unknowns, settings.method, &shot), 0),
        None => {
            let tally = Tally::new();
            let shot =
                Shooting::counted(*params, settings.method, &tally).shoot(&unknowns, true)?;
            let solution = evaluate_shot(params, &unknowns, settings.method, &shot);
            (solution, tally.integrations())
        }
    };
    solution.work = Work {
        newton_iterations: report.iterations,
        shooting_integrations: integrated + evaluated,
        used_trust_region: report.used_trust_region,
        wall_ms: start.elapsed().as_secs_f64() * 1e3,
    };
    Ok(solution)
}

/// Observables, margins and violations at given unknowns (one shot with trajectory).
pub fn evaluate(params: &Params, x: &Unknowns, method: Method) -> Result<Solution, ShootError> {
    let shooting = Shooting::new(*params, method);
    let shot = shooting.shoot(x, true)?;
    Ok(evaluate_shot(params, x, method, &shot))
}

/// [`evaluate`] from the shot (with trajectories) at `x`.
pub fn evaluate_shot(params: &Params, x: &Unknowns, method: Method, shot: &Shot) -> Solution {
    let margins = observables::margins(params, x, shot);
    let observables = observables::observables(params, x, shot);
    let mut violations = margins.violations();
    let estimated_error = observables.estimated_error(params.p0());
    let error_bound = method.identity_bound();
    // Not `<=`: a NaN estimate misses its bound too.
    if !(estimated_error <= error_bound) {
        violations.push(Violation::AccuracyNotMet);
    }
    Solution {
        estimated_error,
        error_bound,
        params: *params,
        unknowns: *x,
        observables,
        residual: shot.residual,
        violations,
        margins,
        work: Work::default(),
        method,
    }
}

/// The free sphere with a contact estimated from linearised force balance: the binding
/// force on the undeformed lower hemisphere is carried by the contact pressure over
/// π ū_c². Exact (no contact) where ρ̄_l = 0 or γ̄ = 0.
pub fn sphere_guess(p: &Params) -> Unknowns {
    let mut guess = Unknowns::free_sphere(p);
    let bound = p.rho_l.min(1.0);
    if p.gamma * bound <= 0.0 {
        return guess;
    }
    // ∫_{π/2}^{π} γ̄ f̄_b cos²φ 2π (½ sin φ)(½) dφ on the sphere, by Simpson's rule.
    let n = 64;
    let integrand = |phi: f64| {
        let h = 0.5 * (1.0 + phi.cos());
        p.gamma * binding_force(p.kappa, p.h0, h, bound) * phi.cos().powi(2) * 0.5 * PI * phi.sin()
    };
    let (a, b) = (0.5 * PI, PI);
    let dx = (b - a) / n as f64;
    let mut sum = integrand(a) + integrand(b);
    for k in 1..n {
        sum += integrand(a + k as f64 * dx) * if k % 2 == 1 { 4.0 } else { 2.0 };
    }
    let force_km = sum * dx / 3.0;
    let contact_pressure = p.p0() + p.gamma * binding_force(p.kappa, p.h0, 0.0, bound);
    let u_c = (force_km / (PI * contact_pressure)).sqrt().min(0.45);
    guess.contact_angle = 2.0 * u_c.asin();
    guess
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::model::ParamName;

    #[test]
    fn sphere_guess_is_exact_without_ligands() {
        let p = Params::default().with(ParamName::RhoL, 0.0);
        let s = solve(&p, &sphere_guess(&p), &SolverSettings::default()).unwrap();
        assert_eq!(s.work.newton_iterations, 0);
        let o = s.observables;
        assert!(
            (o.p_f - 1.0).abs() < 1e-12 && (o.height - 1.0).abs() < 1e-12,
            "{o:?}"
        );
        assert!(o.f_ad == 0.0 && o.residual < 1e-12);
    }

    /// A solve within a step budget converges as an unbounded one does where the budget
    /// suffices, and fails naming the budget, having taken about that many steps, where
    /// it does not.
    #[test]
    fn a_step_budget_bounds_a_solve() {
        let p = Params::default().with(ParamName::RhoL, 0.5);
        let settings = SolverSettings::default();
        let free = Steps::unbounded();
        let s = solve_within(&p, &sphere_guess(&p), &settings, None, &free).unwrap();
        let needed = free.taken();
        assert!(needed > 0);
        let enough = Steps::at_most(needed);
        let t = solve_within(&p, &sphere_guess(&p), &settings, None, &enough).unwrap();
        assert_eq!(s.unknowns, t.unknowns);
        let short = Steps::at_most(needed / 4);
        let e = solve_within(&p, &sphere_guess(&p), &settings, None, &short).unwrap_err();
        assert!(e.to_string().contains("work budget spent"), "{e}");
        assert!(short.taken() < needed, "{} of {needed}", short.taken());
    }

    /// Integrations are counted where they happen, once each: a solve from its own
    /// solution is one adaptive shot (its judgement is its evaluation); a solve from
    /// afar counts at least its iterations, the shots judging them and the grids
    /// frozen, and the same solution is found however the count goes.
    #[test]
    fn integrations_are_counted_once_each() {
        let p = Params::default().with(ParamName::RhoL, 0.5);
        let settings = SolverSettings::default();
        let far = solve(&p, &sphere_guess(&p), &settings).unwrap();
        let again = solve(&p, &far.unknowns, &settings).unwrap();
        assert_eq!(again.work.newton_iterations, 0);
        assert_eq!(again.work.shooting_integrations, 1);
        assert_eq!(again.unknowns, far.unknowns);
        // Per frozen round: a grid (or the last judgement's), the Newton residuals and
        // Jacobians, one judgement.
        assert!(
            far.work.shooting_integrations >= far.work.newton_iterations + 2,
            "{:?}",
            far.work
        );
    }

    #[test]
    fn sanity_value() {
        // MODEL.md §7's value is at the printed γ̄ = 1e-4.
        let p = Params::default()
            .with(ParamName::Gamma, 1e-4)
            .with(ParamName::RhoL, 0.5);
        let s = solve(&p, &sphere_guess(&p), &SolverSettings::default()).unwrap();
        assert!((s.observables.height - 0.9762).abs() < 5e-5);
    }
}
