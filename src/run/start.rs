//! A branch's start at a value of ρ̄_l: by continuation from the free sphere, or, where
//! that fails, as `solve` reaches a point.

use super::error::StageError;
use super::reach::solve_reaching_otherwise;
use super::walk::{add_work, walk_from_free_sphere, WalkError};
use super::watch::JobWatch;
use crate::cell::{SolverSettings, Unknowns};
use crate::model::{ParamName, Params};
use crate::numerics::continuation::ContinuationSettings;
use crate::numerics::newton::NewtonSettings;
use crate::results::BranchTiming;
use crate::scene::BranchSpec;

/// Continue ρ̄_l from the free sphere (ρ̄_l = 0) to `rho_l` at otherwise fixed `params`.
pub(super) fn from_free_sphere(
    params: &Params,
    rho_l: f64,
    branch: &BranchSpec,
    timing: &mut BranchTiming,
) -> Result<Unknowns, StageError> {
    // The walk to the start is the program's, not the branch the scene asks for: it takes
    // the branch's corrector (method and tolerance) but the default steps, so that a
    // branch asked for in fine steps (or few points) can still be reached.
    let settings = ContinuationSettings::builder()
        .newton(*branch.solver.continuation.newton())
        .build()
        .map_err(|source| WalkError::Settings {
            branch: branch.name.clone(),
            source,
        })?;
    let walked = walk_from_free_sphere(
        params,
        rho_l,
        branch.solver.method,
        &settings,
        &JobWatch::silent(),
        &mut timing.shooting_integrations,
    );
    match walked {
        Ok((x, work)) => {
            add_work(timing, &work);
            Ok(x)
        }
        // Where the free sphere's first step fails (at a short Debye length the contact
        // grows so slowly with ρ̄_l that the step's hyperplane meets the branch far
        // beyond its end), the start is reached as `solve` reaches a point: directly from
        // the free-sphere guess, or from the original state.
        Err(walk) => reach_otherwise(&params.with(ParamName::RhoL, rho_l), branch, timing).map_err(
            |otherwise| StageError::NorOtherwise {
                walk: Box::new(walk),
                otherwise: Box::new(otherwise),
            },
        ),
    }
}

/// The solution at `target` with the branch's method and corrector tolerance, reached as
/// `solve` reaches a point other than by ρ̄_l from the free sphere (directly from the
/// free-sphere guess, or from the original state), its work added to `timing`.
pub(super) fn reach_otherwise(
    target: &Params,
    branch: &BranchSpec,
    timing: &mut BranchTiming,
) -> Result<Unknowns, StageError> {
    let settings = SolverSettings {
        method: branch.solver.method,
        newton: NewtonSettings::default().with_tol(branch.solver.continuation.newton().tol()),
    };
    let (s, _) = solve_reaching_otherwise(target, &settings)?;
    timing.shooting_integrations += s.work.shooting_integrations;
    timing.newton_iterations += s.work.newton_iterations;
    Ok(s.unknowns)
}
