//! Solves: a Newton phase, the trust-region fallback and its polish, and solves in
//! frozen-discretisation rounds.

use super::*;

/// The outcome of one Newton phase.
struct Phase {
    /// Best point evaluated.
    pub(super) x: DVector<f64>,
    pub(super) iterations: u64,
    pub(super) reason: String,
    pub(super) small_increment: bool,
    pub(super) stagnated: bool,
    /// The chord Jacobian was found stale.
    pub(super) stale: bool,
    pub(super) prediction: Option<Prediction>,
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
