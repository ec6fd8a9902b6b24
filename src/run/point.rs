//! One solution anywhere, as `cellad-cont solve` makes it and the Python package's
//! `solve` returns it: from a saved point where one is given, else as
//! [`super::reach::solve_reaching_with`] reaches it; with bending, the fluid solution
//! there and then the bending one ([`super::bending::solve_bending`]).

use super::bending::{solve_bending, BendingOutcome};
use super::reach;
use crate::cell::solve::{solve_within, Steps};
use crate::cell::{Method, SolverSettings, Unknowns};
use crate::model::{ParamName, Params};
use crate::results::Point;

/// Why there is no solution: the sentence `solve` prints.
#[derive(Debug, Clone, PartialEq, thiserror::Error)]
pub enum PointError {
    /// The inputs are not what the method takes (exit 2 in the CLI).
    #[error("{0}")]
    Input(String),
    /// No solution was found (exit 1).
    #[error("{0}")]
    Failed(String),
}

/// Solve at `params` with `settings`: from `saved` (unknowns and where they are, in
/// words) where it converges from there, else as `solve` reaches the point; `on_value`
/// sees the group walked and its value on the way.
pub fn solve_point(
    params: &Params,
    settings: &SolverSettings,
    saved: Option<(&Unknowns, &str)>,
    on_value: &dyn Fn(ParamName, f64),
) -> Result<Point, PointError> {
    if params.kappa_b != 0.0 {
        return bending_point(params, settings);
    }
    // Bounded like each of `solve`'s own Newton solves: a saved start may be anything
    // (an edited file), and one far off must not take the machine's time unbounded.
    let from_saved = saved.and_then(|(unknowns, label)| {
        let steps = Steps::at_most(reach::SOLVE_BUDGET);
        solve_within(params, unknowns, settings, None, &steps)
            .ok()
            .map(|solution| (solution, format!("from {label}")))
    });
    let (solution, route) = match from_saved {
        Some(found) => found,
        None => reach::solve_reaching_with(params, settings, on_value)
            .map(|(s, route)| (s, route.to_string()))
            .map_err(|e| {
                PointError::Failed(format!(
                    "{e} (neither from the free-sphere guess nor by continuation)"
                ))
            })?,
    };
    Ok(Point::Fluid {
        solution: Box::new(solution),
        route,
    })
}

fn bending_point(params: &Params, settings: &SolverSettings) -> Result<Point, PointError> {
    if !matches!(settings.method, Method::Adaptive { .. }) {
        return Err(PointError::Input(
            "--method rk4: not supported with bending (kappa_b > 0) yet; the adaptive method is"
                .into(),
        ));
    }
    let (bending, fluid) = match solve_bending(params, settings).map_err(PointError::Failed)? {
        BendingOutcome::FreeSphere(sphere) => {
            return Ok(Point::FreeSphere {
                sphere,
                kappa_b: params.kappa_b,
            })
        }
        BendingOutcome::Solved { bending, fluid } => (bending, fluid),
    };
    let tol = settings.method.accuracy();
    let rows = bending
        .profile(tol)
        .map_err(|e| PointError::Failed(e.to_string()))?;
    let violations = bending.violations(&rows, tol);
    Ok(Point::Bending {
        bending,
        fluid,
        violations,
        tol,
    })
}
