//! One solution as a record: the `solve --json` schema, reused by sweep points.

use crate::cell::observables::Violation;
use crate::cell::{Curve, Observables, Solution};
use crate::model::Params;
use serde::{Deserialize, Serialize};

/// The observables of a solution with its validity, as written in JSON.
#[derive(Debug, Clone, Serialize, Deserialize)]
pub struct SolutionRecord {
    /// The seven groups.
    pub params: Params,
    /// Always true for a record of a solution (failures are errors, not records).
    pub converged: bool,
    /// No validity condition is violated.
    pub valid: bool,
    /// Violated conditions.
    pub violations: Vec<Violation>,
    /// Observables and identities.
    #[serde(flatten)]
    pub observables: Observables,
    /// Newton iterations.
    pub newton_iterations: u64,
}

impl SolutionRecord {
    /// Record of a solution.
    pub fn new(s: &Solution) -> Self {
        SolutionRecord {
            params: s.params,
            converged: true,
            valid: s.is_valid(),
            violations: s.violations.clone(),
            observables: s.observables,
            newton_iterations: s.work.newton_iterations,
        }
    }

    /// The value of a curve here.
    pub fn value(&self, curve: Curve) -> f64 {
        curve.of(&self.params, &self.observables)
    }
}
