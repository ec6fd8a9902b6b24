//! A solution with bending at any admissible point: the fluid solution there (reached
//! as `solve` reaches one), then the homotopy in the edge curvature
//! ([`crate::cell::bending::solve_from_fluid`]); where that fails, through a softer
//! membrane and a continuation in κ̄_b.

use crate::cell::bending::{solve_from_fluid, BendingError, BendingSolution};
use crate::cell::{Method, Solution, SolverSettings};
use crate::model::Params;
use crate::run::reach::solve_reaching;

/// A stiff membrane whose homotopy fails is reached from here, by continuation in κ̄_b.
/// (At the original state the homotopy reaches κ̄_b = 1e-2 directly and fails at 3e-2,
/// where the contact has shrunk to a tenth of the fluid one's.)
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
    let kappa_b = target.kappa_b;
    // Where the homotopy at κ̄_b itself fails, from a softer membrane (whose layer the
    // fluid solution is nearer to), continued in κ̄_b: a tenth, a hundredth, and
    // SOFT_KAPPA_B for a stiff one. (At γ̄ = 0.1 the homotopy fails at 3e-4 and holds
    // at 1e-4.)
    let mut softer = vec![kappa_b / 10.0, kappa_b / 100.0];
    if kappa_b > SOFT_KAPPA_B {
        softer.insert(0, SOFT_KAPPA_B);
    }
    let (mut first, mut last): (Option<BendingError>, Option<BendingError>) = (None, None);
    let mut found = None;
    for from in std::iter::once(kappa_b).chain(softer) {
        let attempt = solve_from_fluid(&fluid, from, tol).and_then(|s| match from == kappa_b {
            true => Ok(s),
            false => s.continue_to(target, tol),
        });
        match attempt {
            Ok(s) => {
                found = Some(s);
                break;
            }
            Err(e) => match first {
                None => first = Some(e),
                Some(_) => last = Some(e),
            },
        }
    }
    let bending: BendingSolution = match found {
        Some(s) => s,
        None => {
            let first = first.map_or(String::new(), |e| e.0);
            let last = last.map_or(String::new(), |e| e.0);
            return Err(format!(
                "{first}; from a softer membrane (kappa_b/10, kappa_b/100{}) continued in \
                 kappa_b, the last attempt: {last}",
                if kappa_b > SOFT_KAPPA_B { ", 1e-3" } else { "" }
            ));
        }
    };
    Ok(BendingOutcome::Solved {
        bending: Box::new(bending),
        fluid: Box::new(fluid),
    })
}
