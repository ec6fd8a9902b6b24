//! Error against run time: one parameter set solved by RK4 at n = 25·2^k steps and by the
//! adaptive method at tolerances 1e-3 … 1e-12, each compared with a reference solved much
//! more tightly, with the median wall time per solve.

use super::reach::ReachError;
use crate::cell::shooting::ShootError;
use crate::cell::solve::sphere_guess;
use crate::cell::{solve, Method, Observables, Solution, SolveError, SolverSettings, Unknowns};
use crate::model::Params;
use crate::numerics::newton::NewtonSettings;
use crate::results::{AccuracyMethod, AccuracyReport, AccuracyRun, FailedRun, SolutionRecord};
use std::time::Instant;

/// Errors below this are rounding, not discretisation, and are left out of order fits.
const ROUNDING_FLOOR: f64 = 1e-12;
/// Runs with fewer steps are pre-asymptotic (a handful of adaptive steps at loose
/// tolerances) and are left out of order fits.
const ASYMPTOTIC_STEPS: usize = 16;

/// Why one setting of a method was not measured.
#[derive(Debug, thiserror::Error)]
pub enum SettingFailure {
    /// Its solve failed.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// Newton did not move from any start (each met the setting's tolerance already).
    #[error(
        "not measured: Newton did not move from {0} (it meets this setting's tolerance already)"
    )]
    NotMoved(&'static str),
    /// The shot at its solution, for the step count, failed.
    #[error(transparent)]
    Shoot(#[from] ShootError),
}

/// Why the accuracy report could not be made.
#[derive(Debug, thiserror::Error)]
pub enum AccuracyError {
    /// The reference solve failed (directly, or where `solve` reached the point first, by
    /// that route too).
    #[error("reference solve: {0} (reach these parameters by a sweep first and start from one of its points: --from SUMMARY --branch NAME --point K)")]
    Reference(Box<ReferenceFailure>),
    /// No setting of a method was measured: each one's failure, in order.
    #[error("{}", .0.iter().map(|(_, why)| why.to_string()).collect::<Vec<_>>().join("; "))]
    NoneMeasured(Vec<(Method, SettingFailure)>),
}

/// Why the reference solve failed.
#[derive(Debug, thiserror::Error)]
pub enum ReferenceFailure {
    /// From the guess given, or from where `solve` reached the point.
    #[error(transparent)]
    Solve(#[from] SolveError),
    /// With bending: the solve at the reference tolerance.
    #[error("with bending: {0}")]
    Bending(String),
    /// From the free sphere, and `solve` could not reach the point.
    #[error("{direct}; by continuation: {reach}")]
    Unreached {
        /// Why the solve from the free sphere failed.
        direct: Box<SolveError>,
        /// Why `solve`'s routes failed.
        reach: Box<ReachError>,
    },
}

fn settings(method: Method, newton_tol: f64) -> SolverSettings {
    SolverSettings {
        method,
        newton: NewtonSettings::default().with_tol(newton_tol),
    }
}

/// Solve with `method`, Newton converged well below the method's own error, with the
/// median wall time of five solves and where they started. From the free-sphere guess;
/// where Newton does not converge from there (a stiff case), from the solution of the
/// setting before (one step coarser), which differs from this one by that setting's
/// larger error, so Newton must move; failing that, RK4 from the reference (its Newton
/// tolerance lies far below its error) and the adaptive method from a guess 1 % of the way
/// from the reference towards the free sphere. Not the reference itself: the adaptive
/// Newton tolerance (no tighter than the method's own) would accept it unchanged, and no
/// error at all would be measured. Only solves that converge are timed, and only those
/// in which Newton moves: a start that already meets this setting's tolerance (the
/// setting before's solution, where the two settings' errors differ by less than it)
/// would repeat that start's errors as this setting's; the next start is tried, and a
/// setting no start measures is reported as not measured.
fn tight_solve(
    p: &Params,
    method: Method,
    reference: &Solution,
    previous: Option<&Unknowns>,
) -> Result<(Solution, f64, &'static str), SettingFailure> {
    // Newton well below the discretisation error where the map allows it: RK4's fixed
    // grid is smooth to rounding; an adaptive map only to about its tolerance.
    let newton_tol = match method {
        Method::Adaptive { tol } => tol.max(1e-12),
        Method::Rk4 { .. } => 1e-13,
    };
    let s = settings(method, newton_tol);
    let fallback = match method {
        Method::Rk4 { .. } => ("the reference", reference.unknowns),
        Method::Adaptive { .. } => ("near the reference", near(reference)),
    };
    let starts = [
        Some(("the free sphere", sphere_guess(p))),
        previous.map(|u| ("the setting before", *u)),
        Some(fallback),
    ];
    let mut why = None;
    for (from, start) in starts.into_iter().flatten() {
        let timed = || {
            let clock = Instant::now();
            solve(p, &start, &s).map(|solution| (solution, clock.elapsed().as_secs_f64()))
        };
        // A solve is deterministic: where the first converges, so do the other four.
        let (mut solution, first) = match timed() {
            Ok(run) => run,
            Err(e) => {
                why = Some(SettingFailure::Solve(e));
                continue;
            }
        };
        if solution.work.newton_iterations == 0 {
            why = Some(SettingFailure::NotMoved(from));
            continue;
        }
        let mut times = vec![first];
        for _ in 1..5 {
            let (again, t) = timed()?;
            solution = again;
            times.push(t);
        }
        times.sort_by(f64::total_cmp);
        return Ok((solution, times[times.len() / 2], from));
    }
    Err(why.expect("the fallback start is always tried"))
}

/// A guess near the reference: 1 % of the way from it towards the free sphere.
fn near(reference: &Solution) -> Unknowns {
    let x = reference.unknowns.to_vector();
    let sphere = sphere_guess(&reference.params).to_vector();
    Unknowns::from_slice((&x + (sphere - &x) * 0.01).as_slice())
}

fn fit_order(runs: &[AccuracyRun]) -> f64 {
    let pts: Vec<(f64, f64)> = runs
        .iter()
        .filter(|r| r.error_height > ROUNDING_FLOOR && r.integration_steps >= ASYMPTOTIC_STEPS)
        .map(|r| ((r.integration_steps as f64).ln(), r.error_height.ln()))
        .collect();
    if pts.len() < 2 {
        return f64::NAN;
    }
    let n = pts.len() as f64;
    let (sx, sy) = pts.iter().fold((0.0, 0.0), |(a, b), p| (a + p.0, b + p.1));
    let (mx, my) = (sx / n, sy / n);
    let (num, den) = pts.iter().fold((0.0, 0.0), |(a, b), p| {
        (a + (p.0 - mx) * (p.1 - my), b + (p.0 - mx).powi(2))
    });
    -num / den
}

/// One method's report from its measured runs and the settings that failed.
fn method_of(
    method: &'static str,
    (runs, failed): (Vec<AccuracyRun>, Vec<FailedRun>),
) -> AccuracyMethod {
    AccuracyMethod {
        method,
        observed_order: fit_order(&runs),
        runs,
        failed,
    }
}

/// A method's setting as a report names it: RK4's steps or the adaptive tolerance.
fn setting_of(method: Method) -> (Option<usize>, Option<f64>) {
    match method {
        Method::Rk4 { steps } => (Some(steps), None),
        Method::Adaptive { tol } => (None, Some(tol)),
    }
}

fn run(
    p: &Params,
    method: Method,
    reference: &Solution,
    previous: Option<&Unknowns>,
) -> Result<(AccuracyRun, Unknowns), SettingFailure> {
    let (s, wall_s, from) = tight_solve(p, method, reference, previous)?;
    let shot = crate::cell::Shooting::new(*p, method).shoot(&s.unknowns, false)?;
    let (o, r): (&Observables, &Observables) = (&s.observables, &reference.observables);
    let (steps, tol) = setting_of(method);
    let unknowns = s.unknowns;
    let run = AccuracyRun {
        steps,
        tol,
        wall_s,
        from,
        newton_iterations: s.work.newton_iterations,
        integration_steps: shot.stats.steps,
        error_f_ad: (o.f_ad - r.f_ad).abs(),
        error_height: (o.height - r.height).abs(),
        error_p_f: (o.p_f - r.p_f).abs(),
    };
    Ok((run, unknowns))
}

/// Run each of `methods`: the runs that converged, and those that did not (a setting too
/// coarse to have a solution near this one), each with why. An error where none did.
fn measure(
    p: &Params,
    methods: impl Iterator<Item = Method>,
    reference: &Solution,
) -> Result<(Vec<AccuracyRun>, Vec<FailedRun>), AccuracyError> {
    let (mut runs, mut failed) = (Vec::new(), Vec::new());
    let mut previous = None;
    for method in methods {
        match run(p, method, reference, previous.as_ref()) {
            Ok((r, unknowns)) => {
                runs.push(r);
                previous = Some(unknowns);
            }
            Err(why) => failed.push((method, why)),
        }
    }
    if runs.is_empty() {
        return Err(AccuracyError::NoneMeasured(failed));
    }
    let failed = failed
        .into_iter()
        .map(|(method, why)| FailedRun {
            setting: method.to_string(),
            why: why.to_string(),
        })
        .collect();
    Ok((runs, failed))
}

/// Measure both methods at `p`.
pub fn accuracy(p: &Params, guess: Option<&Unknowns>) -> Result<AccuracyReport, AccuracyError> {
    let reference_method = Method::Adaptive { tol: 1e-14 };
    let tight = |start: &Unknowns| {
        solve(p, start, &settings(reference_method, 1e-10))
            .and_then(|s| solve(p, &s.unknowns, &settings(reference_method, 1e-12)))
    };
    // From the guess given, else the free sphere, else as `solve` reaches it (by
    // continuation, where Newton does not converge from the free sphere).
    let reference = match guess {
        Some(g) => tight(g).map_err(ReferenceFailure::Solve),
        None => tight(&sphere_guess(p)).or_else(|direct| {
            super::reach::solve_reaching(p, &SolverSettings::default())
                .map_err(|reach| ReferenceFailure::Unreached {
                    direct: Box::new(direct),
                    reach: Box::new(reach),
                })
                .and_then(|(s, _)| tight(&s.unknowns).map_err(ReferenceFailure::Solve))
        }),
    }
    .map_err(|e| AccuracyError::Reference(Box::new(e)))?;
    let rk4 = measure(
        p,
        (0..8).map(|k| Method::Rk4 { steps: 25 << k }),
        &reference,
    )?;
    let adaptive = measure(
        p,
        (3..=12).map(|k| Method::Adaptive {
            tol: 10f64.powi(-k),
        }),
        &reference,
    )?;
    Ok(AccuracyReport {
        reference_tol: 1e-14,
        reference: SolutionRecord::new(&reference),
        methods: vec![method_of("rk4", rk4), method_of("adaptive", adaptive)],
    })
}

/// The error against run time with bending (κ̄_b > 0 in `p`): the reference solved at tol
/// 1e-12 (the finest the bending solve takes: at 1e-13 its residual's floor lies above
/// the frozen rounds' target), the adaptive method at tol 1e-4 … 1e-11, each a whole
/// solve from the fluid solution (the homotopy included, as `solve` makes it), and RK4 at
/// 25·2^k equal steps on every piece of the reference's layout, from the reference's
/// unknowns with Newton to 1e-12. Integration steps are summed over the pieces.
pub fn bending_accuracy(p: &Params) -> Result<AccuracyReport, AccuracyError> {
    use super::bending::{solve_bending, BendingOutcome};
    use crate::cell::bending::{solve_problem, BendingProblem, BendingSolution};
    const REFERENCE_TOL: f64 = 1e-12;
    let solved = |tol: f64| -> Result<BendingSolution, String> {
        let settings = SolverSettings {
            method: Method::Adaptive { tol },
            ..Default::default()
        };
        match solve_bending(p, &settings)? {
            BendingOutcome::Solved { bending, .. } => Ok(*bending),
            BendingOutcome::FreeSphere(_) => Err(
                "without binding (rho_l = 0 or gamma = 0) the solution is the free sphere, \
                 whatever the method"
                    .into(),
            ),
        }
    };
    let reference = solved(REFERENCE_TOL)
        .map_err(|e| AccuracyError::Reference(Box::new(ReferenceFailure::Bending(e))))?;
    let errors = |s: &BendingSolution| {
        let (o, r) = (&s.observables, &reference.observables);
        (
            (o.f_ad - r.f_ad).abs(),
            (o.height - r.height).abs(),
            (o.p_f - r.p_f).abs(),
        )
    };
    let run_of = |s: &BendingSolution, method: Method, wall_s: f64, from, steps| {
        let (error_f_ad, error_height, error_p_f) = errors(s);
        let (rk4, tol) = setting_of(method);
        AccuracyRun {
            steps: rk4,
            tol,
            wall_s,
            from,
            newton_iterations: s.newton_iterations,
            integration_steps: steps,
            error_f_ad,
            error_height,
            error_p_f,
        }
    };
    let median = |mut times: Vec<f64>| {
        times.sort_by(f64::total_cmp);
        times[times.len() / 2]
    };
    let mut adaptive = (Vec::new(), Vec::new());
    for k in 4..=11 {
        let method = Method::Adaptive {
            tol: 10f64.powi(-k),
        };
        let tol = method.accuracy();
        let mut times = Vec::new();
        let mut last = None;
        for _ in 0..3 {
            let clock = Instant::now();
            match solved(tol) {
                Ok(s) => {
                    times.push(clock.elapsed().as_secs_f64());
                    last = Some(s);
                }
                Err(why) => {
                    adaptive.1.push(FailedRun {
                        setting: method.to_string(),
                        why,
                    });
                    break;
                }
            }
        }
        if let (Some(s), 3) = (last, times.len()) {
            let problem = s.problem(tol);
            let steps = problem.adapt(&s.unknowns).map_or(0, |_| problem.steps());
            adaptive.0.push(run_of(
                &s,
                method,
                median(times),
                "the fluid solution",
                steps,
            ));
        }
    }
    let mut rk4 = (Vec::new(), Vec::new());
    for k in 0..7 {
        let steps = 25 << k;
        let method = Method::Rk4 { steps };
        let problem = BendingProblem::new(
            reference.params,
            reference.kappa_b,
            0.0,
            reference.layout,
            reference.terms().boundary_layer,
            REFERENCE_TOL,
        )
        .with_rk4(steps);
        let mut times = Vec::new();
        let mut outcome = None;
        for _ in 0..3 {
            let clock = Instant::now();
            let solved = solve_problem(&problem, reference.unknowns.clone(), REFERENCE_TOL)
                .and_then(|(x, adapted, n)| BendingSolution::of(&problem, x, &adapted, n));
            times.push(clock.elapsed().as_secs_f64());
            outcome = Some(solved);
        }
        match outcome.expect("three solves") {
            // A setting fine enough that the reference meets its tolerance measures nothing.
            Ok(s) if s.newton_iterations == 0 => rk4.1.push(FailedRun {
                setting: method.to_string(),
                why: SettingFailure::NotMoved("the reference").to_string(),
            }),
            Ok(s) => rk4.0.push(run_of(
                &s,
                method,
                median(times),
                "the reference",
                problem.steps(),
            )),
            Err(e) => rk4.1.push(FailedRun {
                setting: method.to_string(),
                why: e.0,
            }),
        }
    }
    if adaptive.0.is_empty() && rk4.0.is_empty() {
        return Err(AccuracyError::Reference(Box::new(
            ReferenceFailure::Bending("no setting of either method was measured".into()),
        )));
    }
    let rows = reference.profile(REFERENCE_TOL).unwrap_or_default();
    let violations = reference.violations(&rows, REFERENCE_TOL);
    Ok(AccuracyReport {
        reference_tol: REFERENCE_TOL,
        reference: SolutionRecord::of_bending(&reference, violations, REFERENCE_TOL),
        methods: vec![method_of("rk4", rk4), method_of("adaptive", adaptive)],
    })
}
