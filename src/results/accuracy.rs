//! The `accuracy` report: error against run time of both integration methods.

use super::SolutionRecord;
use serde::Serialize;

/// One run of one method.
#[derive(Debug, Clone, Serialize)]
pub struct AccuracyRun {
    /// RK4 steps (bottom segment).
    #[serde(skip_serializing_if = "Option::is_none")]
    pub steps: Option<usize>,
    /// Adaptive tolerance.
    #[serde(skip_serializing_if = "Option::is_none")]
    pub tol: Option<f64>,
    /// Median wall time of a converged solve from `from`, in seconds.
    pub wall_s: f64,
    /// Where the solves started: "the free sphere" (its guess), or where Newton does not
    /// converge from there, "the setting before" (its solution), "the reference" (RK4) or
    /// "near the reference" (adaptive: 1 % of the way towards the free sphere).
    pub from: &'static str,
    /// Newton iterations of a timed solve (never 0: a start that already meets the
    /// tolerance measures nothing, and the next start is tried).
    pub newton_iterations: u64,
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
    /// Settings at which Newton found no solution (too coarse), with why.
    #[serde(skip_serializing_if = "Vec::is_empty")]
    pub failed: Vec<FailedRun>,
}

/// A setting of a method at which no solution was found.
#[derive(Debug, Clone, Serialize)]
pub struct FailedRun {
    /// The method and its setting.
    pub setting: String,
    /// Why.
    pub why: String,
}

/// The whole report.
#[derive(Debug, Clone, Serialize)]
pub struct AccuracyReport {
    /// The reference solution (adaptive at `reference_tol`, Newton to 1e-12).
    pub reference: SolutionRecord,
    /// Its tolerance: 1e-14; with bending 1e-12 (printed, not in accuracy.json).
    #[serde(skip)]
    pub reference_tol: f64,
    /// The methods.
    pub methods: Vec<AccuracyMethod>,
}
