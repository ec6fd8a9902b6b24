//! One solution as a record: the `solve --json` schema, reused by sweep points.

use crate::cell::observables::Violation;
use crate::cell::quantity::SiValues;
use crate::cell::{Curve, Observables, Solution};
use crate::model::{Params, SiParams, Swept};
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
    /// The estimated error: the largest identity violation (the residual; the force
    /// balance error in F̄_ad·P0 units relative to 1 + |F̄_ad·P0|). NaN where a record of an
    /// earlier version has none.
    #[serde(default = "nan")]
    pub estimated_error: f64,
    /// The bound `estimated_error` meets in a valid solution (5 × the method's accuracy).
    #[serde(default = "nan")]
    pub error_bound: f64,
    /// Newton iterations.
    pub newton_iterations: u64,
    /// The observables in SI units, where the solution's SI inputs are known (an SI
    /// scene or `solve --si`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub si: Option<SiRecord>,
}

/// A solution in SI: the inputs it was solved at, and its observables in SI units.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct SiRecord {
    /// The SI inputs.
    pub inputs: SiParams,
    /// The observables with SI values.
    #[serde(flatten)]
    pub values: SiValues,
}

fn nan() -> f64 {
    f64::NAN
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
            estimated_error: s.estimated_error,
            error_bound: s.error_bound,
            newton_iterations: s.work.newton_iterations,
            si: None,
        }
    }

    /// Record of a solution with bending at the integrator's tolerance `tol`, its
    /// `violations` judged on its profile
    /// ([`crate::cell::bending::BendingSolution::violations`]).
    pub fn of_bending(
        b: &crate::cell::bending::BendingSolution,
        violations: Vec<Violation>,
        tol: f64,
    ) -> Self {
        SolutionRecord {
            params: b.params,
            converged: true,
            valid: violations.is_empty(),
            violations,
            observables: b.observables,
            estimated_error: b.estimated_error(),
            error_bound: crate::cell::bending::BendingSolution::error_bound(tol),
            newton_iterations: b.newton_iterations,
            si: None,
        }
    }

    /// The record with its SI values at inputs `si`, if given.
    pub fn with_si(mut self, si: Option<&SiParams>) -> Self {
        self.si = si.map(|si| SiRecord {
            inputs: *si,
            values: SiValues::of(&self.observables, si),
        });
        self
    }

    /// The value of what a branch sweeps here (an SI input: from the SI inputs, NaN where
    /// the record has none).
    pub fn swept_value(&self, swept: Swept) -> f64 {
        match swept {
            Swept::Group(p) => self.params.get(p),
            Swept::Si(n) => self.si.as_ref().map_or(f64::NAN, |s| s.inputs.get(n)),
        }
    }

    /// The value of a curve here.
    pub fn value(&self, curve: Curve) -> f64 {
        curve.of(&self.params, &self.observables)
    }

    /// The SI value of a curve here, where the record has SI values and the curve an SI
    /// unit (ρ̄_l: ρ_l = ρ̄_l ρ_r0).
    pub fn si_value(&self, curve: Curve) -> Option<f64> {
        let si = self.si.as_ref()?;
        match curve {
            Curve::Of(q) => si.values.get(q),
            Curve::LigandDensity => Some(self.params.rho_l * si.inputs.rho_r0),
        }
    }
}
