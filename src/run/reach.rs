//! A single solution anywhere in the parameter space: directly from the free-sphere guess
//! where Newton converges from there, otherwise by continuation, first of ρ̄_l from the
//! free sphere at the target's own groups, then (if that branch is cut off) from the
//! original state, one group at a time.

use super::walk::walk_from_free_sphere_within;
use super::watch::JobWatch;
use super::{corrector_settings, walk};
use crate::cell::problem::{CellFamily, Sweep, Watch};
use crate::cell::solve::{solve_within, sphere_guess, Steps};
use crate::cell::{Solution, SolveError, SolverSettings, Unknowns};
use crate::model::{ParamName, Params};
use crate::numerics::continuation::ContinuationWork;
use std::time::Instant;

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

impl std::fmt::Display for Route {
    /// How, in words ("directly from the free-sphere guess", …).
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        match self {
            Route::Direct => f.write_str("directly from the free-sphere guess"),
            Route::FromFreeSphere => f.write_str("by continuation of rho_l from the free sphere"),
            Route::FromOriginalState(names) => {
                let names: Vec<&str> = names.iter().map(|n| n.as_str()).collect();
                write!(
                    f,
                    "by continuation from the original state through {}",
                    names.join(", ")
                )
            }
        }
    }
}

/// Groups continued from the original state, in this order: the binding and transport
/// groups first, the inflation groups (which approach P0 → 0) last, in the order of
/// [`inflation_order`].
const ORDER: [ParamName; 5] = [
    ParamName::Gamma,
    ParamName::Gamma3,
    ParamName::Kappa,
    ParamName::H0,
    ParamName::RhoL,
];

/// The order in which r̄₀ and ζ̄ are continued from `from` to `to` (both admissible): the
/// one whose move keeps the sphere more inflated first. Along a move of one of them
/// r̄₀²(1 − ζ̄) is monotone, so each leg stays inside the domain (P0 > 0) exactly when its
/// ends do, and the corner taken, (r̄₀ of `to`, ζ̄ of `from`) or (r̄₀ of `from`, ζ̄ of
/// `to`), is the one with the larger r̄₀²(1 − ζ̄): at least that of `to`, so inside.
fn inflation_order(from: &Params, to: &Params) -> [ParamName; 2] {
    let inflation = |r0: f64, zeta: f64| r0 * r0 * (1.0 - zeta);
    if inflation(to.r0, from.zeta) >= inflation(from.r0, to.zeta) {
        [ParamName::R0, ParamName::Zeta]
    } else {
        [ParamName::Zeta, ParamName::R0]
    }
}

/// The work of every stage of a solve that continues internally, so that the
/// solution's report covers all of it.
#[derive(Default)]
struct Spent {
    iterations: u64,
    integrations: u64,
    /// The walks' integration steps.
    walk_steps: u64,
    /// The Newton solves' integration steps.
    solve_steps: u64,
}

impl Spent {
    fn failed(&mut self, e: &SolveError) {
        if let SolveError::NotConverged {
            iterations,
            shooting_integrations,
            ..
        } = e
        {
            self.iterations += iterations;
            self.integrations += shooting_integrations;
        }
    }
    fn solved(&mut self, s: &Solution) {
        self.iterations += s.work.newton_iterations;
        self.integrations += s.work.shooting_integrations;
    }
    /// A walk's iterations (its integrations go to `integrations` as it runs, arriving or not).
    fn walked(&mut self, work: &ContinuationWork) {
        self.iterations += work.newton_iterations;
    }
    /// A walk's integrations and their steps.
    fn walk_work(&mut self, integrations: u64, steps: u64) {
        self.integrations += integrations;
        self.walk_steps += steps;
    }
    /// What is left of [`WALK_BUDGET`], at most `most`.
    fn walk_budget(&self, most: u64) -> u64 {
        WALK_BUDGET.saturating_sub(self.walk_steps).min(most)
    }
}

/// The most integration steps the walks of one solve may take together (see
/// [`CellFamily::budget`]): a bound on work rather than time, so that where a solve gives
/// up does not depend on the machine. A walk that spends it fails saying where it was and
/// whether it had stalled there. (The solves between the walks are bounded by their own
/// Newton limits.)
pub const WALK_BUDGET: u64 = 1_500_000;

/// The most integration steps each of the (at most four) Newton solves of one solve may
/// take: from the free-sphere guess, at the end of the walk from the free sphere, at the
/// original state and at the end of the route from there. At extreme binding the shots
/// from a poor guess grow costly (grids of many steps), and without a bound one such
/// solve took more than a minute.
pub const SOLVE_BUDGET: u64 = 500_000;

/// The most integration steps one solve takes in all: its walks and its Newton solves
/// (each may finish the step it was taking when its budget ran out: see
/// [`ReachError::steps`]).
pub const MOST_STEPS: u64 = WALK_BUDGET + 4 * SOLVE_BUDGET;

/// The part of [`WALK_BUDGET`] the walk of ρ̄_l from the free sphere may spend: the route
/// from the original state keeps the rest.
const FREE_SPHERE_BUDGET: u64 = WALK_BUDGET / 2;

/// A solve that failed: why, and the work it spent (every stage).
#[derive(Debug, Clone, PartialEq)]
pub struct ReachError {
    /// What failed and where, in words.
    pub message: String,
    /// Newton iterations spent.
    pub newton_iterations: u64,
    /// Shooting integrations spent.
    pub shooting_integrations: u64,
    /// Integration steps taken, walks and solves (at most [`MOST_STEPS`], and what the
    /// step a budget ran out in took more).
    pub steps: u64,
}

impl std::fmt::Display for ReachError {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.write_str(&self.message)
    }
}

impl std::error::Error for ReachError {}

impl From<ReachError> for String {
    fn from(e: ReachError) -> String {
        e.message
    }
}

/// Solve at `target`. The solution's work (wall time, Newton iterations, shooting
/// integrations) covers every stage, the continuation included.
pub fn solve_reaching(
    target: &Params,
    settings: &SolverSettings,
) -> Result<(Solution, Route), ReachError> {
    solve_reaching_with(target, settings, &|_, _| {})
}

/// [`solve_reaching`], telling `on_value` of each point of its internal continuation (the
/// group continued and its value), for a progress display.
pub fn solve_reaching_with(
    target: &Params,
    settings: &SolverSettings,
    on_value: &dyn Fn(ParamName, f64),
) -> Result<(Solution, Route), ReachError> {
    reaching(target, settings, true, on_value)
}

/// [`solve_reaching`] for a caller whose continuation of ρ̄_l from the free sphere failed
/// already: directly from the free-sphere guess, or from the original state.
pub fn solve_reaching_otherwise(
    target: &Params,
    settings: &SolverSettings,
) -> Result<(Solution, Route), ReachError> {
    reaching(target, settings, false, &|_, _| {})
}

fn reaching(
    target: &Params,
    settings: &SolverSettings,
    from_free_sphere: bool,
    on_value: &dyn Fn(ParamName, f64),
) -> Result<(Solution, Route), ReachError> {
    let start = Instant::now();
    let mut spent = Spent::default();
    let (mut s, route) =
        reach(target, settings, from_free_sphere, &mut spent, on_value).map_err(|message| {
            ReachError {
                message,
                newton_iterations: spent.iterations,
                shooting_integrations: spent.integrations,
                steps: spent.walk_steps + spent.solve_steps,
            }
        })?;
    s.work.newton_iterations = spent.iterations;
    s.work.shooting_integrations = spent.integrations;
    s.work.wall_ms = start.elapsed().as_secs_f64() * 1e3;
    Ok((s, route))
}

fn reach(
    target: &Params,
    settings: &SolverSettings,
    from_free_sphere: bool,
    spent: &mut Spent,
    on_value: &dyn Fn(ParamName, f64),
) -> Result<(Solution, Route), String> {
    let solve_counted = |params: &Params, guess: &Unknowns, spent: &mut Spent| {
        let steps = Steps::at_most(SOLVE_BUDGET);
        let r = solve_within(params, guess, settings, None, &steps);
        spent.solve_steps += steps.taken();
        match &r {
            Ok(s) => spent.solved(s),
            Err(e) => spent.failed(e),
        }
        r
    };
    if let Ok(s) = solve_counted(target, &sphere_guess(target), spent) {
        return Ok((s, Route::Direct));
    }
    let continuation = corrector_settings(settings.method, settings.newton.tol())
        .and_then(|c| c.to_builder().detect_folds(false).build())
        .map_err(|e| e.to_string())?;
    let on_rho_l = |v: f64| on_value(ParamName::RhoL, v);
    let on_rho_l = JobWatch::values(&on_rho_l);
    let first = match from_free_sphere {
        true => {
            let (mut integrations, mut steps) = (0, 0);
            let walked = walk_from_free_sphere_within(
                target,
                target.rho_l,
                settings.method,
                &continuation,
                &on_rho_l,
                &mut integrations,
                &mut steps,
                Some(spent.walk_budget(FREE_SPHERE_BUDGET)),
            );
            spent.walk_work(integrations, steps);
            walked.map_err(|e| e.to_string())
        }
        .and_then(|(x, work)| {
            spent.walked(&work);
            solve_counted(target, &x, spent).map_err(|e| e.to_string())
        }),
        // (The caller's own walk from the free sphere failed; here only Newton from the
        // free-sphere guess did.)
        false => Err("Newton did not converge from the free-sphere guess".to_string()),
    };
    let first_error = match first {
        Ok(s) => return Ok((s, Route::FromFreeSphere)),
        Err(e) => e,
    };
    let mut current = Params::default();
    let mut x = solve_counted(&current, &sphere_guess(&current), spent)
        .map_err(|e| format!("original state: {e}"))?
        .unknowns;
    let mut route = Vec::new();
    let order = ORDER.into_iter().chain(inflation_order(&current, target));
    for name in order {
        let (from, to) = (current.get(name), target.get(name));
        if from == to {
            continue;
        }
        let log = from > 0.0 && to > 0.0 && name != ParamName::R0 && name != ParamName::Zeta;
        let mut sweep = Sweep::new(current, name, log);
        sweep.pin(from);
        sweep.pin(to);
        let mut family = CellFamily::new(sweep, settings.method).watching(Watch::VALIDITY);
        family.budget = Some(spent.walk_budget(WALK_BUDGET));
        let on_name = |v: f64| on_value(name, v);
        let walked = walk(
            &family,
            x,
            from,
            to,
            None,
            &continuation,
            &JobWatch::values(&on_name),
        );
        spent.walk_work(family.integrations(), family.steps());
        let (reached, work) =
            walked.map_err(|e| format!("{first_error}; from the original state: {e}"))?;
        spent.walked(&work);
        x = reached;
        current.set(name, to);
        route.push(name);
    }
    let s = solve_counted(target, &x, spent).map_err(|e| e.to_string())?;
    Ok((s, Route::FromOriginalState(route)))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Each corner of the route's r0–zeta leg is inside the domain when both ends are, in
    /// the four ways the two groups can move.
    #[test]
    fn inflation_order_keeps_each_corner_inflated() {
        let at = |r0: f64, zeta: f64| Params {
            r0,
            zeta,
            ..Params::default()
        };
        let from = at(3.0, 0.5);
        for to in [at(4.0, 0.7), at(2.5, 0.3), at(4.0, 0.1), at(2.9, 0.52)] {
            to.validate().unwrap();
            let mut corner = from;
            let first = inflation_order(&from, &to)[0];
            corner.set(first, to.get(first));
            assert!(
                corner.validate().is_ok(),
                "{to}: {first} first gives {corner}"
            );
        }
        assert_eq!(
            inflation_order(&from, &at(4.0, 0.7)),
            [ParamName::R0, ParamName::Zeta]
        );
        assert_eq!(
            inflation_order(&from, &at(2.5, 0.3)),
            [ParamName::Zeta, ParamName::R0]
        );
    }
}
