//! Error against run time: one parameter set solved by RK4 at n = 25·2^k steps and by the
//! adaptive method at tolerances 1e-3 … 1e-12, each compared with a reference solved much
//! more tightly, with the median wall time per solve.

use crate::cell::solve::sphere_guess;
use crate::cell::{solve, Method, Observables, Solution, SolverSettings};
use crate::model::Params;
use crate::numerics::newton::NewtonSettings;
use crate::report::solution::SolutionRecord;
use serde::Serialize;
use std::time::Instant;

/// One run of one method.
#[derive(Debug, Clone, Serialize)]
pub struct AccuracyRun {
    /// RK4 steps (bottom segment).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<usize>,
    /// Adaptive tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    /// Median wall time of a solve from the free-sphere guess, in seconds.
    pub wall_s: f64,
    /// Accepted integration steps of the converged shot.
    pub integration_steps: usize,
    /// |F̄_ad − reference|.
    #[serde(rename = "error_F_ad")]
    pub error_f_ad: f64,
    /// |h̄_T − reference|.
    pub error_height: f64,
    /// |p̄_f − reference|.
    pub error_p_f: f64,
}

/// One method's runs.
#[derive(Debug, Clone, Serialize)]
pub struct AccuracyMethod {
    /// "rk4" or "adaptive".
    pub method: &'static str,
    /// −d log(error of h̄_T) / d log(steps), fitted over the runs with at least 16 steps and
    /// errors above the rounding floor: the convergence order in the number of steps (4 for
    /// RK4, 5 for Dormand–Prince 5(4)).
    pub observed_order: f64,
    /// The runs.
    pub runs: Vec<AccuracyRun>,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct AccuracyReport {
    /// The reference solution (adaptive, tol 1e-14, Newton to 1e-12).
    pub reference: SolutionRecord,
    /// The methods.
    pub methods: Vec<AccuracyMethod>,
}

/// Errors below this are rounding, not discretisation, and are left out of order fits.
const ROUNDING_FLOOR: f64 = 1e-12;
/// Runs with fewer steps are pre-asymptotic (a handful of adaptive steps at loose
/// tolerances) and are left out of order fits.
const ASYMPTOTIC_STEPS: usize = 16;

fn settings(method: Method, newton_tol: f64) -> SolverSettings {
    SolverSettings {
        method,
        newton: NewtonSettings {
            tol: newton_tol,
            ..NewtonSettings::default()
        },
    }
}

/// Solve with `method`, Newton converged well below the method's own error: from the
/// free-sphere guess, or (if that fails at a coarse resolution) from the reference.
fn tight_solve(
    p: &Params,
    method: Method,
    reference: &Solution,
) -> Result<(Solution, f64), String> {
    // Newton well below the discretisation error where the map allows it: RK4's fixed
    // grid is smooth to rounding; an adaptive map only to about its tolerance.
    let newton_tol = match method {
        Method::Adaptive { tol } => tol.max(1e-12),
        Method::Rk4 { .. } => 1e-13,
    };
    let s = settings(method, newton_tol);
    let mut times = Vec::new();
    let mut last = None;
    for _ in 0..5 {
        let start = Instant::now();
        let r = solve(p, &sphere_guess(p), &s).or_else(|_| solve(p, &reference.unknowns, &s));
        times.push(start.elapsed().as_secs_f64());
        last = Some(r.map_err(|e| format!("{method:?}: {e}"))?);
    }
    times.sort_by(f64::total_cmp);
    Ok((last.expect("five runs"), times[times.len() / 2]))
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

fn run(p: &Params, method: Method, reference: &Solution) -> Result<AccuracyRun, String> {
    let (s, wall_s) = tight_solve(p, method, reference)?;
    let shot = crate::cell::Shooting { params: *p, method }
        .shoot(&s.unknowns, false)
        .map_err(|e| e.to_string())?;
    let (o, r): (&Observables, &Observables) = (&s.observables, &reference.observables);
    let (steps, tol) = match method {
        Method::Rk4 { steps } => (Some(steps), None),
        Method::Adaptive { tol } => (None, Some(tol)),
    };
    Ok(AccuracyRun {
        steps,
        tol,
        wall_s,
        integration_steps: shot.stats.steps,
        error_f_ad: (o.f_ad - r.f_ad).abs(),
        error_height: (o.height - r.height).abs(),
        error_p_f: (o.p_f - r.p_f).abs(),
    })
}

/// Measure both methods at `p`.
pub fn accuracy(p: &Params) -> Result<AccuracyReport, String> {
    let reference_method = Method::Adaptive { tol: 1e-14 };
    let reference = solve(p, &sphere_guess(p), &settings(reference_method, 1e-10))
        .and_then(|s| solve(p, &s.unknowns, &settings(reference_method, 1e-12)))
        .map_err(|e| format!("reference solve: {e} (reach these parameters by a sweep first)"))?;
    let rk4 = (0..8)
        .map(|k| run(p, Method::Rk4 { steps: 25 << k }, &reference))
        .collect::<Result<Vec<_>, _>>()?;
    let adaptive = (3..=12)
        .map(|k| {
            run(
                p,
                Method::Adaptive {
                    tol: 10f64.powi(-k),
                },
                &reference,
            )
        })
        .collect::<Result<Vec<_>, _>>()?;
    Ok(AccuracyReport {
        reference: SolutionRecord::new(&reference),
        methods: vec![
            AccuracyMethod {
                method: "rk4",
                observed_order: fit_order(&rk4),
                runs: rk4,
            },
            AccuracyMethod {
                method: "adaptive",
                observed_order: fit_order(&adaptive),
                runs: adaptive,
            },
        ],
    })
}

/// The report as a table.
pub fn table(r: &AccuracyReport) -> String {
    let mut out = format!(
        "reference (adaptive, tol 1e-14): F_ad = {:.15}, height = {:.15}, p_f = {:.15}\n",
        r.reference.observables.f_ad, r.reference.observables.height, r.reference.observables.p_f
    );
    for m in &r.methods {
        out.push_str(&format!(
            "\n{} (observed order {:.2} in the number of steps)\n",
            m.method, m.observed_order
        ));
        out.push_str("  setting      steps   wall [ms]   err F_ad    err height  err p_f\n");
        for run in &m.runs {
            let setting = match (run.steps, run.tol) {
                (Some(n), _) => format!("n = {n}"),
                (_, Some(t)) => format!("tol = {t:.0e}"),
                _ => String::new(),
            };
            out.push_str(&format!(
                "  {setting:<12} {:>5}   {:>9.3}   {:>9.2e}   {:>9.2e}   {:>9.2e}\n",
                run.integration_steps,
                run.wall_s * 1e3,
                run.error_f_ad,
                run.error_height,
                run.error_p_f
            ));
        }
    }
    out
}
