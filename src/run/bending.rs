//! A solution with bending at any admissible point: the fluid solution there (reached
//! as `solve` reaches one), then the homotopy in the edge curvature
//! ([`crate::cell::bending::solve_from_fluid`]); where that fails at a stiff membrane,
//! through a softer one and a continuation in κ̄_b.

use crate::cell::bending::{solve_from_fluid, BendingError, BendingSolution};
use crate::cell::{Method, Solution, SolverSettings};
use crate::model::Params;
use crate::run::reach::solve_reaching;

/// Below this κ̄_b the homotopy from the fluid solution is tried first; above it, and
/// where it fails, the solution is continued in κ̄_b from here. (At the original state
/// the homotopy reaches κ̄_b = 1e-2 directly and fails at 3e-2, where the contact has
/// shrunk to a tenth of the fluid one's.)
pub const SOFT_KAPPA_B: f64 = 1e-3;

/// What a bending solve gives: the solution, and the fluid solution at the same groups
/// it started from (or, at ρ̄_l = 0 or γ̄ = 0, the free sphere alone).
pub enum BendingOutcome {
    /// No binding: the free sphere solves the shape equation for every κ̄_b (C = 4,
    /// G = 0) with a point contact, exactly.
    FreeSphere(Box<Solution>),
    /// A solution with a finite contact.
    Solved {
        /// With bending.
        bending: Box<BendingSolution>,
        /// The fluid model's at the same groups.
        fluid: Box<Solution>,
    },
}

/// Solve at `target` (κ̄_b > 0) with the adaptive method of `settings`.
pub fn solve_bending(target: &Params, settings: &SolverSettings) -> Result<BendingOutcome, String> {
    let Method::Adaptive { tol } = settings.method else {
        return Err("bending needs the adaptive method (--method adaptive)".into());
    };
    let fluid_params = Params {
        kappa_b: 0.0,
        ..*target
    };
    let (fluid, _) = solve_reaching(&fluid_params, settings).map_err(|e| e.to_string())?;
    if target.gamma * target.rho_l == 0.0 {
        return Ok(BendingOutcome::FreeSphere(Box::new(fluid)));
    }
    let tol = tol.max(Method::ACCURACY_FLOOR);
    let direct = || solve_from_fluid(&fluid, target.kappa_b, tol);
    let through_soft = |first: BendingError| -> Result<BendingSolution, BendingError> {
        let soft = solve_from_fluid(&fluid, target.kappa_b.min(SOFT_KAPPA_B), tol)
            .map_err(|e| BendingError(format!("{first}; from kappa_b = {SOFT_KAPPA_B}: {e}")))?;
        soft.continue_to(target, tol)
    };
    let bending = match target.kappa_b <= SOFT_KAPPA_B {
        true => direct(),
        false => direct().or_else(through_soft),
    }
    .map_err(|e| e.0)?;
    Ok(BendingOutcome::Solved {
        bending: Box::new(bending),
        fluid: Box::new(fluid),
    })
}
