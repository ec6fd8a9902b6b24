//! A single solution anywhere in the parameter space: directly from the free-sphere guess
//! where Newton converges from there, otherwise by continuation, first of ρ̄_l from the
//! free sphere at the target's own groups, then (if that branch is cut off) from the
//! original state, one group at a time.

use super::{corrector_settings, walk, walk_from_free_sphere};
use crate::cell::problem::CellFamily;
use crate::cell::solve::sphere_guess;
use crate::cell::{solve, Solution, SolverSettings};
use crate::model::{ParamName, Params};
use crate::numerics::continuation::ContinuationSettings;

/// How a solution was reached.
#[derive(Debug, Clone, PartialEq)]
pub enum Route {
    /// Newton from the free-sphere guess.
    Direct,
    /// Continuation of ρ̄_l from the free sphere.
    FromFreeSphere,
    /// Continuation from the original state through these groups, in order.
    FromOriginalState(Vec<ParamName>),
}

impl Route {
    /// In words, for messages.
    pub fn describe(&self) -> String {
        match self {
            Route::Direct => "directly from the free-sphere guess".into(),
            Route::FromFreeSphere => "by continuation of rho_l from the free sphere".into(),
            Route::FromOriginalState(names) => format!(
                "by continuation from the original state through {}",
                names
                    .iter()
                    .map(|n| n.as_str())
                    .collect::<Vec<_>>()
                    .join(", ")
            ),
        }
    }
}

/// Groups continued from the original state, in this order: the binding and transport
/// groups first, the inflation groups (which approach P0 → 0) last.
const ORDER: [ParamName; 7] = [
    ParamName::Gamma,
    ParamName::Gamma3,
    ParamName::Kappa,
    ParamName::H0,
    ParamName::RhoL,
    ParamName::Zeta,
    ParamName::R0,
];

/// Solve at `target`.
pub fn solve_reaching(
    target: &Params,
    settings: &SolverSettings,
) -> Result<(Solution, Route), String> {
    if let Ok(s) = solve(target, &sphere_guess(target), settings) {
        return Ok((s, Route::Direct));
    }
    let continuation = ContinuationSettings {
        detect_folds: false,
        ..corrector_settings(settings.method, settings.newton.tol)
    };
    let first = walk_from_free_sphere(target, target.rho_l, settings.method, &continuation)
        .and_then(|(x, _, _)| solve(target, &x, settings).map_err(|e| e.to_string()));
    let first_error = match first {
        Ok(s) => return Ok((s, Route::FromFreeSphere)),
        Err(e) => e,
    };
    let mut current = Params::default();
    let mut x = solve(&current, &sphere_guess(&current), settings)
        .map_err(|e| format!("original state: {e}"))?
        .unknowns;
    let mut route = Vec::new();
    for name in ORDER {
        let (from, to) = (current.get(name), target.get(name));
        if from == to {
            continue;
        }
        let log = from > 0.0 && to > 0.0 && name != ParamName::R0 && name != ParamName::Zeta;
        let mut family = CellFamily::new(current, name, log, settings.method);
        family
            .monitors
            .retain(|m| !matches!(m, crate::cell::problem::Monitor::Kink));
        family.pin(from);
        family.pin(to);
        x = walk(&family, x, from, to, None, &continuation)
            .map_err(|e| format!("{first_error}; from the original state: {e}"))?
            .0;
        current.set(name, to);
        route.push(name);
    }
    let s = solve(target, &x, settings).map_err(|e| e.to_string())?;
    Ok((s, Route::FromOriginalState(route)))
}
