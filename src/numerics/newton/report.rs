//! What a Newton solve reports.

use super::*;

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
